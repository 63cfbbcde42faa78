// Issue 28 item 3, dispersion: where n varies across the spectrum, a refracted ray splits into
// one direction per bin. White-box (the ray tree's exits of one incident ray): a BK7 half-space
// at 45 degrees sends each bin along its own Snell direction with its own Fresnel power.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"
#include "ray_tree.h"

namespace gonio::worker {
namespace {

constexpr double kPi = 3.14159265358979323846;

proto::Material Parse(const std::string& text) {
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(text, "test");
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : proto::Material();
}

// Schott N-BK7 (its data sheet's Sellmeier coefficients), lambda in nm.
double Bk7(double nm) {
  const double l2 = nm * nm * 1e-6;
  return std::sqrt(1 + 1.03961212 * l2 / (l2 - 0.00600069867) +
                   0.231792344 * l2 / (l2 - 0.0200179144) + 1.01046945 * l2 / (l2 - 103.560653));
}

// Fresnel power reflectance of natural light from air into a clear n (Born and Wolf 1.5.3).
double DielectricR(double n, double theta) {
  const double ci = std::cos(theta), st = std::sin(theta) / n, ct = std::sqrt(1 - st * st);
  const double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
  return 0.5 * (rs * rs + rp * rp);
}

TEST(Dispersion, EachBinLeavesAlongItsOwnSnellDirectionWithItsFresnelPower) {
  const proto::Material m =
      Parse("backing { kind: TRANSPARENT refractive_index { library: \"BK7\" } }");
  proto::SamplingPlan plan;
  plan.add_theta_deg(45);
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  in.set_theta_deg(45);
  absl::StatusOr<std::unique_ptr<SampleGeometry>> g = SampleGeometry::Build(m);
  ASSERT_TRUE(g.ok()) << g.status();
  const Task task = MakeTask(g->get(), m, plan, 0, in);
  ChunkResult out;
  out.Reset(task.bins);
  RayTreeTracer tracer(task, &out);
  tracer.TraceIncident(0);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const int nb = task.bins;
  std::vector<double> t_power(nb, 0.0), r_power(nb, 0.0);
  double worst_sin = 0.0;
  std::map<int, int> directions_per_bin;
  for (size_t e = 0; e < out.samples.size(); ++e) {
    const Vec3& d = out.samples.direction[e];
    for (int b = 0; b < nb; ++b) {
      const double p = out.samples.power[e * nb + b];
      if (p == 0.0) continue;
      if (!out.samples.transmitted[e]) {
        r_power[b] += p;
        continue;
      }
      t_power[b] += p;
      ++directions_per_bin[b];
      // Snell: sin(theta_t) = sin(45) / n(lambda) at the bin's centre.
      const double sin_t = std::sqrt(d.x * d.x + d.y * d.y);
      const double expected = std::sin(kPi / 4) / Bk7(bins[size_t(b)].center_nm);
      worst_sin = std::max(worst_sin, std::abs(sin_t - expected));
      EXPECT_NEAR(sin_t, expected, 1e-12) << "bin " << b;
      EXPECT_LT(d.z, 0.0);
    }
  }
  double worst_power = 0.0;
  for (int b = 0; b < nb; ++b) {
    const double r = DielectricR(Bk7(bins[size_t(b)].center_nm), kPi / 4);
    EXPECT_NEAR(r_power[b], r, 1e-12) << "bin " << b;
    EXPECT_NEAR(t_power[b], 1.0 - r, 1e-12) << "bin " << b;
    worst_power = std::max({worst_power, std::abs(r_power[b] - r), std::abs(t_power[b] - 1 + r)});
    // s and p of one bin share its direction; no other bin's.
    EXPECT_EQ(directions_per_bin[b], 2) << "bin " << b;
  }
  std::printf(
      "BK7 at 45 deg: sin(theta_t) from %.6f (bin 0) to %.6f (bin %d); worst Snell error "
      "%.1e, worst R/T error %.1e\n",
      std::sin(kPi / 4) / Bk7(bins[0].center_nm),
      std::sin(kPi / 4) / Bk7(bins[size_t(nb - 1)].center_nm), nb - 1, worst_sin, worst_power);
}

// A 1 mm BK7 slab in air: its light refracted in and out per bin, bouncing inside in power (too
// thick to be coherent). The ledger closes per bin ray by ray, and R, T approach the incoherent
// slab's sum of the Fresnel series, per polarization: R' = R + T^2 R / (1 - R^2) = 2R / (1 + R).
TEST(Dispersion, AThickDispersiveSlabClosesItsLedgerAndAddsInPower) {
  const proto::Material m = Parse(
      "layers { thickness_um: 1000 refractive_index { library: \"BK7\" } }\n"
      "backing { kind: TRANSPARENT }");
  proto::SamplingPlan plan;
  plan.add_theta_deg(30);
  plan.set_rays(4000);
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  in.set_theta_deg(30);
  TraceOptions opts;
  opts.threads = 2;
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, in, opts);
  ASSERT_TRUE(t.ok()) << t.status();
  const proto::EnergyBalance& e = t->energy();
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  double worst = 0.0, mean_r = 0.0, mean_expected = 0.0;
  for (int b = 0; b < e.reflected_size(); ++b) {
    const double sum = e.reflected(b) + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b);
    EXPECT_NEAR(sum, 1.0, 1e-12) << "bin " << b;
    const double n = Bk7(bins[size_t(b)].center_nm), th = kPi / 6;
    const double ci = std::cos(th), st = std::sin(th) / n, ct = std::sqrt(1 - st * st);
    const double rs = std::pow((ci - n * ct) / (ci + n * ct), 2);
    const double rp = std::pow((n * ci - ct) / (n * ci + ct), 2);
    const double expected = 0.5 * (2 * rs / (1 + rs) + 2 * rp / (1 + rp));
    worst = std::max(worst, std::abs(e.reflected(b) - expected));
    mean_r += e.reflected(b) / e.reflected_size();
    mean_expected += expected / e.reflected_size();
  }
  std::printf(
      "1 mm BK7 slab at 30 deg: mean R %.5f (incoherent closed form %.5f), worst bin "
      "%.1e\n",
      mean_r, mean_expected, worst);
  // Roulette inside the slab: a few standard errors of 4000 rays.
  EXPECT_NEAR(mean_r, mean_expected, 3e-3);
  EXPECT_LT(worst, 1e-2);
}

