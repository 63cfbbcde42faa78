// Unit tests of the section 4 presets (issue 4): they exist under their names, parse and
// validate, carry the paper's parameters, document themselves, and their pigments are the blue
// and the red their comments say (CIELAB of the light through one sphere, client/colour).
#include "gonio/client/presets.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "colour.h"
#include "gonio/proto/material_io.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

using ::testing::HasSubstr;

TEST(Section4Presets, AreShippedUnderTheirNames) {
  const std::vector<std::string> names = client::ListPresets();
  for (const std::string& name : Section4Presets()) {
    EXPECT_TRUE(std::find(names.begin(), names.end(), name) != names.end()) << name;
  }
}

TEST(Section4Presets, ParseValidateAndDocumentThemselves) {
  for (const std::string& name : Section4Presets()) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    EXPECT_EQ(m->name(), name);
    EXPECT_FALSE(m->description().empty()) << name;
    absl::StatusOr<std::string> text = client::PresetText(name);
    ASSERT_TRUE(text.ok());
    EXPECT_THAT(*text, HasSubstr("Gondek, Meyer and Newman (1994)")) << name;
    EXPECT_THAT(*text, HasSubstr("material.proto")) << name;  // points at the format
  }
}

// Figure 6: 2 mm x 1.2 mm, 80 um spheres of index 2.0 in 1.3, l = 20 um, black undercoat.
TEST(Section4Presets, RoughPaintsAreThoseOfFigure6) {
  const std::vector<std::pair<std::string, double>> rms = {{"paint-rough-0", 0.0},
                                                           {"paint-rough-1.5", 1.5},
                                                           {"paint-rough-3", 3.0},
                                                           {"paint-rough-6", 6.0}};
  for (const auto& [name, sigma] : rms) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    EXPECT_EQ(proto::TileWidthUm(*m), 2000.0) << name;
    ASSERT_EQ(m->layers_size(), 1) << name;
    const proto::Layer& l = m->layers(0);
    EXPECT_EQ(l.index(), 1.3);
    EXPECT_EQ(proto::LayerThicknessUm(l), 1200.0);
    if (sigma == 0.0) {
      EXPECT_TRUE(l.top().has_flat()) << name;  // RMS 0 is the plane
    } else {
      ASSERT_TRUE(l.top().has_gaussian()) << name;
      EXPECT_EQ(l.top().gaussian().rms_height_um(), sigma);
      EXPECT_EQ(l.top().gaussian().correlation_length_um(), 20.0);
    }
    ASSERT_TRUE(l.has_spheres()) << name;
    EXPECT_EQ(l.spheres().diameter_um(), 80.0);
    EXPECT_EQ(l.spheres().index(), 2.0);
    EXPECT_EQ(l.spheres().volume_fraction(), 0.2);
    EXPECT_GT(l.spheres().absorption().value_size(), 0);
    EXPECT_FALSE(l.has_platelets());
    EXPECT_EQ(m->backing().kind(), proto::Backing::BLACK);
    EXPECT_EQ(proto::BackingIndex(*m), 1.3);  // index-matched: the undercoat does not reflect
  }
}

// Figure 7: the paint scaled as a whole, the pigment's alpha(lambda) unchanged.
TEST(Section4Presets, ParticlePaintsAreFigure6ScaledAsAWhole) {
  absl::StatusOr<proto::Material> base = Preset("paint-particle-80");
  ASSERT_TRUE(base.ok()) << base.status();
  for (double d : {80.0, 40.0, 20.0, 10.0}) {
    const std::string name = "paint-particle-" + std::to_string(static_cast<int>(d));
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    const double s = d / 80.0;
    EXPECT_EQ(proto::TileWidthUm(*m), 2000.0 * s) << name;
    ASSERT_EQ(m->layers_size(), 1);
    const proto::Layer& l = m->layers(0);
    EXPECT_EQ(proto::LayerThicknessUm(l), 1200.0 * s) << name;
    EXPECT_EQ(l.index(), 1.3);
    EXPECT_TRUE(l.top().has_flat());
    EXPECT_EQ(l.spheres().diameter_um(), d);
    EXPECT_EQ(l.spheres().index(), 2.0);
    EXPECT_EQ(l.spheres().volume_fraction(), base->layers(0).spheres().volume_fraction());
    EXPECT_EQ(l.spheres().absorption().SerializeAsString(),
              base->layers(0).spheres().absorption().SerializeAsString())
        << name << ": alpha(lambda) is the substance's, the same at every size";
    EXPECT_EQ(m->backing().kind(), proto::Backing::BLACK);
  }
}

TEST(Section4Presets, RoughInterfacesAreTheFigure6TopsAlone) {
  for (double sigma : {1.5, 3.0, 6.0}) {
    const std::string name = std::string("rough-interface-") + (sigma == 1.5   ? "1.5"
                                                                : sigma == 3.0 ? "3"
                                                                               : "6");
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    ASSERT_EQ(m->layers_size(), 1);
    const proto::Layer& l = m->layers(0);
    EXPECT_EQ(l.index(), 1.3);
    EXPECT_EQ(l.absorption().value_size(), 0) << "clear matrix";
    EXPECT_FALSE(l.has_spheres());
    EXPECT_FALSE(l.has_platelets());
    ASSERT_TRUE(l.top().has_gaussian());
    EXPECT_EQ(l.top().gaussian().rms_height_um(), sigma);
    EXPECT_EQ(l.top().gaussian().correlation_length_um(), 20.0);
    EXPECT_EQ(m->backing().kind(), proto::Backing::BLACK);
    EXPECT_EQ(proto::BackingIndex(*m), 1.3);
  }
}

