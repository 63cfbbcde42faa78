// `gonio export` through the real binary: the help text, bad requests (clear message naming the
// problem, non-zero exit), and the files it writes read back by the tests' own readers
// (readers.h) against `gonio albedo`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_process.h"
#include "readers.h"

namespace gonio {
namespace {

using testing::Gonio;
using ::testing::HasSubstr;
using testing::TempDir;

TEST(ExportCli, HelpSaysWhatEachFormatKeepsAndLoses) {
  TempDir dir;
  const testing::CommandResult r = Gonio({"export", "--help"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("reflection only, front side"));
  EXPECT_THAT(r.out, HasSubstr("145 x 145 patch averages"));
  EXPECT_THAT(r.out, HasSubstr("Isotropic when the database has one phi"));
  EXPECT_THAT(r.out, HasSubstr("everything at the sampled directions"));
}

TEST(ExportCli, BadRequestsFailWithTheReason) {
  TempDir dir;
  ASSERT_EQ(Gonio({"run", "glass-pane", "--theta", "0", "--rays", "200", "--wavelengths", "2",
                   "--quiet", "-o", "one.db"},
                  dir.path())
                .exit_code,
            0);
  ASSERT_EQ(Gonio({"run", "glass-pane", "--theta", "0,40", "--rays", "200", "--wavelengths", "2",
                   "--quiet", "-o", "two.db"},
                  dir.path())
                .exit_code,
            0);

  testing::CommandResult r = Gonio({"export", "two.db", "--format", "obj", "-o", "x"}, dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("unknown format 'obj'")) << r.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir.File("x")));

