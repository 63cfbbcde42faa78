// Physics: the paper's Figure 10 reproduced through the real CLI. For each of the eight thin films
// of Figure 9, `gonio run` at normal incidence and `gonio albedo --json` on its database must give
// the closed-form reflectance of a single film, averaged over each of 20 equal bins of 380-780 nm
// as DESIGN.md defines a bin (uniformly in wavenumber), within 1e-6 absolute.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFilmIndex = 2.3;
// Issue 10 item 4: 1e-6 (the error achieved is ~2e-8; uniform-in-wavelength bin averaging
// is 0.0017 off and passed the former 0.002).
constexpr double kTolerance = 1e-6;

// Airy reflectance of a non-absorbing film in air at normal incidence (Born and Wolf, 1.6.4):
// r = (r01 + r12 e^{2i delta}) / (1 + r01 r12 e^{2i delta}), delta = 2 pi OT / lambda, with
// r01 = (1 - n) / (1 + n) and r12 = -r01 (the black backing has index 1, so the film's lower face
// is film to air). `sigma` is the wavenumber 1/lambda in 1/nm.
double FilmReflectance(double optical_thickness_nm, double sigma) {
  const double r01 = (1.0 - kFilmIndex) / (1.0 + kFilmIndex), r12 = -r01;
  const double delta = 2.0 * kPi * optical_thickness_nm * sigma;
  const std::complex<double> phase = std::polar(1.0, 2.0 * delta);
  const std::complex<double> r = (r01 + r12 * phase) / (1.0 + r01 * r12 * phase);
  return std::norm(r);
}

// A bin's value: the mean over sigma in [1/hi, 1/lo] (composite Simpson, 4000 intervals).
double BinAverage(double optical_thickness_nm, double lo_nm, double hi_nm) {
  constexpr int kIntervals = 4000;
  const double a = 1.0 / hi_nm, b = 1.0 / lo_nm, h = (b - a) / kIntervals;
  double sum = FilmReflectance(optical_thickness_nm, a) + FilmReflectance(optical_thickness_nm, b);
  for (int k = 1; k < kIntervals; ++k) {
    sum += (k % 2 ? 4.0 : 2.0) * FilmReflectance(optical_thickness_nm, a + k * h);
  }
  return sum * h / 3.0 / (b - a);
}

class Figure10 : public ::testing::TestWithParam<const char*> {};

TEST_P(Figure10, NormalIncidenceReflectanceMatchesClosedForm) {
  const std::string ot = GetParam();
  const double optical_thickness_nm = std::stod(ot);
  const std::string name = "thin-film-" + ot;
  testing::TempDir dir;

  const testing::CommandResult run =
      testing::Gonio({"run", name, "--theta", "0", "--rays", "64", "-o", ot + ".db"}, dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  EXPECT_NE(run.out.find("wrote " + ot + ".db ("), std::string::npos) << run.out;

  const testing::CommandResult albedo =
      testing::Gonio({"albedo", ot + ".db", "--theta", "0", "--json"}, dir.path());
  ASSERT_EQ(albedo.exit_code, 0) << albedo.Describe();
  const testing::Json j = testing::ParseJson(albedo.out);
  const std::vector<double> nm = j["wavelengths_nm"].Numbers();
  const std::vector<double> reflectance = j["reflectance"].Numbers();
  const std::vector<double> transmittance = j["transmittance"].Numbers();
  ASSERT_EQ(nm.size(), 20u);
  ASSERT_EQ(reflectance.size(), 20u);
  ASSERT_EQ(transmittance.size(), 20u);

  double worst = 0;
  std::printf("%s: lambda_nm  gonio  closed_form  diff\n", name.c_str());
  for (int i = 0; i < 20; ++i) {
    const double lo = 380.0 + 20.0 * i, hi = lo + 20.0;
    EXPECT_DOUBLE_EQ(nm[i], lo + 10.0);
    const double expected = BinAverage(optical_thickness_nm, lo, hi);
    const double diff = reflectance[i] - expected;
    worst = std::max(worst, std::abs(diff));
    std::printf("  %6.1f  %.6f  %.6f  %+.2e\n", nm[i], reflectance[i], expected, diff);
    EXPECT_NEAR(reflectance[i], expected, kTolerance) << name << " bin " << nm[i] << " nm";
    // The backing is black: nothing leaves below.
    EXPECT_EQ(transmittance[i], 0.0) << name << " bin " << nm[i] << " nm";
  }
  std::printf("%s: max |diff| = %.3e (tolerance %.3g)\n", name.c_str(), worst, kTolerance);
  RecordProperty("max_abs_diff", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Figure9Films, Figure10,
                         ::testing::Values("218.5", "264.5", "310.5", "345.0", "448.5", "517.5",
                                           "586.5", "667.0"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           std::string s = std::string("ot_") + info.param;
                           for (char& c : s) {
                             if (c == '.') c = '_';
                           }
                           return s;
                         });

}  // namespace
}  // namespace gonio
