// storage/cubature.h: Dunavant's degree-8 rule integrates every monomial l_a^i l_b^j l_c^k of
// degree <= 8 over a triangle exactly -- the closed form 2 i! j! k! / (i + j + k + 2)! times the
// area -- and a degree-9 one not (so the rule is the one it claims, not a lower one).
#include "gonio/storage/cubature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace gonio::storage {
namespace {

double Factorial(int n) { return n <= 1 ? 1.0 : n * Factorial(n - 1); }

double Rule(int i, int j, int k) {
  double q = 0;
  for (const CubaturePoint& p : kDunavant8) {
    q += p.w * std::pow(p.l[0], i) * std::pow(p.l[1], j) * std::pow(p.l[2], k);
  }
  return q;
}

double Exact(int i, int j, int k) {
  return 2 * Factorial(i) * Factorial(j) * Factorial(k) / Factorial(i + j + k + 2);
}

TEST(Cubature, Dunavant8IsExactToDegreeEight) {
  double worst = 0;
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; i + j <= 8; ++j) {
      for (int k = 0; i + j + k <= 8; ++k) {
        const double e = std::abs(Rule(i, j, k) / Exact(i, j, k) - 1);
        worst = std::max(worst, e);
        EXPECT_LT(e, 1e-13) << i << " " << j << " " << k;
      }
    }
  }
  double nine = 0;
  for (int i = 0; i <= 9; ++i) {
    for (int j = 0; i + j <= 9; ++j) {
      nine = std::max(nine, std::abs(Rule(i, j, 9 - i - j) / Exact(i, j, 9 - i - j) - 1));
    }
  }
  std::printf("degree <= 8: worst relative error %.2e; degree 9: %.2e\n", worst, nine);
  EXPECT_GT(nine, 1e-6);
}

}  // namespace
}  // namespace gonio::storage
