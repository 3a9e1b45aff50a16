// Pair rating and selection (Schmidt et al. 2003, eq. 10, 11): the scalable search must return
// exactly the brute-force set.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

import hec.select;

namespace {
std::vector<Eigen::Vector3d> random_axes(std::size_t m, unsigned seed, double cone_deg = 180) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  std::vector<Eigen::Vector3d> out;
  const Eigen::Vector3d c = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  while (out.size() < m) {
    Eigen::Vector3d a = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    if (std::acos(std::abs(a.dot(c))) * 180 / 3.141592653589793 > cone_deg) continue;
    if (rng() % 2) a = -a;  // signs must not matter
    out.push_back(a);
  }
  return out;
}
}  // namespace

TEST_CASE("brute force returns the smallest ratings in order") {
  const auto axes = random_axes(60, 3);
  const auto sel = hec::select_pairs_brute_force(axes, 100);
  REQUIRE(sel.size() == 100);
  // Independent check: sort all pairs by rating.
  std::vector<double> all;
  for (std::size_t i = 0; i < axes.size(); ++i)
    for (std::size_t k = i + 1; k < axes.size(); ++k) all.push_back(std::abs(axes[i].dot(axes[k])));
  std::sort(all.begin(), all.end());
  for (std::size_t j = 0; j < sel.size(); ++j) {
    CHECK(sel[j].rating == all[j]);
    CHECK(sel[j].first < sel[j].second);
    CHECK(sel[j].rating == std::abs(axes[sel[j].first].dot(axes[sel[j].second])));
  }
}

TEST_CASE("the single-precision fast pass drops no pair: ratings far below float resolution") {
  // Pairs of axes in general position, perpendicular but for a tilt of 1e-12 to 1e-5: their
  // ratings are sums of unit-sized terms that cancel, which single precision gets wrong by up
  // to 1e-7. Both selections must still return the exhaustive order.
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> axes;
  for (int j = 0; j < 80; ++j) {
    const Eigen::Vector3d a = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    Eigen::Vector3d b = Eigen::Vector3d(n(rng), n(rng), n(rng));
    b = (b - a * a.dot(b)).normalized();
    const double tilt = std::pow(10.0, -12 + 7 * u(rng));
    axes.push_back(a);
    axes.push_back((b + a * tilt).normalized());
  }
  std::vector<double> all;
  for (std::size_t i = 0; i < axes.size(); ++i)
    for (std::size_t k = i + 1; k < axes.size(); ++k) all.push_back(std::abs(axes[i].dot(axes[k])));
  std::sort(all.begin(), all.end());
  for (const std::size_t count : {std::size_t(1), std::size_t(10), std::size_t(40), std::size_t(70)}) {
    CAPTURE(count);
    const auto a = hec::select_pairs_brute_force(axes, count);
    REQUIRE(a.size() == count);
    for (std::size_t j = 0; j < count; ++j) CHECK(a[j].rating == all[j]);
    CHECK(all[count - 1] < 2e-5);  // the kept set lies where single precision cannot rank it
    CHECK(a == hec::select_pairs_scalable(axes, count));
  }
}

TEST_CASE("scalable selection equals brute force on random inputs") {
  int cases = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    for (double cone : {180.0, 40.0, 8.0}) {
      for (std::size_t m : {5ul, 90ul, 700ul, 2500ul}) {
        if (m == 2500 && seed > 1) continue;  // one large case per cone keeps the test quick
        const auto axes = random_axes(m, seed * 31 + static_cast<unsigned>(m), cone);
        const std::size_t all = m * (m - 1) / 2;
        for (std::size_t count : {std::size_t(1), std::size_t(all / 10 + 1), std::min<std::size_t>(all, 3000), all}) {
          if (m == 2500 && count == all) continue;  // brute force is the slow side here
          CAPTURE(seed);
          CAPTURE(m);
          CAPTURE(cone);
          CAPTURE(count);
          const auto a = hec::select_pairs_brute_force(axes, count);
          const auto b = hec::select_pairs_scalable(axes, count);
          REQUIRE(a.size() == std::min(count, all));
          CHECK(a == b);
          ++cases;
        }
      }
    }
  }
  CHECK(cases > 90);
}

// The scalable walk starts from a rating threshold estimated from a sample of pairs. Data that
// mislead the sample must still give the exact set: two tight clusters whose cross ratings all
// lie near 0.03 (the sample sees many "nearly orthogonal" pairs, none of which is below the
// first threshold, so the walk is repeated with a higher one), and one tight cluster alone
// (the sample sees none: the walk visits everything the bounds allow).
TEST_CASE("scalable selection stays exact when the sampled threshold misleads") {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  auto cluster = [&](const Eigen::Vector3d& centre, std::size_t m, double spread) {
    std::vector<Eigen::Vector3d> out;
    for (std::size_t j = 0; j < m; ++j)
      out.push_back(
          Eigen::Vector3d(centre.x() + spread * n(rng), centre.y() + spread * n(rng), centre.z() + spread * n(rng))
              .normalized());
    return out;
  };
  const double tilt = std::acos(0.03);
  auto two = cluster({0, 0, 1}, 1500, 1e-4);
  for (const auto& a : cluster({std::sin(tilt), 0, std::cos(tilt)}, 1500, 1e-4)) two.push_back(a);
  auto one = cluster(Eigen::Vector3d(1, 2, 3).normalized(), 2000, 1e-3);
  for (const std::vector<Eigen::Vector3d>* axes : {&two, &one}) {
    for (std::size_t count : {std::size_t(1), std::size_t(2000), std::size_t(40000)}) {
      CAPTURE(axes->size());
      CAPTURE(count);
      CHECK(hec::select_pairs_brute_force(*axes, count) == hec::select_pairs_scalable(*axes, count));
    }
  }
}

TEST_CASE("ties are broken by index in both selections") {
  // Many exactly orthogonal and exactly parallel axes: ratings 0 and 1 repeat.
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < 300; ++i)
    axes.push_back(i % 3 == 0   ? Eigen::Vector3d(1, 0, 0)
                   : i % 3 == 1 ? Eigen::Vector3d(0, 1, 0)
                                : Eigen::Vector3d(0, 0, -1));
  for (std::size_t count : {1ul, 50ul, 1000ul, 20000ul}) {
    CAPTURE(count);
    CHECK(hec::select_pairs_brute_force(axes, count) == hec::select_pairs_scalable(axes, count));
  }
}

TEST_CASE("pair budget and temporal pairs") {
  CHECK(hec::pair_budget(10, 0.3) == 14);  // 45 pairs * 0.3 = 13.5 -> 14
  CHECK(hec::pair_budget(1, 0.3) == 0);
  CHECK(hec::pair_budget(2, 0.01) == 1);
  const auto axes = random_axes(5, 1);
  const auto t = hec::consecutive_pairs(axes);
  REQUIRE(t.size() == 4);
  CHECK(t[2].first == 2);
  CHECK(t[2].second == 3);
}
