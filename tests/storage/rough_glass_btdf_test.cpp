// Issue 26, against Walter between samples: the BTDF of a rough glass half-space (Gaussian top of
// RMS height 1.5 um and correlation length 20 um, so Beckmann alpha = 2 sigma / l = 0.15, over
// a clear backing of the same index 1.5) at theta_i 30, in its transmitted lobe's core (Walter's
// f above 30% of its peak), within 10% of the microfacet BTDF of Walter, Marschner, Li and
// Torrance (EGSR 2007, eq. 21 with the Beckmann D and its exact Smith G; tests/storage/walter.h).
// Traced with the real tracer; one wavelength bin (the interface is clear). At 4 x 10^5 rays the
// worst lobe-core point is 6.4% off (theta_t 22.5, phi 185, 3 degrees past the peak at 19.5-20;
// the plane of incidence within 5.1%), in ~10 s. The 12% was the capture's resolution, not
// the model: at 4 x 10^4 rays the tree's cells in the narrow lobe (its core spans ~6 degrees) are
// coarser and the worst point is 38% off; Walter with alpha 0.165 instead of 2 sigma / l = 0.15
// is 23% off against the same 4 x 10^5-ray capture, so the mapping holds to a few percent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "gonio/storage/query.h"
#include "traced.h"
#include "walter.h"

namespace gonio::storage {
namespace {

constexpr double kIndex = 1.5;
constexpr double kAlpha = 2 * 1.5 / 20.0;

proto::Material RoughGlass() {
  proto::Material m = testing::Preset("rough-interface-1.5");
  m.set_name("rough-glass");
  m.mutable_layers(0)->set_index(kIndex);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(kIndex);
  return m;
}

struct Point {
  double theta_t, phi, model, f;
};

// Every direction theta_t 0..45 (from -z) step 0.5, phi_o every 5 degrees, where Walter's BTDF
// exceeds 30% of its peak over that grid; the query's value beside it.
std::vector<Point> LobeCore(const BrdfQuery& q, const Vec3& in) {
  std::vector<Point> pts;
  double peak = 0;
  for (int a = 0; a <= 90; ++a) {
    for (int p = 0; p < 360; p += 5) {
      const double t = 0.5 * a;
      const double m = testing::WalterBtdf(in, DirectionFromAngles(180 - t, p), kAlpha, kIndex);
      peak = std::max(peak, m);
      pts.push_back({t, double(p), m, 0});
    }
  }
  std::vector<Point> core;
  for (Point& pt : pts) {
    if (pt.model < 0.3 * peak) continue;
    double f = 0;
    EXPECT_TRUE(q.Evaluate(in, DirectionFromAngles(180 - pt.theta_t, pt.phi), &f).ok());
    pt.f = f;
    core.push_back(pt);
  }
  return core;
}

TEST(RoughGlassBtdf, TransmittedLobeCoreWithinTenPercentOfWalter) {
  const BrdfDatabase db = testing::TraceJob(RoughGlass(), testing::MakePlan({30}, 400000, 1));
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(db.sphere);
  ASSERT_TRUE(q.ok()) << q.status();
  const Vec3 in = DirectionFromAngles(30, 0);
  const std::vector<Point> core = LobeCore(**q, in);
  ASSERT_GT(core.size(), 30u);
  double worst = 0;
  const Point* at = nullptr;
  for (const Point& p : core) {
    const double rel = std::abs(p.f / p.model - 1);
    if (rel > worst) worst = rel, at = &p;
  }
  // The plane of incidence, for the record.
  for (const Point& p : core) {
    if (p.phi == 180 || p.phi == 0) {
      std::printf("  theta_t %5.1f phi %3.0f: Walter %.4f query %.4f (%+.3f)\n", p.theta_t, p.phi,
                  p.model, p.f, p.f / p.model - 1);
    }
  }
  std::printf(
      "%zu lobe-core points: worst %.4f at theta_t %.1f phi %.0f (Walter %.4f, query %.4f)\n",
      core.size(), worst, at->theta_t, at->phi, at->model, at->f);
  EXPECT_LE(worst, 0.10);
}

}  // namespace
}  // namespace gonio::storage
