// Issue 28 item 4: metallic flakes, opaque tilted platelets reflecting by complex Fresnel. Against
// the closed form of one flat flake under a clear coat, the ledger, and the flop of a metallic
// paint (bright near the mirror direction, dark away from it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"
#include "ray_tree.h"

namespace gonio::worker {
namespace {

using C = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

proto::Material Parse(const std::string& text) {
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(text, "test");
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : proto::Material();
}

// One flat aluminium-like flake 99 um wide in a 100 um tile (it covers f = 0.9801 of it) under
// 20 um of n 1.5 over a black n 1.5 half-space (no reflection below). At normal incidence a ray
// over the flake bounces between it and the top: R = r0 + (1 - r0)^2 f Rm / (1 - r0 Rm), Rm the
// flake's |(n - N) / (n + N)|^2 in the coat; the rest is absorbed.
TEST(Flakes, OneFlatFlakeUnderACoatIsItsClosedForm) {
  const C metal(0.96, -6.69);
  const proto::Material m = Parse(
      "tile_width_um: 100\n"
      "layers { index: 1.5 thickness_um: 20 flakes { width_um: 99 thickness_um: 0.5 count: 1 "
      "refractive_index { table { wavelength_nm: 550 n: 0.96 k: 6.69 } } } }\n"
      "backing { kind: BLACK index: 1.5 }");
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.set_rays(20000);
  plan.set_scatter_splits(64);  // every split followed: only the hit or miss is random
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  TraceOptions opts;
  opts.threads = 2;
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, in, opts);
  ASSERT_TRUE(t.ok()) << t.status();
  const double r0 = std::pow(0.5 / 2.5, 2), f = 0.99 * 0.99;
  const double rm = std::norm((1.5 - metal) / (1.5 + metal));
  const double expected = r0 + (1 - r0) * (1 - r0) * f * rm / (1 - r0 * rm);
  const proto::EnergyBalance& e = t->energy();
  // Binomial noise of the hit fraction over 20000 rays: sqrt(f (1 - f) / N) = 1e-3 of f.
  const double sigma = (expected - r0) * std::sqrt((1 - f) / (f * plan.rays()));
  for (int b = 0; b < e.reflected_size(); ++b) {
    EXPECT_NEAR(e.reflected(b), expected, 4 * sigma + 1e-9) << "bin " << b;
    EXPECT_EQ(e.transmitted(b), 0.0);
    const double sum = e.reflected(b) + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b);
    EXPECT_NEAR(sum, 1.0, 1e-12) << "bin " << b;
  }
  std::printf("one flake, f %.4f: R %.6f, closed form %.6f (4 sigma %.1e), ledger %.2e\n", f,
              e.reflected(0), expected, 4 * sigma,
              e.reflected(0) + e.absorbed(0) + e.cut_off(0) + e.lost(0) - 1.0);
}

// Issue 28's Must show: a single untilted flake at normal incidence reflects the metal's Fresnel R
// within 1e-3. The flake (Rakic's aluminium, per bin) lies in a layer of n 1 under air over a black
// n 1 half-space, so nothing else reflects; a ray that misses it is absorbed below. It is 99.9 um
// wide in a 100 um tile, covering f = 0.998: the reflected power over f is the flake's own R,
// up to the binomial noise of the hit fraction, sqrt((1 - f) / (f N)) = 1.4e-4 of R at 10^5 rays.
TEST(Flakes, AnUntiltedFlakeAtNormalIncidenceReflectsTheMetalsFresnel) {
  const proto::Material m = Parse(
      "tile_width_um: 100\n"
      "layers { index: 1.0 thickness_um: 5 flakes { width_um: 99.9 thickness_um: 0.3 count: 1 "
      "refractive_index { library: \"Al\" } } }\n"
      "backing { kind: BLACK index: 1.0 }");
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.set_rays(100000);
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  TraceOptions opts;
  opts.threads = 2;
  absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, 0, in, opts);
  ASSERT_TRUE(t.ok()) << t.status();
  const double f = 0.999 * 0.999;
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const proto::RefractiveIndex al = proto::LibraryIndex("Al")->index;
  double worst = 0.0;
  for (int b = 0; b < t->energy().reflected_size(); ++b) {
    // Bin-averaged |(1 - N) / (1 + N)|^2, N = n - ik across the bin (Simpson, 64 panels).
    const double lo = bins[size_t(b)].lo_nm, hi = bins[size_t(b)].hi_nm;
    double rm = 0.0;
    for (int k = 0; k <= 64; ++k) {
      const proto::OpticalConstant c = proto::EvaluateIndex(al, lo + (hi - lo) * k / 64.0);
      const C metal(c.n, -c.k);
      const double w = (k == 0 || k == 64) ? 1.0 : (k % 2 ? 4.0 : 2.0);
      rm += w * std::norm((1.0 - metal) / (1.0 + metal)) / (3.0 * 64.0);
    }
    const double flake_r = t->energy().reflected(b) / f;
    EXPECT_NEAR(flake_r, rm, 1e-3) << "bin " << b;
    worst = std::max(worst, std::abs(flake_r - rm));
  }
  std::printf("untilted Al flake at normal incidence: R(550)/f %.5f; worst |R/f - Fresnel| %.1e\n",
              t->energy().reflected(8) / f, worst);
}

