// Rouletted amplitudes in coherent sums (issue 9 item 4). Russian roulette keeps a survivor's
// power unbiased by scaling its field by 1 / sqrt(p); a cross term that field entered would have
// expectation sqrt(p) times the true one, so the survivor starts a new coherence group instead
// (worker/ray_tree.cpp, Interact): its exits add in power to its relatives'.
//
// The scene makes that choice visible in closed form. Scattered rays (an index-matched top with a
// vanishing roughness: no optical effect, but every ray behind it is "scattered" and follows the
// scattered rules) meet a thin, high-index film between two media of index 1.5 at normal
// incidence. Its top is rough by 1e-12 um too: a film between flat faces is a coherent stack,
// traced in closed form (issue 25, tests/paints/coated_systems_test.cpp), while this one is traced
// ray by ray, which is what this test is about. Face reflectance R = ((4 - 1.5) / 5.5)^2, T = 1 -
// R. The plan's power threshold lies between R T and R, so the film's first face splits
// deterministically (the reflection r0 is kept) and every later event inside the film plays
// roulette, its survivor carrying T. Then, with rouletted children in new groups, every incident
// ray reflects exactly R + T B, B = 1 when the survivor leaves upwards (probability R T / (1 - R^2)
// = R / (1 + R)), so
//   E[R] = R + T R / (1 + R) = 2 R / (1 + R)   in every bin, and R + T = 1 ray by ray.
// A survivor that kept its group would enter r0's cluster with its scaled field: R would vary
// with wavelength by the biased cross term (~0.1 here) and the ledger would not balance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"

namespace gonio::worker {
namespace {

TEST(RouletteCoherence, RoulettedSurvivorsAddInPowerToTheirRelatives) {
  constexpr double kMatrix = 1.5, kFilm = 4.0;
  proto::Material m;
  m.set_ambient_index(kMatrix);
  m.set_tile_width_um(20);
  proto::Layer* top = m.add_layers();
  top->set_index(kMatrix);
  top->set_thickness_um(2);
  proto::GaussianRough* g = top->mutable_top()->mutable_gaussian();
  g->set_rms_height_um(1e-12);  // slopes ~1e-12: exits stay parallel within kSameDirection
  g->set_correlation_length_um(1);
  g->set_seed(3);
  proto::Layer* film = m.add_layers();
  film->set_index(kFilm);
  film->set_optical_thickness_nm(250);  // thin: the cross terms survive the bin average
  proto::GaussianRough* fg = film->mutable_top()->mutable_gaussian();
  fg->set_rms_height_um(1e-12);  // not a coherent stack: its waves are traced as rays
  fg->set_correlation_length_um(1);
  fg->set_seed(4);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(kMatrix);

  const double r = (kFilm - kMatrix) / (kFilm + kMatrix), R = r * r, T = 1 - R;
  constexpr uint64_t kRays = 20000;
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.set_rays(kRays);
  plan.set_wavelengths(20);
  plan.set_power_threshold(0.5 * (R + R * T));  // R T < threshold < R
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  in.set_theta_deg(0);
  TraceOptions opts;
  opts.threads = 2;
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, in, opts);
  ASSERT_TRUE(t.ok()) << t.status();
  const proto::EnergyBalance& e = t->energy();

  const double expected = 2 * R / (1 + R);
  const double q = R / (1 + R);  // the survivor leaves upwards
  const double sigma = T * std::sqrt(q * (1 - q) / double(kRays));
  double worst = 0, worst_residual = 0, lo = 1, hi = 0;
  for (int b = 0; b < e.reflected_size(); ++b) {
    const double rb = e.reflected(b);
    lo = std::min(lo, rb);
    hi = std::max(hi, rb);
    worst = std::max(worst, std::abs(rb - expected));
    const double residual = rb + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b) - 1.0;
    worst_residual = std::max(worst_residual, std::abs(residual));
    EXPECT_NEAR(rb, expected, 4 * sigma) << "bin " << b << " (" << t->wavelength_nm(b) << " nm)";
    EXPECT_NEAR(residual, 0.0, 1e-9) << "bin " << b;
  }
  // The coherent film, for scale: what a complete tree would give (symmetric film, phase
  // delta = 4 pi n d / lambda at the bin centre).
  const double lambda = t->wavelength_nm(0), delta = 4 * M_PI * 250.0 / lambda;
  const double airy = 2 * R * (1 - std::cos(delta)) / (1 + R * R - 2 * R * std::cos(delta));
  std::printf(
      "R per bin %.4f .. %.4f, expected 2R/(1+R) = %.4f (MC sigma %.4f); max |R - "
      "expected| %.4f; max |energy residual| %.1e; coherent film at %.0f nm: %.4f\n",
      lo, hi, expected, sigma, worst, worst_residual, lambda, airy);
  // The spectrum is flat: every bin followed the same rouletted paths with the same weights.
  EXPECT_LE(hi - lo, 1e-12);
}

}  // namespace
}  // namespace gonio::worker
