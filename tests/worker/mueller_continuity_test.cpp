// The Mueller BRDF between cells and samples (issue 32 item 2: "the same continuity and
// interpolation as the power BRDF; a rotation of the reference frames for any (wi, wo)").
//  - Mirror symmetry: a rough dielectric (rough-interface-6's top: Beckmann alpha 0.6, n 1.3 on
//    black) seen in its plane of incidence has m02 = m03 = m12 = m13 = m20 = m21 = m30 = m31 = 0
//    exactly; the query must give them within a few standard errors of the records, at a sampled
//    and at a between-sample theta_i.
//  - Continuity in azimuth: m01 / m00 and m22 / m00 move no more between 0.5-degree steps of the
//    exit azimuth than a few times the power BRDF's own relative step.
//  - Between sampled thetas: a narrower lobe's query at 35 degrees from samples at 30 and 40
//    against a trace at 35.
//  - Rotation covariance: a hand-made sphere whose Mueller BRDF is one fixed matrix in frames
//    tied to the laboratory (x axes the transverse parts of the lab's x) rather than to each
//    (wi, wo), sampled at four incident azimuths: EvaluateMueller turned into the lab frames
//    gives that matrix at any incident azimuth, sampled or between samples, and any exit.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/mueller.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "gonio/worker/tracer.h"

