// Sample rotations and motions for the property tests: identity, tiny (1e-8 rad), near pi and
// many random draws (fixed seeds, so a failure is reproducible).
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace hec::testing {

/// Axis-angle pairs (axis as rotation vector theta*u) covering the special cases.
template <typename S>
std::vector<Eigen::Matrix<S, 3, 1>> sample_rotation_vectors(int random_count = 200, unsigned seed = 7) {
  using V = Eigen::Matrix<S, 3, 1>;
  const S pi = std::numbers::pi_v<S>;
  std::vector<V> out = {V::Zero(),
                        V(S(1e-8), S(0), S(0)),
                        V(S(0), S(-1e-8), S(1e-8)),
                        V(pi / 2, S(0), S(0)),
                        V(S(0), S(0), pi / 2),
                        V(S(0), pi - S(1e-6), S(0)),
                        V(pi - S(1e-4), S(0), S(0)).normalized() * (pi - S(1e-4)),
                        V(S(1), S(1), S(1)).normalized() * pi};
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> angle(0, std::numbers::pi);
  for (int i = 0; i < random_count; ++i) {
    Eigen::Vector3d a(n01(rng), n01(rng), n01(rng));
    out.push_back((a.normalized() * angle(rng)).cast<S>());
  }
  return out;
}

/// Translations matching sample_rotation_vectors one to one.
template <typename S>
std::vector<Eigen::Matrix<S, 3, 1>> sample_translations(std::size_t count, unsigned seed = 11) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2, 2);
  std::vector<Eigen::Matrix<S, 3, 1>> out;
  for (std::size_t i = 0; i < count; ++i) out.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng)).cast<S>());
  out[0].setZero();
  return out;
}

}  // namespace hec::testing