// Aluminium flakes tilted 5 degrees (sigma) in a clear coat: the light they return is brightest
// at the mirror direction and falls away from it (the flop a metallic paint is made for); and the
// ledger closes in every bin whatever the roulette did.
TEST(Flakes, TiltedFlakesFlopAndCloseTheirLedger) {
  const proto::Material m = Parse(
      "tile_width_um: 200\n"
      "layers { index: 1.5 thickness_um: 30 flakes { width_um: 15 thickness_um: 0.3 "
      "tilt_sigma_deg: 5 volume_fraction: 0.05 refractive_index { library: \"Al\" } } }\n"
      "backing { kind: BLACK index: 1.5 }");
  proto::SamplingPlan plan;
  plan.add_theta_deg(45);
  plan = proto::WithDefaults(plan);
  proto::Direction in;
  in.set_theta_deg(45);
  absl::StatusOr<std::unique_ptr<SampleGeometry>> g = SampleGeometry::Build(m);
  ASSERT_TRUE(g.ok()) << g.status();
  ASSERT_GT((*g)->platelets().size(), 10u);
  const Task task = MakeTask(g->get(), m, plan, 0, in);
  ChunkResult out;
  out.Reset(task.bins);
  RayTreeTracer tracer(task, &out);
  const int rays = 20000;
  for (int i = 0; i < rays; ++i) tracer.TraceIncident(uint64_t(i));
  const int nb = task.bins;
  for (int b = 0; b < nb; ++b) {
    const double sum =
        out.reflected[b] + out.transmitted[b] + out.absorbed[b] + out.cut_off[b] + out.lost[b];
    EXPECT_NEAR(sum / rays, 1.0, 1e-12) << "bin " << b;
  }
  // Radiance-like: reflected power per steradian in bands of the angle from the mirror
  // direction, the specular reflection of the top (within 1 degree) left out.
  const Vec3 d = task.incident_dir;
  const Vec3 mirror(d.x, d.y, -d.z);
  const double edges[] = {2, 10, 20, 30, 45};
  std::vector<double> band(4, 0.0);
  for (size_t e = 0; e < out.samples.size(); ++e) {
    if (out.samples.transmitted[e]) continue;
    const Vec3& o = out.samples.direction[e];
    const double cosa = std::clamp(o.x * mirror.x + o.y * mirror.y + o.z * mirror.z, -1.0, 1.0);
    const double a = std::acos(cosa) * 180 / kPi;
    for (int k = 0; k < 4; ++k) {
      if (a >= edges[k] && a < edges[k + 1]) band[size_t(k)] += out.samples.power[e * nb + 10];
    }
  }
  for (int k = 0; k < 4; ++k) {
    const double solid =
        2 * kPi * (std::cos(edges[k] * kPi / 180) - std::cos(edges[k + 1] * kPi / 180));
    band[size_t(k)] /= solid * rays;
  }
  std::printf(
      "flakes at 45 deg, bin 10, power/sr by angle from the mirror: 2-10 %.4f, 10-20 "
      "%.4f, 20-30 %.4f, 30-45 %.4f\n",
      band[0], band[1], band[2], band[3]);
  EXPECT_GT(band[0], band[1]);
  EXPECT_GT(band[1], band[2]);
  EXPECT_GT(band[2], band[3]);
  EXPECT_GT(band[0], 10 * band[3]);
}

}  // namespace
}  // namespace gonio::worker
