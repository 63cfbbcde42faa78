// Unit tests of client/colour: the CIE tables against published values, XYZ and CIELAB of known
// spectra (perfect white, 18% grey, a dark grey on the linear branch, a narrow band).
#include "colour.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "gonio/proto/plan.h"

namespace gonio::client {
namespace {

std::vector<proto::WavelengthBin> Bins(int n, double lo, double hi) {
  proto::SamplingPlan plan;
  plan.set_wavelengths(n);
  plan.set_min_nm(lo);
  plan.set_max_nm(hi);
  return proto::WavelengthBins(proto::WithDefaults(plan));
}

// The paper's 20 bins over 380-780 nm.
std::vector<proto::WavelengthBin> PaperBins() { return Bins(20, 380.0, 780.0); }

TEST(Colour, TablesHoldCie015Values) {
  // Spot values of CIE 015:2018 Table 1 and the D65 table.
  EXPECT_EQ(ColourMatchAt(555.0).y_bar, 1.0);
  EXPECT_EQ(ColourMatchAt(600.0).x_bar, 1.0622);
  EXPECT_EQ(ColourMatchAt(445.0).z_bar, 1.7826);
  EXPECT_EQ(ColourMatchAt(560.0).d65, 100.0);
  EXPECT_EQ(ColourMatchAt(460.0).d65, 117.812);
  EXPECT_DOUBLE_EQ(ColourMatchAt(557.5).y_bar, 0.5 * (1.0 + 0.995));  // linear between nodes
  EXPECT_EQ(ColourMatchAt(359.0).x_bar, 0.0);
  EXPECT_EQ(ColourMatchAt(831.0).d65, 0.0);
}

TEST(Colour, D65WhitePointOverTheFullTables) {
  // One bin spanning 360-830 nm: the tristimulus values of D65 itself. CIE 015:2018 Table 3 gives
  // X = 95.04, Z = 108.88 and x = 0.31272, y = 0.32903 for the 5 nm tables.
  const absl::StatusOr<Xyz> white = ReflectanceToXyz({{360.0, 830.0, 595.0}}, {1.0});
  ASSERT_TRUE(white.ok()) << white.status();
  EXPECT_NEAR(white->y, 100.0, 1e-12);
  EXPECT_NEAR(white->x, 95.04, 0.02);
  EXPECT_NEAR(white->z, 108.88, 0.03);
  const Chromaticity c = ChromaticityOf(*white);
  EXPECT_NEAR(c.x, 0.31272, 1e-4);
  EXPECT_NEAR(c.y, 0.32903, 1e-4);
}

TEST(Colour, PerfectWhiteIsLStar100AndNeutral) {
  for (const auto& bins : {PaperBins(), Bins(40, 380.0, 780.0), Bins(7, 400.0, 700.0)}) {
    const absl::StatusOr<Xyz> xyz = ReflectanceToXyz(bins, std::vector<double>(bins.size(), 1.0));
    ASSERT_TRUE(xyz.ok()) << xyz.status();
    EXPECT_NEAR(xyz->y, 100.0, 1e-9);
    const absl::StatusOr<Lab> lab = ReflectanceToLab(bins, std::vector<double>(bins.size(), 1.0));
    ASSERT_TRUE(lab.ok()) << lab.status();
    EXPECT_NEAR(lab->l, 100.0, 1e-6);
    EXPECT_NEAR(lab->a, 0.0, 1e-6);
    EXPECT_NEAR(lab->b, 0.0, 1e-6);
  }
  // The white of the paper's bins is D65's chromaticity (the 380-780 nm truncation is tiny).
  const auto bins = PaperBins();
  const Chromaticity c = ChromaticityOf(*ReflectanceToXyz(bins, std::vector<double>(20, 1.0)));
  EXPECT_NEAR(c.x, 0.31272, 2e-4);
  EXPECT_NEAR(c.y, 0.32903, 2e-4);
}

// Issue 10 item 7: L* = 100 for the perfect white holds by construction (it is divided by the
// same white). This checks what the division hides: X, Y, Z and L*a*b* of a spectrum with
// structure against CIE 015:2018 eqs. 7.1-7.3 and 8.1-8.3 evaluated here on their own, the
// tables read through ColourMatchAt and integrated by the trapezoidal rule on a 0.01 nm grid
// (error ~1e-9 relative), independently of the library's Simpson pieces and normalisation.
double TrapezoidWeight(double lo, double hi, int which) {
  const int n = static_cast<int>(std::lround((hi - lo) / 0.01));
  const double h = (hi - lo) / n;
  auto f = [&](double nm) {
    const ColourMatch m = ColourMatchAt(nm);
    return m.d65 * (which == 0 ? m.x_bar : which == 1 ? m.y_bar : m.z_bar);
  };
  double sum = 0.5 * (f(lo) + f(hi));
  for (int k = 1; k < n; ++k) sum += f(lo + k * h);
  return sum * h;
}

double CieF(double t) {  // CIE 015:2018 eq. 8.3
  const double d = 6.0 / 29.0;
  return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
}

TEST(Colour, StructuredSpectrumMatchesTheTablesIntegratedIndependently) {
  const auto bins = PaperBins();
  std::vector<double> r(bins.size());
  for (size_t b = 0; b < r.size(); ++b) r[b] = b < 10 ? 0.05 + 0.01 * b : 0.6 - 0.02 * b;
  double xyz[3] = {0, 0, 0}, white[3] = {0, 0, 0};
  for (size_t b = 0; b < bins.size(); ++b) {
    for (int c = 0; c < 3; ++c) {
      const double w = TrapezoidWeight(bins[b].lo_nm, bins[b].hi_nm, c);
      xyz[c] += r[b] * w;
      white[c] += w;
    }
  }
  const double k = 100.0 / white[1];  // eq. 7.3: Y of the perfect white is 100
  for (int c = 0; c < 3; ++c) xyz[c] *= k, white[c] *= k;
  const absl::StatusOr<Xyz> got = ReflectanceToXyz(bins, r);
  const absl::StatusOr<Xyz> got_white = ReflectanceToXyz(bins, std::vector<double>(20, 1.0));
  ASSERT_TRUE(got.ok() && got_white.ok());
  EXPECT_NEAR(got->x, xyz[0], 1e-6);
  EXPECT_NEAR(got->y, xyz[1], 1e-6);
  EXPECT_NEAR(got->z, xyz[2], 1e-6);
  EXPECT_NEAR(got_white->x, white[0], 1e-6);
  EXPECT_NEAR(got_white->z, white[2], 1e-6);
  const double fx = CieF(xyz[0] / white[0]), fy = CieF(xyz[1] / white[1]),
               fz = CieF(xyz[2] / white[2]);
  const absl::StatusOr<Lab> lab = ReflectanceToLab(bins, r);
  ASSERT_TRUE(lab.ok());
  EXPECT_NEAR(lab->l, 116 * fy - 16, 1e-6);  // eq. 8.1
  EXPECT_NEAR(lab->a, 500 * (fx - fy), 1e-6);
  EXPECT_NEAR(lab->b, 200 * (fy - fz), 1e-6);
  std::printf(
      "structured spectrum: XYZ %.6f %.6f %.6f (independent %.6f %.6f %.6f), white X %.4f Z "
      "%.4f; L*a*b* %.4f %.4f %.4f\n",
      got->x, got->y, got->z, xyz[0], xyz[1], xyz[2], white[0], white[2], lab->l, lab->a, lab->b);
}

TEST(Colour, EighteenPercentGreyIsMidGrey) {
  // L* = 116 * 0.18^(1/3) - 16 = 49.4961; a flat spectrum has no chroma.
  const auto bins = PaperBins();
  const absl::StatusOr<Lab> lab = ReflectanceToLab(bins, std::vector<double>(20, 0.18));
  ASSERT_TRUE(lab.ok()) << lab.status();
  EXPECT_NEAR(lab->l, 116.0 * std::cbrt(0.18) - 16.0, 1e-9);
  EXPECT_NEAR(lab->l, 49.496, 1e-3);
  EXPECT_NEAR(lab->Chroma(), 0.0, 1e-9);
}

TEST(Colour, DarkGreyUsesTheLinearBranch) {
  // Y/Yn = 0.005 < (6/29)^3: L* = (29/3)^3 Y/Yn = 903.296 * 0.005.
  const auto bins = PaperBins();
  const absl::StatusOr<Lab> lab = ReflectanceToLab(bins, std::vector<double>(20, 0.005));
  ASSERT_TRUE(lab.ok());
  EXPECT_NEAR(lab->l, std::pow(29.0 / 3.0, 3) * 0.005, 1e-9);
  EXPECT_NEAR(lab->Chroma(), 0.0, 1e-9);
}

TEST(Colour, NarrowBandLiesNearTheSpectrumLocus) {
  // A reflector that returns only 520-530 nm (40 bins of 10 nm over 380-780): its chromaticity
  // must lie next to the spectrum locus at 525 nm, which the CIE tables give as
  // x_bar / (x_bar + y_bar + z_bar) = (0.1096, 0.7932, 0.0573) -> (0.1137, 0.8232).
  const auto bins = Bins(40, 380.0, 780.0);
  std::vector<double> r(40, 0.0);
  r[14] = 1.0;
  ASSERT_EQ(bins[14].lo_nm, 520.0);
  const absl::StatusOr<Xyz> xyz = ReflectanceToXyz(bins, r);
  ASSERT_TRUE(xyz.ok());
  const Chromaticity c = ChromaticityOf(*xyz);
  const ColourMatch m = ColourMatchAt(525.0);
  const double sum = m.x_bar + m.y_bar + m.z_bar;
  EXPECT_NEAR(c.x, m.x_bar / sum, 0.01);
  EXPECT_NEAR(c.y, m.y_bar / sum, 0.01);
  // A saturated green: large chroma, negative a* (green), positive b* (yellowish green).
  const absl::StatusOr<Lab> lab = ReflectanceToLab(bins, r);
  ASSERT_TRUE(lab.ok());
  EXPECT_GT(lab->Chroma(), 100.0);
  EXPECT_LT(lab->a, 0.0);
  // And a band in the blue is blue: b* strongly negative.
  std::vector<double> blue(40, 0.0);
  blue[8] = blue[9] = 1.0;  // 460-480 nm
  const absl::StatusOr<Lab> blue_lab = ReflectanceToLab(bins, blue);
  ASSERT_TRUE(blue_lab.ok());
  EXPECT_LT(blue_lab->b, -50.0);
}

TEST(Colour, BadInputIsInvalidArgument) {
  const auto bins = PaperBins();
  EXPECT_EQ(ReflectanceToXyz(bins, {1.0}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReflectanceToXyz({}, {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReflectanceToXyz({{300.0, 400.0, 350.0}}, {1.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReflectanceToXyz({{500.0, 500.0, 500.0}}, {1.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      ReflectanceToXyz({{400.0, 500.0, 450.0}, {450.0, 550.0, 500.0}}, {1.0, 1.0}).status().code(),
      absl::StatusCode::kInvalidArgument);
  std::vector<double> r(20, 0.5);
  r[3] = std::nan("");
  const absl::Status s = ReflectanceToXyz(bins, r).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(s.message()).rfind("reflectance[3]", 0), 0u) << s;
}

// sRGB (IEC 61966-2-1): the D65 white over the paper's bins maps to equal linear components
// (the standard's 4-digit matrix and the binned white agree to a few 1e-3), the transfer curve
// hits its published values, and per-bin XYZ weights reproduce ReflectanceToXyz.
TEST(Colour, SrgbOfTheWhiteAndTheTransferCurve) {
  const std::vector<proto::WavelengthBin> bins = Bins(1, 360.0, 830.0);
  absl::StatusOr<Xyz> w = ReflectanceToXyz(bins, {1.0});
  ASSERT_TRUE(w.ok());
  const Rgb c = XyzToLinearSrgb({w->x / 100, w->y / 100, w->z / 100});
  EXPECT_NEAR(c.r, 1.0, 2e-3);
  EXPECT_NEAR(c.g, 1.0, 2e-3);
  EXPECT_NEAR(c.b, 1.0, 2e-3);
  EXPECT_EQ(SrgbEncode(0.0), 0.0);
  EXPECT_EQ(SrgbEncode(1.0), 1.0);
  EXPECT_EQ(SrgbEncode(-3.0), 0.0);
  EXPECT_EQ(SrgbEncode(std::nan("")), 0.0);
  EXPECT_NEAR(SrgbEncode(0.002), 12.92 * 0.002, 1e-15);  // linear branch
  EXPECT_NEAR(SrgbEncode(0.5), 0.735356983, 1e-8);       // 1.055 * 0.5^(1/2.4) - 0.055
  EXPECT_NEAR(SrgbEncode(0.18), 0.461356129, 1e-8);
}

TEST(Colour, XyzWeightsReproduceReflectanceToXyz) {
  const std::vector<proto::WavelengthBin> bins = PaperBins();
  absl::StatusOr<std::vector<Xyz>> w = XyzWeightsD65(bins);
  ASSERT_TRUE(w.ok()) << w.status();
  std::vector<double> r(bins.size());
  for (size_t b = 0; b < r.size(); ++b)
    r[b] = 0.1 + 0.8 * std::sin(0.37 * double(b)) * std::sin(0.37 * double(b));
  absl::StatusOr<Xyz> want = ReflectanceToXyz(bins, r);
  ASSERT_TRUE(want.ok());
  Xyz got;
  for (size_t b = 0; b < r.size(); ++b) {
    got.x += r[b] * (*w)[b].x, got.y += r[b] * (*w)[b].y, got.z += r[b] * (*w)[b].z;
  }
  EXPECT_NEAR(got.x * 100, want->x, 1e-10);
  EXPECT_NEAR(got.y * 100, want->y, 1e-10);
  EXPECT_NEAR(got.z * 100, want->z, 1e-10);
  EXPECT_FALSE(XyzWeightsD65({}).ok());
}

TEST(Colour, WavelengthColoursFollowTheSpectrum) {
  const Rgb violet = WavelengthDisplayColour(450), green = WavelengthDisplayColour(530),
            red = WavelengthDisplayColour(640);
  EXPECT_EQ(violet.b, 1.0);
  EXPECT_LT(violet.g, 0.5);
  EXPECT_EQ(green.g, 1.0);
  EXPECT_LT(green.r, 0.7);
  EXPECT_LT(green.b, 0.7);
  EXPECT_EQ(red.r, 1.0);
  EXPECT_LT(red.g, 0.3);
  EXPECT_LT(red.b, 0.3);
  for (double nm = 380; nm <= 780; nm += 10) {
    const Rgb c = WavelengthDisplayColour(nm);
    EXPECT_GE(std::min({c.r, c.g, c.b}), 0.0) << nm;
    EXPECT_NEAR(std::max({c.r, c.g, c.b}), 1.0, 1e-12) << nm;
  }
  const Rgb grey = WavelengthDisplayColour(900);
  EXPECT_EQ(grey.r, 0.5);
}

}  // namespace
}  // namespace gonio::client
