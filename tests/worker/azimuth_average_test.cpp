// Orientation averaging (SamplingPlan.azimuth_average, issue 7): each incident ray meets the tile
// turned by its own random azimuth, so a task captures the BRDF averaged over the sample's
// orientations -- what an isotropic database (one sampled azimuth) claims to hold. A small tile
// of a Gaussian rough interface is strongly anisotropic (a few correlation lengths a side): lit
// from two azimuths, its records differ far beyond their noise unless averaged, and averaged
// they agree within it. Flat stacks are isotropic already and are never turned.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"

namespace gonio::worker {
namespace {

// Rough interface (RMS 3 um, l 20 um) on a tile of 5 correlation lengths over clear n 1.3 on
// black: one realisation with few facets, so its lobe is visibly not symmetric about the plane
// of incidence.
proto::Material SmallRoughTile() {
  proto::Material m;
  m.set_name("small-rough-tile");
  m.set_tile_width_um(100);
  proto::Layer* l = m.add_layers();
  l->set_name("matrix");
  l->set_index(1.3);
  l->set_thickness_um(50);
  proto::GaussianRough* g = l->mutable_top()->mutable_gaussian();
  g->set_rms_height_um(3);
  g->set_correlation_length_um(20);
  g->set_seed(7);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

// A uniform subdivision to level 3 (the paper's criterion with a vanishing tolerance): both
// tasks get the same cells, and the capture frame turns with the incident azimuth
// (ReflectionTransform), so equal keys are equal directions relative to the light.
proto::SamplingPlan UniformPlan(double phi, bool set_average, bool average) {
  proto::SamplingPlan p;
  p.add_theta_deg(40);
  p.add_phi_deg(phi);
  p.set_rays(100000);
  p.set_wavelengths(1);
  p.set_max_level(3);
  p.set_subdivision_significance(1);
  p.set_subdivision_tolerance(1e-9);
  p.set_min_rays_per_cell(1);
  if (set_average) p.set_azimuth_average(average);
  return proto::WithDefaults(p);
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double phi) {
  proto::Direction d;
  d.set_theta_deg(40);
  d.set_phi_deg(phi);
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, d);
  EXPECT_TRUE(t.ok()) << t.status();
  return t.ok() ? *t : proto::CaptureTree();
}

// Chi-square per degree of freedom of the reflected records of two trees over the keys either
// holds: sum (a - b)^2 / (var_a + var_b), over keys whose records are within 15% Monte Carlo
// error (enough exits for the difference to be Gaussian).
double ChiSquarePerKey(const proto::CaptureTree& a, const proto::CaptureTree& b, int* keys) {
  std::map<uint64_t, std::pair<double, double>> ra, rb;
  for (const proto::CellRecord& r : a.records()) {
    if (!r.transmitted()) ra[r.key()] = {r.ratio(0), r.variance(0)};
  }
  for (const proto::CellRecord& r : b.records()) {
    if (!r.transmitted()) rb[r.key()] = {r.ratio(0), r.variance(0)};
  }
  double chi2 = 0;
  *keys = 0;
  for (const auto& [key, va] : ra) {
    auto it = rb.find(key);
    if (it == rb.end()) continue;
    const auto& vb = it->second;
    if (!(std::sqrt(va.second) < 0.15 * va.first)) continue;
    chi2 += (va.first - vb.first) * (va.first - vb.first) / (va.second + vb.second);
    ++*keys;
  }
  return *keys > 0 ? chi2 / *keys : 0.0;
}

TEST(AzimuthAverage, OneTileLitFromTwoAzimuthsAgreesOnlyWhenAveraged) {
  const proto::Material m = SmallRoughTile();
  int keys = 0;
  // Default for a plan of one azimuth: averaged.
  const double averaged = ChiSquarePerKey(Trace(m, UniformPlan(0, false, false), 0),
                                          Trace(m, UniformPlan(73, false, false), 73), &keys);
  std::printf("averaged (the default): chi2 per key %.2f over %d keys\n", averaged, keys);
  EXPECT_GT(keys, 40);
  const int averaged_keys = keys;
  const double raw = ChiSquarePerKey(Trace(m, UniformPlan(0, true, false), 0),
                                     Trace(m, UniformPlan(73, true, false), 73), &keys);
  std::printf("not averaged: chi2 per key %.2f over %d keys\n", raw, keys);
  EXPECT_GT(keys, 40);
  // Averaged, the two are the same BRDF: chi2 per key near 1 (the 5-sigma band of a chi-square
  // mean over ~100 keys is about 1 +- 0.7). Not averaged, the tile's own anisotropy shows.
  EXPECT_LT(averaged, 1.0 + 5.0 * std::sqrt(2.0 / averaged_keys));
  EXPECT_GT(raw, 10.0);
}

// Issue 26 item 4: averaging is the default for the (statistically isotropic) material whatever
// the plan's azimuths, so a plan of two azimuths that does not say equals the explicit on, and
// the explicit off (--orientation fixed) traces the tile as placed.
TEST(AzimuthAverage, DefaultIsAveragedWhateverThePlansAzimuths) {
  const proto::Material m = SmallRoughTile();
  proto::SamplingPlan two = UniformPlan(0, false, false);
  two.add_phi_deg(90);
  proto::SamplingPlan two_off = two;
  two_off.set_azimuth_average(false);
  proto::SamplingPlan two_on = two;
  two_on.set_azimuth_average(true);
  const proto::CaptureTree a = Trace(m, two, 0), b = Trace(m, two_on, 0), c = Trace(m, two_off, 0);
  ASSERT_EQ(a.records_size(), b.records_size());
  for (int i = 0; i < a.records_size(); ++i)
    EXPECT_EQ(a.records(i).ratio(0), b.records(i).ratio(0));
  bool differs = a.records_size() != c.records_size();
  for (int i = 0; i < std::min(a.records_size(), c.records_size()); ++i) {
    differs |= a.records(i).ratio(0) != c.records(i).ratio(0);
  }
  EXPECT_TRUE(differs) << "azimuth_average: false must trace the tile as placed";
}

TEST(AzimuthAverage, FlatStacksAreNeverTurned) {
  proto::Material film;
  film.set_name("film");
  proto::Layer* l = film.add_layers();
  l->set_name("film");
  l->set_index(1.5);
  l->set_optical_thickness_nm(310.5);
  film.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  film.mutable_backing()->set_index(1.0);
  const proto::CaptureTree on = Trace(film, UniformPlan(0, true, true), 0);
  const proto::CaptureTree off = Trace(film, UniformPlan(0, true, false), 0);
  ASSERT_EQ(on.records_size(), off.records_size());
  for (int i = 0; i < on.records_size(); ++i) {
    EXPECT_EQ(on.records(i).key(), off.records(i).key());
    EXPECT_EQ(on.records(i).ratio(0), off.records(i).ratio(0));
  }
}

}  // namespace
}  // namespace gonio::worker
