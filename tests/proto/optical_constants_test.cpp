// Optical constants (issue 28): the RefractiveIndex forms evaluated against their formulas, the
// shipped tables against published values, and bad input refused with the field named.
#include "gonio/proto/optical_constants.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "gonio/proto/material_io.h"

namespace gonio::proto {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// Normal-incidence reflectance of a smooth half-space N = n - i k from air (Born and Wolf 13.2).
double NormalReflectance(const OpticalConstant& c) {
  return ((c.n - 1) * (c.n - 1) + c.k * c.k) / ((c.n + 1) * (c.n + 1) + c.k * c.k);
}

OpticalConstant Library(const std::string& name, double nm) {
  absl::StatusOr<LibraryEntry> e = LibraryIndex(name);
  EXPECT_TRUE(e.ok()) << e.status();
  return e.ok() ? EvaluateIndex(e->index, nm) : OpticalConstant{};
}

TEST(OpticalConstants, SellmeierIsTheSchottAndMalitsonGlasses) {
  // N-BK7 n_d = 1.5168 and fused silica 1.4585 at the helium d line, 587.6 nm.
  EXPECT_NEAR(Library("BK7", 587.56).n, 1.5168, 1e-4);
  EXPECT_NEAR(Library("fused-silica", 587.56).n, 1.4585, 1e-4);
  EXPECT_EQ(Library("BK7", 587.56).k, 0.0);
  // The formula itself: n^2 = 1 + b l^2 / (l^2 - c) at l = 0.5 um.
  RefractiveIndex r;
  r.mutable_sellmeier()->add_b(1.2);
  r.mutable_sellmeier()->add_c_um2(0.01);
  EXPECT_NEAR(EvaluateIndex(r, 500).n, std::sqrt(1 + 1.2 * 0.25 / (0.25 - 0.01)), 1e-15);
}

TEST(OpticalConstants, CauchyIsItsThreeTerms) {
  RefractiveIndex r;
  r.mutable_cauchy()->set_a(1.5);
  r.mutable_cauchy()->set_b_um2(0.01);
  r.mutable_cauchy()->set_c_um4(0.001);
  EXPECT_NEAR(EvaluateIndex(r, 500).n, 1.5 + 0.01 / 0.25 + 0.001 / 0.0625, 1e-15);
  EXPECT_EQ(EvaluateIndex(r, 500).k, 0.0);
}

TEST(OpticalConstants, TableIsLinearBetweenRowsAndHeldBeyondTheEnds) {
  RefractiveIndex r;
  NkTable* t = r.mutable_table();
  for (const auto& [nm, n, k] :
       {std::tuple{400.0, 1.0, 2.0}, {500.0, 2.0, 4.0}, {700.0, 3.0, 3.0}}) {
    t->add_wavelength_nm(nm);
    t->add_n(n);
    t->add_k(k);
  }
  EXPECT_NEAR(EvaluateIndex(r, 450).n, 1.5, 1e-15);
  EXPECT_NEAR(EvaluateIndex(r, 450).k, 3.0, 1e-15);
  EXPECT_NEAR(EvaluateIndex(r, 650).n, 2.75, 1e-15);
  EXPECT_NEAR(EvaluateIndex(r, 650).k, 3.25, 1e-15);
  EXPECT_EQ(EvaluateIndex(r, 500).n, 2.0);  // a row itself
  EXPECT_EQ(EvaluateIndex(r, 300).n, 1.0);  // held below
  EXPECT_EQ(EvaluateIndex(r, 300).k, 2.0);
  EXPECT_EQ(EvaluateIndex(r, 900).n, 3.0);  // held above
  EXPECT_EQ(EvaluateIndex(r, 900).k, 3.0);
  EXPECT_FALSE(IsConstantIndex(r));
  // One row, and no k: the same everywhere, clear.
  RefractiveIndex one;
  one.mutable_table()->add_wavelength_nm(550);
  one.mutable_table()->add_n(1.7);
  EXPECT_TRUE(IsConstantIndex(one));
  EXPECT_EQ(EvaluateIndex(one, 380).n, 1.7);
  EXPECT_EQ(EvaluateIndex(one, 780).k, 0.0);
}

TEST(OpticalConstants, PerBinValuesAreAtTheBinCentres) {
  SamplingPlan plan = WithDefaults({});
  const std::vector<WavelengthBin> bins = WavelengthBins(plan);
  RefractiveIndex au;
  au.set_library("Au");
  absl::StatusOr<std::vector<OpticalConstant>> per_bin = IndexPerBin(&au, 1.0, bins);
  ASSERT_TRUE(per_bin.ok()) << per_bin.status();
  ASSERT_EQ(per_bin->size(), bins.size());
  EXPECT_EQ((*per_bin)[3].n, Library("Au", bins[3].center_nm).n);
  EXPECT_EQ((*per_bin)[3].k, Library("Au", bins[3].center_nm).k);
  // No override: the legacy real index in every bin.
  absl::StatusOr<std::vector<OpticalConstant>> legacy = IndexPerBin(nullptr, 1.5, bins);
  ASSERT_TRUE(legacy.ok());
  for (const OpticalConstant& c : *legacy) {
    EXPECT_EQ(c.n, 1.5);
    EXPECT_EQ(c.k, 0.0);
  }
}

// The shipped tables against the literature's reflectances and indices (issue 28).
TEST(OpticalConstantsLibrary, MetalsReflectAsPublished) {
  const double al = NormalReflectance(Library("Al", 550));
  const double ag = NormalReflectance(Library("Ag", 550));
  const double au450 = NormalReflectance(Library("Au", 450));
  const double au650 = NormalReflectance(Library("Au", 650));
  std::printf("R(0) Al 550 %.4f, Ag 550 %.4f, Au 450 %.4f, Au 650 %.4f\n", al, ag, au450, au650);
  EXPECT_NEAR(al, 0.92, 0.015);
  EXPECT_NEAR(ag, 0.975, 0.02);
  EXPECT_LT(au450, 0.45);
  EXPECT_GT(au650, 0.90);
  for (const char* name : {"Cu", "Cr"}) {
    const double r = NormalReflectance(Library(name, 550));
    EXPECT_GT(r, 0.5) << name;
    EXPECT_LT(r, 0.75) << name;
  }
  // Copper's colour: J&C give R(0) 0.54 at 450 nm and 0.94 at 650 nm (a table entered from memory
  // before had 0.92 at 659.5 nm and a k 5% low in the red).
  const double cu450 = NormalReflectance(Library("Cu", 450)),
               cu650 = NormalReflectance(Library("Cu", 650));
  std::printf("R(0) Cu 450 %.4f, Cu 650 %.4f\n", cu450, cu650);
  EXPECT_NEAR(cu450, 0.539, 0.01);
  EXPECT_NEAR(cu650, 0.935, 0.01);
}

TEST(OpticalConstantsLibrary, RutileIsDeVoresOrdinaryRay) {
  const double n450 = Library("TiO2-rutile", 450).n, n550 = Library("TiO2-rutile", 550).n,
               n650 = Library("TiO2-rutile", 650).n;
  std::printf("rutile n(450) %.4f n(550) %.4f n(650) %.4f\n", n450, n550, n650);
  EXPECT_NEAR(n550, 2.65, 0.05);
  EXPECT_GE(n450 - n650, 0.15);
  // DeVore's own form at 0.55 um.
  EXPECT_NEAR(n550, std::sqrt(5.913 + 0.2441 / (0.3025 - 0.0803)), 1e-12);
}

TEST(OpticalConstantsLibrary, EveryTableCoversTheDefaultSpectrumAndIsValid) {
  ASSERT_GE(LibraryNames().size(), 13u);
  for (const std::string& name : LibraryNames()) {
    RefractiveIndex r;
    r.set_library(name);
    EXPECT_TRUE(ValidateRefractiveIndex(r, "x").ok()) << name;
    EXPECT_TRUE(ValidateRefractiveIndexOver(r, "x", 370, 800).ok())
        << name << ": " << ValidateRefractiveIndexOver(r, "x", 370, 800);
    EXPECT_FALSE(LibraryIndex(name)->source.empty()) << name;
  }
  // Dielectrics where the handbooks put them at 550 nm.
  EXPECT_NEAR(Library("water", 550).n, 1.333, 0.002);
  EXPECT_NEAR(Library("MgF2", 550).n, 1.379, 0.002);
  EXPECT_NEAR(Library("TiO2-anatase", 550).n, 2.55, 0.05);
  EXPECT_NEAR(Library("mica-muscovite", 589).n, 1.59, 0.01);
  EXPECT_NEAR(Library("clearcoat", 589).n, 1.49, 0.01);
}

// Bad input: refused with the field named (at submit, the coordinator runs these checks).
absl::Status Check(const std::string& text, double min_nm = 380, double max_nm = 780) {
  absl::StatusOr<Material> m = ParseMaterialText(text, "m");
  if (!m.ok()) return m.status();
  return ValidateMaterialOver(*m, min_nm, max_nm);
}

constexpr char kGlass[] = "layers { thickness_um: 1 ";
std::string Layer(const std::string& index) {
  return std::string(kGlass) + "refractive_index { " + index + " } }";
}

TEST(OpticalConstantsBadInput, NegativeKAndNonPositiveNAreRefused) {
  absl::Status s = Check(Layer("table { wavelength_nm: [400, 800] n: [1.5, 1.5] k: [0, -0.1] }"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("layers[0].refractive_index.table: k at row 1"));
  s = Check(Layer("table { wavelength_nm: [400, 800] n: [0, 1.5] }"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("layers[0].refractive_index.table: n at row 0"));
  s = Check(Layer("constant: -1"));
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.constant: n must be in (0"));
  s = Check(Layer("cauchy { a: 0 }"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("layers[0].refractive_index.cauchy: a must be"));
  s = Check(std::string(kGlass) + "refractive_index { } }");
  EXPECT_THAT(std::string(s.message()), HasSubstr("layers[0].refractive_index: needs one of"));
}

TEST(OpticalConstantsBadInput, UnsortedOrDuplicateWavelengthsAreRefusedAtTheirRow) {
  absl::Status s = Check(Layer(
      "table { wavelength_nm: [380, 450, 550, 500, 780] n: [1, 1, 1, 1, 1] k: [0, 0, 0, 0, 0] }"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.table: wavelengths not "
                        "increasing at row 3 (500 nm after 550 nm)"));
  s = Check(Layer("table { wavelength_nm: [380, 600, 600, 780] n: [1, 1, 1, 1] }"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("wavelengths not increasing at row 2"));
  s = Check(Layer("table { wavelength_nm: [380, 780] n: [1, 1, 1] }"));
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.table: wavelength_nm has 2"));
}

TEST(OpticalConstantsBadInput, ASellmeierPoleInsideTheSpectrumIsRefused) {
  // c = 0.25 um^2: a pole at 500 nm.
  const std::string text = Layer("sellmeier { b: [1.0] c_um2: [0.25] }");
  absl::Status s = Check(text);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.sellmeier: the pole of term 0"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("500 nm"));
  // Outside a job's spectrum (600-780 nm) the same formula is fine.
  EXPECT_TRUE(Check(text, 600, 780).ok()) << Check(text, 600, 780);
  // But n at 550 nm, which stands for the index where one value is needed, must exist.
  s = Check(Layer("sellmeier { b: [1.0] c_um2: [0.3025] }"), 600, 780);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.sellmeier: n at 550 nm"));
}

TEST(OpticalConstantsBadInput, AnUnknownLibraryNameListsTheKnownOnes) {
  absl::Status s = Check("backing { kind: BLACK refractive_index { library: \"Gold\" } }");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("backing.refractive_index.library: unknown name 'Gold'"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("known: Al, Ag, Au"));
}

// A kind that ignores the reflectance still has it checked: a NaN there was accepted and then
// failed to read back (Fuzz.material found it; the input is in tests/fuzz/corpus/material).
TEST(OpticalConstantsBadInput, ABackingReflectanceIsCheckedWhateverTheKind) {
  for (const char* kind : {"BLACK", "TRANSPARENT", "LAMBERTIAN"}) {
    absl::Status s = Check(std::string("backing { kind: ") + kind +
                           " reflectance { wavelength_nm: nan value: -0.9 } }");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << kind;
    EXPECT_THAT(std::string(s.message()), HasSubstr("backing.reflectance")) << kind;
    s = Check(std::string("backing { kind: ") + kind +
              " reflectance { wavelength_nm: 550 value: 0.5 } }");
    EXPECT_TRUE(s.ok()) << kind << ": " << s;
  }
}

TEST(OpticalConstantsBadInput, ATableThatMissesAnEndOfTheSpectrumSaysWhichEnd) {
  const std::string text = Layer("table { wavelength_nm: [400, 700] n: [1.5, 1.4] }");
  absl::Status s = Check(text);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].refractive_index.table: covers 400-700 nm"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("short end"));
  s = Check(text, 450, 780);
  EXPECT_THAT(std::string(s.message()), HasSubstr("long end"));
  EXPECT_TRUE(Check(text, 400, 700).ok());
  // A library table too: Al's ends at 800 nm.
  s = Check(Layer("library: \"Al\""), 380, 900);
  EXPECT_THAT(std::string(s.message()),
              StartsWith("layers[0].refractive_index.library 'Al': covers"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("long end"));
}

TEST(OpticalConstants, FilesWithoutTheNewFieldsKeepTheirRules) {
  // The legacy index keeps its [1, 10] range; an override replaces it.
  EXPECT_THAT(std::string(Check("layers { thickness_um: 1 index: 0.5 }").message()),
              HasSubstr("layers[0].index: index of refraction must be in [1, 10]"));
  EXPECT_TRUE(Check("layers { thickness_um: 1 index: 0 refractive_index { constant: 1.5 } }").ok());
  absl::StatusOr<Material> m = ParseMaterialText(
      "layers { optical_thickness_nm: 300 refractive_index { constant: 1.5 } }", "m");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_DOUBLE_EQ(LayerThicknessUm(m->layers(0)), 0.2);
  EXPECT_THAT(
      std::string(
          Check("layers { optical_thickness_nm: 300 refractive_index { library: \"BK7\" } }")
              .message()),
      HasSubstr("layers[0].optical_thickness_nm: a layer whose refractive_index varies"));
}

TEST(OpticalConstantsBadInput, FlakesNeedAnIndexAndALayerOfTheirOwn) {
  absl::Status s = Check(
      "layers { index: 1.5 thickness_um: 20 flakes { width_um: 10 thickness_um: 0.3 count: 5 } }");
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].flakes.refractive_index: flakes need"));
  s = Check(
      "layers { index: 1.5 thickness_um: 20 flakes { width_um: 10 thickness_um: 0.3 count: 5 "
      "refractive_index { library: \"Al\" } } platelets { width_um: 10 "
      "coating_optical_thickness_nm: 100 coating_index: 2.3 mica_index: 1.58 "
      "mica_min_thickness_nm: 300 mica_max_thickness_nm: 400 count: 5 } }");
  EXPECT_THAT(std::string(s.message()), HasSubstr("layers[0].flakes: a layer holds platelets or"));
  s = Check(
      "layers { index: 1.5 thickness_um: 20 flakes { width_um: 10 thickness_um: 0.3 count: 5 "
      "refractive_index { table { wavelength_nm: [400, 700] n: [1, 1] k: [5, 5] } } } }");
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("layers[0].flakes.refractive_index.table: covers 400-700 nm"));
  EXPECT_TRUE(Check("layers { index: 1.5 thickness_um: 20 flakes { width_um: 10 thickness_um: 0.3 "
                    "count: 5 refractive_index { library: \"Al\" } } }")
                  .ok());
}

}  // namespace
}  // namespace gonio::proto