// Figures 11-13: the platelets' numbers from the paper.
TEST(Section4Presets, InterferencePaintsAreThoseOfFigures11To13) {
  for (const std::string name : {"iridescent-blue", "pearl"}) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    ASSERT_EQ(m->layers_size(), 1);
    const proto::Layer& l = m->layers(0);
    ASSERT_TRUE(l.has_platelets()) << name;
    const proto::Platelets& p = l.platelets();
    const bool pearl = name == "pearl";
    EXPECT_EQ(p.coating_optical_thickness_nm(), pearl ? 122.0 : 310.0);
    EXPECT_EQ(l.index(), pearl ? 1.1 : 1.3);
    EXPECT_EQ(p.width_um(), 20.0);
    EXPECT_EQ(p.coating_index(), 2.3);
    EXPECT_EQ(p.mica_index(), 1.58);
    EXPECT_EQ(p.mica_min_thickness_nm(), 10.0);
    EXPECT_EQ(p.mica_max_thickness_nm(), 300.0);
    EXPECT_GT(p.tilt_sigma_deg(), 0.0);  // "slightly out of parallel"
    EXPECT_LE(p.tilt_sigma_deg(), 10.0);
    EXPECT_EQ(m->backing().kind(), proto::Backing::BLACK);
  }
}

TEST(Section4Presets, SunglassesAreACoatedTintedLensSeenFromBothSides) {
  absl::StatusOr<proto::Material> m = Preset("sunglasses");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->layers_size(), 2);
  EXPECT_TRUE(m->layers(0).has_optical_thickness_nm());  // the thin film
  EXPECT_LT(proto::LayerThicknessUm(m->layers(0)), 1.0);
  EXPECT_GT(m->layers(1).absorption().value_size(), 0);         // the tint
  EXPECT_EQ(m->backing().kind(), proto::Backing::TRANSPARENT);  // transmission too
}

double SpectrumAt(const proto::Spectrum& s, double nm) {
  const int n = s.value_size();
  if (nm <= s.wavelength_nm(0)) return s.value(0);
  if (nm >= s.wavelength_nm(n - 1)) return s.value(n - 1);
  int i = 1;
  while (s.wavelength_nm(i) < nm) ++i;
  const double f = (nm - s.wavelength_nm(i - 1)) / (s.wavelength_nm(i) - s.wavelength_nm(i - 1));
  return s.value(i - 1) + f * (s.value(i) - s.value(i - 1));
}

// CIELAB of white light once through a sphere's diameter, exp(-alpha d) (Bouguer).
client::Lab PigmentColour(const std::string& preset) {
  absl::StatusOr<proto::Material> m = Preset(preset);
  EXPECT_TRUE(m.ok()) << m.status();
  if (!m.ok()) return {};
  const proto::PigmentSpheres& s = m->layers(0).spheres();
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(OnePlan(0, 1, 40));
  std::vector<double> t;
  for (const proto::WavelengthBin& b : bins) {
    t.push_back(std::exp(-SpectrumAt(s.absorption(), b.center_nm) * s.diameter_um()));
  }
  absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(bins, t);
  EXPECT_TRUE(lab.ok()) << lab.status();
  return lab.ok() ? *lab : client::Lab{};
}

double HueDeg(const client::Lab& lab) {
  const double h = std::atan2(lab.b, lab.a) * 180.0 / std::numbers::pi;
  return h < 0 ? h + 360.0 : h;
}

TEST(Section4Presets, PigmentsAreABlueAndARed) {
  const client::Lab blue = PigmentColour("paint-rough-0");
  const client::Lab red = PigmentColour("paint-particle-80");
  std::printf("blue pigment through 80 um: L* %.1f a* %.1f b* %.1f C* %.1f h %.0f deg\n", blue.l,
              blue.a, blue.b, blue.Chroma(), HueDeg(blue));
  std::printf("red pigment through 80 um:  L* %.1f a* %.1f b* %.1f C* %.1f h %.0f deg\n", red.l,
              red.a, red.b, red.Chroma(), HueDeg(red));
  // CIELAB hue angles: blues lie at about 220-300 degrees (b* < 0), reds at about 10-60 (a* > 0).
  // One sphere is a weak filter (the paints' colours build up over many passes), hence C* > 20.
  EXPECT_GT(blue.Chroma(), 20.0);
  EXPECT_LT(blue.b, -20.0);
  EXPECT_GT(HueDeg(blue), 220.0);
  EXPECT_LT(HueDeg(blue), 300.0);
  EXPECT_GT(red.Chroma(), 20.0);
  EXPECT_GT(red.a, 20.0);
  EXPECT_GT(HueDeg(red), 10.0);
  EXPECT_LT(HueDeg(red), 60.0);
}

}  // namespace
}  // namespace gonio::paints
