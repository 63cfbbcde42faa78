// CIEDE2000 against the published test data of Sharma, Wu and Dalal (Color Res. Appl. 30, 2005,
// Table 1), and the CIE 1964 10 degree observer against its D65 white point (CIE 015:2018
// Table T.3: X10 = 94.811, Y10 = 100, Z10 = 107.304).
#include "colour.h"

#include <gtest/gtest.h>

#include <vector>

namespace gonio {
namespace {

using client::Lab;

struct Pair {
  Lab a, b;
  double delta_e;
};

// Sharma, Wu and Dalal (2005), Table 1: pairs 1-34, dE00 to 4 decimals.
const std::vector<Pair> kSharmaPairs = {
    {{50.0000, 2.6772, -79.7751}, {50.0000, 0.0000, -82.7485}, 2.0425},
    {{50.0000, 3.1571, -77.2803}, {50.0000, 0.0000, -82.7485}, 2.8615},
    {{50.0000, 2.8361, -74.0200}, {50.0000, 0.0000, -82.7485}, 3.4412},
    {{50.0000, -1.3802, -84.2814}, {50.0000, 0.0000, -82.7485}, 1.0000},
    {{50.0000, -1.1848, -84.8006}, {50.0000, 0.0000, -82.7485}, 1.0000},
    {{50.0000, -0.9009, -85.5211}, {50.0000, 0.0000, -82.7485}, 1.0000},
    {{50.0000, 0.0000, 0.0000}, {50.0000, -1.0000, 2.0000}, 2.3669},
    {{50.0000, -1.0000, 2.0000}, {50.0000, 0.0000, 0.0000}, 2.3669},
    {{50.0000, 2.4900, -0.0010}, {50.0000, -2.4900, 0.0009}, 7.1792},
    {{50.0000, 2.4900, -0.0010}, {50.0000, -2.4900, 0.0010}, 7.1792},
    {{50.0000, 2.4900, -0.0010}, {50.0000, -2.4900, 0.0011}, 7.2195},
    {{50.0000, 2.4900, -0.0010}, {50.0000, -2.4900, 0.0012}, 7.2195},
    {{50.0000, -0.0010, 2.4900}, {50.0000, 0.0009, -2.4900}, 4.8045},
    {{50.0000, -0.0010, 2.4900}, {50.0000, 0.0010, -2.4900}, 4.8045},
    {{50.0000, -0.0010, 2.4900}, {50.0000, 0.0011, -2.4900}, 4.7461},
    {{50.0000, 2.5000, 0.0000}, {50.0000, 0.0000, -2.5000}, 4.3065},
    {{50.0000, 2.5000, 0.0000}, {73.0000, 25.0000, -18.0000}, 27.1492},
    {{50.0000, 2.5000, 0.0000}, {61.0000, -5.0000, 29.0000}, 22.8977},
    {{50.0000, 2.5000, 0.0000}, {56.0000, -27.0000, -3.0000}, 31.9030},
    {{50.0000, 2.5000, 0.0000}, {58.0000, 24.0000, 15.0000}, 19.4535},
    {{50.0000, 2.5000, 0.0000}, {50.0000, 3.1736, 0.5854}, 1.0000},
    {{50.0000, 2.5000, 0.0000}, {50.0000, 3.2972, 0.0000}, 1.0000},
    {{50.0000, 2.5000, 0.0000}, {50.0000, 1.8634, 0.5757}, 1.0000},
    {{50.0000, 2.5000, 0.0000}, {50.0000, 3.2592, 0.3350}, 1.0000},
    {{60.2574, -34.0099, 36.2677}, {60.4626, -34.1751, 39.4387}, 1.2644},
    {{63.0109, -31.0961, -5.8663}, {62.8187, -29.7946, -4.0864}, 1.2630},
    {{61.2901, 3.7196, -5.3901}, {61.4292, 2.2480, -4.9620}, 1.8731},
    {{35.0831, -44.1164, 3.7933}, {35.0232, -40.0716, 1.5901}, 1.8645},
    {{22.7233, 20.0904, -46.6940}, {23.0331, 14.9730, -42.5619}, 2.0373},
    {{36.4612, 47.8580, 18.3852}, {36.2715, 50.5065, 21.2231}, 1.4146},
    {{90.8027, -2.0831, 1.4410}, {91.1528, -1.6435, 0.0447}, 1.4441},
    {{90.9257, -0.5406, -0.9208}, {88.6381, -0.8985, -0.7239}, 1.5381},
    {{6.7747, -0.2908, -2.4247}, {5.8714, -0.0985, -2.2286}, 0.6377},
    {{2.0776, 0.0795, -1.1350}, {0.9033, -0.0636, -0.5514}, 0.9082},
};

TEST(DeltaE2000, MatchesSharmaWuDalalTable1) {
  for (size_t i = 0; i < kSharmaPairs.size(); ++i) {
    const Pair& p = kSharmaPairs[i];
    EXPECT_NEAR(client::DeltaE2000(p.a, p.b), p.delta_e, 5e-5) << "pair " << i + 1;
    EXPECT_NEAR(client::DeltaE2000(p.b, p.a), p.delta_e, 5e-5) << "pair " << i + 1 << " swapped";
  }
}

TEST(DeltaE2000, IsZeroForEqualColours) {
  EXPECT_EQ(client::DeltaE2000({50, 10, -20}, {50, 10, -20}), 0.0);
}

// 5 nm bins over the whole table, so the white point is the table's own sum (to the rounding of
// the piecewise-linear integration: 0.05 here).
std::vector<proto::WavelengthBin> FullBins() {
  std::vector<proto::WavelengthBin> bins;
  for (double lo = 360; lo < 830; lo += 5) bins.push_back({lo, lo + 5, lo + 2.5});
  return bins;
}

TEST(TenDegreeObserver, D65WhitePointIsCie015s) {
  const std::vector<proto::WavelengthBin> bins = FullBins();
  absl::StatusOr<client::Xyz> w = client::ReflectanceToXyz(
      bins, std::vector<double>(bins.size(), 1.0), client::Observer::kTenDegree);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_NEAR(w->x, 94.811, 0.05);
  EXPECT_NEAR(w->y, 100.0, 1e-9);
  EXPECT_NEAR(w->z, 107.304, 0.05);
  // And the 2 degree one stays CIE 015's (95.047, 100, 108.883).
  absl::StatusOr<client::Xyz> w2 =
      client::ReflectanceToXyz(bins, std::vector<double>(bins.size(), 1.0));
  ASSERT_TRUE(w2.ok());
  EXPECT_NEAR(w2->x, 95.047, 0.05);
  EXPECT_NEAR(w2->z, 108.883, 0.05);
}

TEST(TenDegreeObserver, FlatHalfIsLStar7607) {
  const std::vector<proto::WavelengthBin> bins = FullBins();
  absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(
      bins, std::vector<double>(bins.size(), 0.5), client::Observer::kTenDegree);
  ASSERT_TRUE(lab.ok());
  EXPECT_NEAR(lab->l, 116.0 * std::cbrt(0.5) - 16.0, 1e-9);  // 76.069
  EXPECT_NEAR(lab->a, 0.0, 1e-9);
  EXPECT_NEAR(lab->b, 0.0, 1e-9);
}

}  // namespace
}  // namespace gonio
