// hec.random: the library's random numbers, the same on every platform's standard library:
// raw std::mt19937_64 output through the module's own uniform and normal sampling (the
// standard distributions are implementation-defined and differ between libstdc++ and libc++),
// so that simulated sessions and sampled suggestions are identical natively and in the browser.
module;
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>
export module hec.random;

export import hec.pose;

export namespace hec {

/// SplitMix64 finaliser: turns (seed, stream number) into well-spread engine seeds.
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + stream * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Random numbers from raw mt19937_64 output only, so that every standard library gives the same
/// stream (std::*_distribution are implementation-defined).
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}

  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

  /// Standard normal, Marsaglia's polar method (needs only log and sqrt).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0, v = 0, s = 0;
    do {
      u = uniform(-1.0, 1.0);
      v = uniform(-1.0, 1.0);
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

  /// A point uniformly distributed in the ball of radius r (rejection from the cube).
  Vector3<double> in_ball(double r) {
    Vector3<double> p;
    do {
      p = Vector3<double>(uniform(-1.0, 1.0), uniform(-1.0, 1.0), uniform(-1.0, 1.0));
    } while (p.squaredNorm() > 1.0);
    return p * r;
  }

  /// A uniformly distributed unit vector.
  Vector3<double> unit_vector() {
    Vector3<double> p;
    do {
      p = in_ball(1.0);
    } while (p.squaredNorm() < 1e-6);  // too short to normalise accurately
    return p.normalized();
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace hec
