// The coherent stacks' closed form (worker/stack_optics.h; issue 25) against Rouard's recursion
// over the interfaces' Fresnel coefficients (tests/common/thin_stack.h), a different route with
// the opposite sign convention for absorption (N = n + i k there, n - i k in the tracer): bin
// averages per polarization for lossless and absorbing films, both ways through, past a film's
// critical angle (frustrated total reflection) and past the exit's (total reflection).
#include "stack_optics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "thin_stack.h"

namespace gonio::worker {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Case {
  const char* what;
  double n0, ne;
  std::vector<testing::Film> films;
};

TEST(StackOptics, BinAveragesMatchRouardsRecursion) {
  const std::vector<Case> cases = {
      {"film 310.5 nm in air over 1.5", 1.0, 1.5, {{2.3, 135.0}}},
      {"the same from below", 1.5, 1.0, {{2.3, 135.0}}},
      {"quarter-wave MgF2 on glass", 1.0, 1.52, {{1.38, 99.6}}},
      {"three films, high-low-high", 1.5, 1.5, {{2.3, 60.0}, {1.38, 250.0}, {2.3, 60.0}}},
      {"a 20 um clear coat (two fringes a bin)", 1.0, 1.3, {{1.5, 20000.0}}},
      {"absorbing film (k 0.05)", 1.0, 1.5, {{2.0, 150.0, 0.05}}},
      {"gold-like film (n 0.4, k 2.5) on glass", 1.0, 1.5, {{0.4, 40.0, 2.5}}},
      {"low-index gap: tunnelling", 1.7, 1.7, {{2.3, 100.0}, {1.0, 50.0}, {2.3, 100.0}}},
  };
  std::vector<double> edges;
  for (int b = 0; b <= 20; ++b) edges.push_back(380.0 + 20.0 * b);
  StackAverager stack;
  double worst = 0, worst_balance = 0;
  int compared = 0;
  for (const Case& c : cases) {
    std::vector<StackFilm> films;
    for (const testing::Film& f : c.films)
      films.push_back({Complex(f.index, -f.k), f.thickness_nm});
    const bool lossless = [&] {
      for (const testing::Film& f : c.films) {
        if (f.k != 0.0) return false;
      }
      return true;
    }();
    for (double theta : {0.0, 30.0, 55.0, 70.0, 85.0}) {
      const double ci = std::cos(theta * kDeg);
      for (int b = 0; b < 20; ++b) {
        const double lo = 1.0 / edges[b + 1], hi = 1.0 / edges[b];
        const StackPowers got =
            stack.Average(c.n0, c.ne, ci, films.data(), static_cast<int>(films.size()), lo, hi);
        double want[4];
        for (int i = 0; i < 4; ++i) {
          want[i] = testing::SimpsonMean(lo, hi, 4000, [&](double sigma) {
            const testing::StackRT r =
                testing::ThinStackRT(c.n0, c.ne, theta * kDeg, c.films, sigma);
            return i == 0 ? r.rs : i == 1 ? r.rp : i == 2 ? r.ts : r.tp;
          });
        }
        const double g[4] = {got.rs, got.rp, got.ts, got.tp};
        for (int i = 0; i < 4; ++i) {
          EXPECT_NEAR(g[i], want[i], 3e-9)
              << c.what << " at " << theta << " bin " << b << " #" << i;
          worst = std::max(worst, std::abs(g[i] - want[i]));
        }
        if (lossless) {
          for (int pol = 0; pol < 2; ++pol) {
            const double sum = g[pol] + g[2 + pol];
            EXPECT_NEAR(sum, 1.0, 1e-12) << c.what << " at " << theta << " bin " << b;
            worst_balance = std::max(worst_balance, std::abs(sum - 1.0));
          }
        } else {
          EXPECT_LT(g[0] + g[2], 1.0) << c.what;
          EXPECT_LT(g[1] + g[3], 1.0) << c.what;
        }
        ++compared;
      }
    }
  }
  std::printf(
      "%d bins (8 stacks x 5 angles): max |closed form - Rouard| %.2g, lossless max |R + "
      "T - 1| %.2g\n",
      compared, worst, worst_balance);
}

// Past the exit's critical angle nothing is transmitted and a lossless stack reflects everything.
TEST(StackOptics, TotalReflectionAtTheExit) {
  StackAverager stack;
  const StackFilm film{Complex(2.3, 0.0), 135.0};
  const double ci = std::cos(50.0 * kDeg);  // from 1.5 into air: critical at 41.8 degrees
  const StackPowers p = stack.Average(1.5, 1.0, ci, &film, 1, 1.0 / 560.0, 1.0 / 540.0);
  EXPECT_EQ(p.ts, 0.0);
  EXPECT_EQ(p.tp, 0.0);
  EXPECT_NEAR(p.rs, 1.0, 1e-12);
  EXPECT_NEAR(p.rp, 1.0, 1e-12);
}

}  // namespace
}  // namespace gonio::worker