namespace gonio::worker {
namespace {

using storage::Mueller;

proto::Direction Dir(double theta, double phi) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

// rough-interface-6's top on a smaller tile (20 correlation lengths a side).
proto::Material RoughInterface() {
  proto::Material m;
  m.set_ambient_index(1.0);
  m.set_tile_width_um(400);
  proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(1200);
  l->mutable_top()->mutable_gaussian()->set_rms_height_um(6);
  l->mutable_top()->mutable_gaussian()->set_correlation_length_um(20);
  l->mutable_top()->mutable_gaussian()->set_seed(1994);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

struct Traced {
  proto::BrdfSphere sphere;
  std::shared_ptr<const storage::BrdfQuery> query;
  // Median standard errors over M00 of the records' symmetric-zero elements: linear, circular.
  double noise[2] = {0, 0};
};

constexpr int kLinearZero[4] = {2, 6, 8, 9};      // m02, m12, m20, m21
constexpr int kCircularZero[4] = {3, 7, 12, 13};  // m03, m13, m30, m31

// One trace for the tests below (about 2 s).
const Traced& RoughSphere() {
  static const Traced* traced = [] {
    auto* t = new Traced;
    proto::SamplingPlan p;
    for (double th : {20.0, 30.0, 40.0}) p.add_theta_deg(th);
    p.set_rays(100000);
    p.set_wavelengths(2);
    p.set_polarimetric(true);
    const proto::SamplingPlan plan = proto::WithDefaults(p);
    const proto::Material m = RoughInterface();
    std::vector<proto::CaptureTree> trees;
    for (int i = 0; i < plan.theta_deg_size(); ++i) {
      absl::StatusOr<proto::CaptureTree> tree =
          TraceTask(m, plan, uint32_t(i), Dir(plan.theta_deg(i), 0));
      EXPECT_TRUE(tree.ok()) << tree.status();
      trees.push_back(*std::move(tree));
    }
    absl::StatusOr<proto::BrdfSphere> s = storage::MergeCaptureTrees(m, plan, std::move(trees));
    EXPECT_TRUE(s.ok()) << s.status();
    t->sphere = *s;
    auto q = storage::BrdfQuery::Create(t->sphere);
    EXPECT_TRUE(q.ok()) << q.status();
    t->query = *q;
    // The records' noise in the lobe (M00 above 10% of the brightest cell average): the median
    // standard error over M00 of the linear (m02, m12, m20, m21) and of the circular (m03, m13,
    // m30, m31) symmetric zeros.
    double top = 0;
    for (const proto::IncidentSample& in : s->incident()) {
      for (const proto::CellRecord& r : in.records()) {
        top = std::max(top, r.ratio(0) / storage::CellSolidAngle(r.key()));
      }
    }
    for (int part = 0; part < 2; ++part) {
      std::vector<double> se;
      for (const proto::IncidentSample& in : s->incident()) {
        for (const proto::CellRecord& r : in.records()) {
          if (r.transmitted() || r.ratio(0) / storage::CellSolidAngle(r.key()) < 0.1 * top) {
            continue;
          }
          for (int k : part == 0 ? kLinearZero : kCircularZero) {
            se.push_back(std::sqrt(r.mueller_variance(k)) / r.ratio(0));
          }
        }
      }
      std::sort(se.begin(), se.end());
      t->noise[part] = se.empty() ? 0.0 : se[se.size() / 2];
    }
    return t;
  }();
  return *traced;
}

TEST(MuellerContinuityTest, InPlaneSymmetricElementsVanish) {
  const Traced& t = RoughSphere();

  ASSERT_TRUE(t.query->polarimetric());
  const int bins = t.query->bins();
  std::vector<double> m(16 * size_t(bins));
  for (double ti : {30.0, 35.0}) {
    double worst[2] = {0, 0}, worst_at[2] = {0, 0}, polar = 0;
    int n = 0;
    // The plane of incidence: backward (phi_o 0) and forward (phi_o 180) out to 80 degrees.
    for (double to = -80; to <= 80; to += 1) {
      const Vec3 out = DirectionFromAngles(std::abs(to), to < 0 ? 0.0 : 180.0);
      ASSERT_TRUE(t.query->EvaluateMueller(Dir(ti, 0), out, m.data()).ok());
      for (int b = 0; b < bins; ++b) {
        const double* mb = &m[16 * size_t(b)];
        if (!(mb[0] > 0)) continue;
        for (int part = 0; part < 2; ++part) {
          for (int k : part == 0 ? kLinearZero : kCircularZero) {
            if (std::abs(mb[k]) / mb[0] > worst[part]) {
              worst[part] = std::abs(mb[k]) / mb[0], worst_at[part] = to;
            }
          }
        }
        polar += std::abs(mb[1]) / mb[0];
        ++n;
      }
    }
    std::printf(
        "theta_i %.0f, plane of incidence: worst |m_ij| / m00 of the mirror-symmetric zeros, "
        "linear %.4f (at theta_o %+.0f; the records' median standard error %.4f), circular %.2e "
        "(at %+.0f; %.2e); mean |m01| / m00 %.3f\n",
        ti, worst[0], worst_at[0], t.noise[0], worst[1], worst_at[1], t.noise[1], polar / n);
    EXPECT_GT(polar / n, 0.1) << "the lobe must polarize for the test to mean anything";
    EXPECT_LT(worst[0], 3 * t.noise[0]) << "theta_i " << ti << ", theta_o " << worst_at[0];
    // A dielectric's real Fresnel coefficients give no circular part at all here.
    EXPECT_LE(worst[1], std::max(3 * t.noise[1], 1e-12))
        << "theta_i " << ti << ", theta_o " << worst_at[1];
  }
}

// A jump is a step out of line with its neighbours: per element the largest deviation of a step
// from the mean of the steps beside it (a second difference; a smooth curve's is ~ f'' h^2, a
// jump's is the jump), against the power BRDF's own largest relative step over the sweep.
TEST(MuellerContinuityTest, AzimuthSweepIsContinuous) {
  const Traced& t = RoughSphere();
  const int bins = t.query->bins();
  std::vector<double> m(16 * size_t(bins));
  for (double ti : {30.0, 35.0}) {
    for (double to : {35.0, 60.0}) {
      // Per bin: m00, m01 / m00 and m22 / m00 along the sweep.
      std::vector<std::array<double, 3>> v[8];
      for (int k = 0; k <= 720; ++k) {
        const double phi = 0.5 * k;
        ASSERT_TRUE(
            t.query->EvaluateMueller(Dir(ti, 0), DirectionFromAngles(to, phi), m.data()).ok());
        for (int b = 0; b < bins && b < 8; ++b) {
          const double* c = &m[16 * size_t(b)];
          ASSERT_GT(c[0], 0);
          v[b].push_back({c[0], c[1] / c[0], c[10] / c[0]});
        }
      }
      double step00 = 0, step[3] = {0, 0, 0}, jump[3] = {0, 0, 0}, at[3] = {0, 0, 0};
      for (int b = 0; b < bins && b < 8; ++b) {
        const std::vector<std::array<double, 3>>& x = v[b];
        for (size_t k = 1; k < x.size(); ++k) {
          step00 =
              std::max(step00, std::abs(x[k][0] - x[k - 1][0]) / (0.5 * (x[k][0] + x[k - 1][0])));
          for (int e = 1; e < 3; ++e) {
            const double d = x[k][e] - x[k - 1][e];
            step[e] = std::max(step[e], std::abs(d));
            if (k < 2 || k + 1 >= x.size()) continue;
            const double around = 0.5 * ((x[k - 1][e] - x[k - 2][e]) + (x[k + 1][e] - x[k][e]));
            if (std::abs(d - around) > jump[e]) jump[e] = std::abs(d - around), at[e] = 0.5 * k;
          }
        }
      }
      std::printf(
          "theta_i %.0f, theta_o %.0f, phi_o in 0.5-degree steps: the power's largest relative "
          "step %.4f; m01 / m00 largest step %.4f, largest jump %.5f (at %.1f); m22 / m00 %.4f, "
          "%.5f (at %.1f)\n",
          ti, to, step00, step[1], jump[1], at[1], step[2], jump[2], at[2]);
      EXPECT_LT(jump[1], step00) << ti << " " << to << " at phi_o " << at[1];
      EXPECT_LT(jump[2], step00) << ti << " " << to << " at phi_o " << at[2];
    }
  }
}

// Between sampled thetas a lobe is lined up by a partial Tr (query.cpp, gamma): each sample's
// matrices turned through that lookup into the query's frames. A narrower lobe (Beckmann alpha
// 0.15, gamma 0.55) sampled at 30 and 40 degrees and queried at 35, against a trace at 35:
// the off-diagonal elements over the lobe.
TEST(MuellerContinuityTest, BetweenSampledThetasIsADirectTrace) {
  proto::Material m = RoughInterface();
  m.mutable_layers(0)->mutable_top()->mutable_gaussian()->set_rms_height_um(1.5);
  auto sphere = [&](const std::vector<double>& th) {
    proto::SamplingPlan p;
    for (double t : th) p.add_theta_deg(t);
    p.set_rays(100000);
    p.set_wavelengths(1);
    p.set_polarimetric(true);
    const proto::SamplingPlan plan = proto::WithDefaults(p);
    std::vector<proto::CaptureTree> trees;
    for (size_t i = 0; i < th.size(); ++i) {
      absl::StatusOr<proto::CaptureTree> t = TraceTask(m, plan, uint32_t(i), Dir(th[i], 0));
      EXPECT_TRUE(t.ok()) << t.status();
      trees.push_back(*std::move(t));
    }
    absl::StatusOr<proto::BrdfSphere> s = storage::MergeCaptureTrees(m, plan, std::move(trees));
    EXPECT_TRUE(s.ok()) << s.status();
    return *storage::BrdfQuery::Create(*s);
  };
  const auto between = sphere({30, 40}), direct = sphere({35});
  double top = 0;
  double a[16], b[16];
  for (double t = 20; t < 60; t += 1) {
    ASSERT_TRUE(direct->EvaluateMueller(Dir(35, 0), DirectionFromAngles(t, 180), b).ok());
    top = std::max(top, b[0]);
  }
  std::vector<double> err;
  for (double t = 15; t <= 65; t += 2.5) {
    for (double phi = 140; phi <= 220; phi += 2.5) {
      const Vec3 out = DirectionFromAngles(t, phi);
      ASSERT_TRUE(between->EvaluateMueller(Dir(35, 0), out, a).ok());
      ASSERT_TRUE(direct->EvaluateMueller(Dir(35, 0), out, b).ok());
      if (b[0] < 0.3 * top) continue;
      for (int k : {2, 6, 8, 9}) err.push_back(std::abs(a[k] / a[0] - b[k] / b[0]));
    }
  }
  std::sort(err.begin(), err.end());
  const double med = err[err.size() / 2], p90 = err[size_t(0.9 * (err.size() - 1))];
  std::printf(
      "between 30 and 40 against a trace at 35 over the lobe (%zu values): |d m02, m12, "
      "m20, m21| median %.4f, 90th %.4f\n",
      err.size(), med, p90);
  // 0.0042 and 0.016 measured. (Without the turn into the query's frames it is 0.0051 and 0.014:
  // the lookup's tilt, gamma 5 degrees here, turns the frames less than the noise shows.)
  EXPECT_LT(med, 0.01);
  EXPECT_LT(p90, 0.04);
}

// Stokes frames tied to the laboratory, smooth over the upper hemisphere: for light along k, x is
// a fixed lab vector u turned by the smallest rotation taking a tilted pole p to w = +-k (the
// one of z > 0); p is 25 degrees off the normal, so no frame query_index.cpp keeps is this one.
Vec3 LabX(const Vec3& k) {
  const Vec3 w = k.z >= 0 ? k : -k;
  const Vec3 p = Normalize(Vec3(0.35, 0.25, 1)), u = Normalize(Cross(Vec3(0, 1, 0), p));
  const Vec3 a = Cross(p, w);
  const double c = Dot(p, w);
  return u * c + Cross(a, u) + a * (Dot(a, u) / (1 + c));  // Rodrigues, axis p x w
}

// The lab-frame Mueller BRDF of the hand-made sphere: a partial polarizer (diattenuation 0.6
// along the lab's x, retardance 50 degrees), as a product of realizable pieces. 1/sr.
Mueller LabMatrix() {
  const double d = 0.6, c2 = std::sqrt(1 - d * d), del = Radians(50);
  const double f = 0.2;  // M00 = f / pi
  const Mueller dia = {1, d, 0, 0, d, 1, 0, 0, 0, 0, c2, 0, 0, 0, 0, c2};
  const Mueller ret = {1,
                       0,
                       0,
                       0,
                       0,
                       1,
                       0,
                       0,
                       0,
                       0,
                       std::cos(del),
                       std::sin(del),
                       0,
                       0,
                       -std::sin(del),
                       std::cos(del)};
  Mueller m = storage::Multiply(ret, dia);
  for (double& v : m) v *= f / kPi;
  return m;
}

// The lab matrix in the s/p frames of (wi, wo) (storage/mueller.h), for the material turned by
// `turn` degrees about the normal (its lab frames turned with it).
Mueller InStokesFrames(const Vec3& wi, const Vec3& wo, double turn = 0) {
  const Vec3 ki = -wi;
  const double phi = std::atan2(wi.y, wi.x);
  const Vec3 h(-std::cos(phi), -std::sin(phi), 0);
  Vec3 xi, yi, xo, yo;
  storage::StokesFrame(ki, h, &xi, &yi);
  storage::StokesFrame(wo, h, &xo, &yo);
  const double c = std::cos(Radians(turn)), s = std::sin(Radians(turn));
  auto rz = [&](const Vec3& v, double sign) {
    return Vec3(c * v.x - sign * s * v.y, sign * s * v.x + c * v.y, v.z);
  };
  // The turned material's lab x at k: Rz LabX(Rz^-1 k).
  const Vec3 li = rz(LabX(rz(ki, -1)), 1), lo = rz(LabX(rz(wo, -1)), 1);
  return storage::RotateFrames(LabMatrix(), ki, li, xi, wo, lo, xo);
}

// A hand-made sphere of surface-frame records at level 4 over the upper hemisphere, theta_i 40
// at the azimuths `phis`: each record's matrices are the lab matrix in the s/p frames of its
// centre, times its projected solid angle (what a cell of that material would capture).
proto::BrdfSphere LabSphere(const std::vector<double>& phis) {
  proto::BrdfSphere sphere;
  sphere.add_wavelength_nm(550);
  sphere.set_min_nm(540);
  sphere.set_max_nm(560);
  std::vector<storage::CellKey> keys;
  for (int r = 0; r < 8; ++r) {
    std::vector<storage::CellKey> level = {storage::RootKey(r)};
    if (storage::CellCenter(level[0]).z < 0) continue;
    for (int l = 0; l < 4; ++l) {
      std::vector<storage::CellKey> next;
      for (storage::CellKey k : level)
        for (int c = 0; c < 4; ++c) next.push_back(storage::ChildKey(k, c));
      level = next;
    }
    keys.insert(keys.end(), level.begin(), level.end());
  }
  std::sort(keys.begin(), keys.end());
  for (double phi : phis) {
    proto::IncidentSample* s = sphere.add_incident();
    *s->mutable_incident() = Dir(40, phi);
    s->set_rays(1000000);
    s->set_frame(proto::CELL_FRAME_SURFACE);
    const Vec3 wi = DirectionFromAngles(40, phi);
    for (storage::CellKey k : keys) {
      proto::CellRecord* r = s->add_records();
      r->set_key(k);
      r->set_ray_count(1000);
      const double proj = storage::CellProjectedSolidAngle(k);
      const Mueller m = InStokesFrames(wi, storage::CellCenter(k));
      r->add_ratio(m[0] * proj);
      r->add_variance(0);
      for (double v : m) {
        r->add_mueller(v * proj);
        r->add_mueller_variance(0);
      }
    }
  }
  return sphere;
}

// The worst |dM_ij| / M00 of EvaluateMueller against the lab matrix in s/p frames over 500 random
// exits up to theta_o 75, at incident azimuths from phi_i(u).
template <typename F>
double WorstAgainstLab(const storage::BrdfQuery& q, const F& phi_i, bool turned) {
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = 0;
  for (int i = 0; i < 500; ++i) {
    const double pi = phi_i(u(rng));
    const Vec3 wi = DirectionFromAngles(40, pi);
    const Vec3 wo = DirectionFromAngles(75 * u(rng), 360 * u(rng));
    double m[16];
    EXPECT_TRUE(q.EvaluateMueller(storage::AnglesOf(wi), wo, m).ok());
    const Mueller want = InStokesFrames(wi, wo, turned ? pi : 0.0);
    for (int k = 0; k < 16; ++k) worst = std::max(worst, std::abs(m[k] - want[k]) / want[0]);
  }
  return worst;
}

// A Mueller BRDF tied to the laboratory's frames, not to each (wi, wo)'s s/p: what the stored
// s/p-frame matrices mean between cells depends on turning each into the query's frames.
TEST(MuellerContinuityTest, LabFrameMatrixComesBackBetweenCells) {
  auto q = storage::BrdfQuery::Create(LabSphere({0, 90, 180, 270}));
  ASSERT_TRUE(q.ok()) << q.status();
  ASSERT_TRUE((*q)->polarimetric());
  const double worst = WorstAgainstLab(
      **q, [](double u) { return 90.0 * int(4 * u); }, false);
  std::printf("lab-frame matrix at the four sampled azimuths: worst |dM_ij| / M00 %.2e\n", worst);
  EXPECT_LT(worst, 0.02);  // 0.7% measured
}

// Rotation covariance: one incident azimuth sampled (an isotropic sphere), queried at any: the
// matrix is the one of the material turned by phi_i about the normal, lab frames and all.
TEST(MuellerContinuityTest, QueryAtAnyAzimuthIsTheMaterialTurned) {
  auto q = storage::BrdfQuery::Create(LabSphere({0}));
  ASSERT_TRUE(q.ok()) << q.status();
  const double worst = WorstAgainstLab(
      **q, [](double u) { return 360 * u; }, true);
  std::printf(
      "lab-frame matrix at random azimuths of an isotropic sphere: worst |dM_ij| / M00 "
      "%.2e\n",
      worst);
  EXPECT_LT(worst, 0.02);  // 0.7% measured
}

}  // namespace
}  // namespace gonio::worker