// The scheme's cost (issue 28: "measure its cost"): one beam per bin where the index disperses,
// against the same traced per bin with a constant index, and the legacy real index traced ray by
// ray. Printed, not asserted (timings on a shared machine).
TEST(Dispersion, CostOfPerBinDirections) {
  proto::SamplingPlan plan;
  plan.add_theta_deg(45);
  plan.set_rays(20000);
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  in.set_theta_deg(45);
  TraceOptions opts;
  opts.threads = 1;
  opts.reuse_flat_trees = false;
  auto seconds = [&](const std::string& text) {
    const proto::Material m = Parse(text);
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, in, opts);
    EXPECT_TRUE(t.ok()) << t.status();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const double legacy = seconds("backing { kind: TRANSPARENT index: 1.5168 }");
  const double constant = seconds(
      "backing { kind: TRANSPARENT refractive_index { table { wavelength_nm: 550 n: 1.5168 k: "
      "1e-7 } } }");
  const double bk7 = seconds("backing { kind: TRANSPARENT refractive_index { library: \"BK7\" } }");
  std::printf(
      "20000 rays at 45 deg, 20 bins: legacy index %.3f s, per-bin constant %.3f s, "
      "dispersive BK7 (20 transmitted directions) %.3f s: %.1fx the legacy\n",
      legacy, constant, bk7, bk7 / legacy);
}

}  // namespace
}  // namespace gonio::worker