  r = Gonio({"export", "two.db", "--format", "rgl", "--side", "transmission", "-o", "t.bsdf"},
            dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("holds reflection only")) << r.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir.File("t.bsdf")));

  for (const char* f : {"rgl", "merl", "klems"}) {
    r = Gonio({"export", "one.db", "--format", f, "-o", "o.out"}, dir.path());
    EXPECT_NE(r.exit_code, 0) << f;
    EXPECT_THAT(r.err, HasSubstr("needs at least 2 sampled incident thetas")) << r.Describe();
    EXPECT_THAT(r.err, HasSubstr("the database has 1")) << r.Describe();
  }
  // CSV is written from one direction.
  r = Gonio({"export", "one.db", "--format", "csv", "-o", "one.csv"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_TRUE(std::filesystem::exists(dir.File("one.csv")));
  // A database that is not there.
  r = Gonio({"export", "missing.db", "--format", "csv", "-o", "m.csv"}, dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("missing.db")) << r.Describe();
}

// A flat 0.5 Lambertian, exported by the CLI as Klems, RGL and RGL-RGB and read back.
TEST(ExportCli, ExportedFilesReadBack) {
  TempDir dir;
  dir.Write("lambertian.textproto",
            "name: \"lambertian-0.5\"\n"
            "backing { kind: LAMBERTIAN reflectance { wavelength_nm: 550 value: 0.5 } }\n");
  ASSERT_EQ(Gonio({"run", "lambertian.textproto", "--theta", "0,30,60,80", "--rays", "20000",
                   "--wavelengths", "4", "--quiet", "-o", "l.db"},
                  dir.path())
                .exit_code,
            0);

  // Klems: every band and side, X = Y = Z, and each incident patch's hemispherical sum is
  // `gonio albedo` at its theta.
  testing::CommandResult r =
      Gonio({"export", "l.db", "--format", "klems", "-o", "l.xml"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("wrote"));
  const testing::KlemsFile k = testing::ReadKlems(dir.File("l.xml"));
  ASSERT_TRUE(k.error.empty()) << k.error;
  ASSERT_EQ(k.lambda.size(), 145u);
  for (const char* w : {"Solar", "Visible", "CIE-X", "CIE-Z"}) {
    for (const char* side : {"Reflection Front", "Reflection Back"}) {
      ASSERT_TRUE(k.Has(w, side)) << w << " " << side;
    }
  }
  const std::vector<double>& y = k.At("Visible", "Reflection Front");
  for (const char* w : {"Solar", "CIE-X", "CIE-Z"}) {
    const std::vector<double>& v = k.At(w, "Reflection Front");
    double worst = 0;
    for (size_t e = 0; e < y.size(); ++e) {
      worst = std::max(worst, std::abs(v[e] - y[e]) / std::max(y[e], 1e-12));
    }
    EXPECT_LT(worst, 1e-6) << w << " vs Visible for a flat spectrum";
  }
  double worst_sum = 0;
  int checked = 0;
  for (double theta : {0.0, 10.0, 20.0, 40.0, 70.0}) {  // band centres inside the sampled range
    const testing::CommandResult a =
        Gonio({"albedo", "l.db", "--theta", std::to_string(theta), "--json"}, dir.path());
    ASSERT_EQ(a.exit_code, 0) << a.Describe();
    const std::vector<double> refl = testing::ParseJson(a.out)["reflectance"].Numbers();
    double mean = 0;
    for (double v : refl) mean += v / refl.size();
    for (int i = 0; i < 145; ++i) {
      if (std::abs(k.theta_c[i] - theta) > 1e-9) continue;
      worst_sum = std::max(worst_sum, std::abs(k.HemisphericalSum(y, i) / mean - 1));
      ++checked;
    }
  }
  std::printf("gonio export klems: %d patches' Visible sums within %.2e of gonio albedo\n", checked,
              worst_sum);
  EXPECT_EQ(checked, 1 + 8 + 16 + 24 + 16);
  EXPECT_LT(worst_sum, 1e-8);  // 2e-9 seen: the printed digits of the file and of gonio albedo

  // RGL: one phi_i slice (isotropic), non-negative spectra, and the reader's f = 0.5 / pi.
  r = Gonio({"export", "l.db", "--format", "rgl", "-o", "l.bsdf"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  {
    const auto t = testing::ReadTensorFile(dir.File("l.bsdf"));
    EXPECT_EQ(t.at("phi_i").shape, std::vector<uint64_t>{1});
    EXPECT_EQ(t.at("wavelengths").shape, std::vector<uint64_t>{4});
    EXPECT_GE(*std::min_element(t.at("spectra").f.begin(), t.at("spectra").f.end()), 0.0f);
    testing::RglReader rgl(dir.File("l.bsdf"));
    double f[4];
    ASSERT_TRUE(rgl.Eval({0, 0, 1}, {std::sin(0.7), 0, std::cos(0.7)}, f));
    for (double v : f) EXPECT_NEAR(v * M_PI / 0.5, 1.0, 0.05);
  }
  // RGL-RGB: `rgb` in place of spectra and wavelengths, grey for a flat spectrum.
  r = Gonio({"export", "l.db", "--format", "rgl-rgb", "-o", "l_rgb.bsdf"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  {
    const auto t = testing::ReadTensorFile(dir.File("l_rgb.bsdf"));
    EXPECT_FALSE(t.count("wavelengths"));
    EXPECT_FALSE(t.count("spectra"));
    const testing::Tensor& rgb = t.at("rgb");
    ASSERT_EQ(rgb.shape.size(), 5u);
    EXPECT_EQ(rgb.shape[0], 1u);
    EXPECT_EQ(rgb.shape[2], 3u);
    const size_t cells = rgb.shape[3] * rgb.shape[4];
    double worst = 0, peak = 0;
    for (size_t sl = 0; sl < rgb.shape[1]; ++sl) {
      for (size_t c = 0; c < cells; ++c) {
        const float* v = &rgb.f[sl * 3 * cells + c];
        peak = std::max(peak, double(v[cells]));
        worst = std::max(
            {worst, std::abs(double(v[0]) - v[cells]), std::abs(double(v[2 * cells]) - v[cells])});
      }
    }
    EXPECT_GT(peak, 0);
    EXPECT_LT(worst, 1e-6 * peak) << "r = g = b for a flat spectrum";
  }
}

}  // namespace
}  // namespace gonio
