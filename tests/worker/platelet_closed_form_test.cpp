// Issue 9, cheaper platelet hits: a hit through a platelet's face is evaluated in closed form
// (characteristic matrices, PlateletTracer::FaceHit) instead of as a ray tree of its internal
// waves (SamplingPlan.platelet_trees, the tracer before). Both sum the same Airy series of the
// coating / mica / coating stack with the film continued past the side walls; the tree to its cut
// (1e-14 here), the closed form to infinite depth. These tests hold the closed form to the tree
// beam by beam and bin by bin, for mixed polarizations, both faces, a tilted platelet, thin and
// thick mica and grazing angles, and check what only the closed form has: frustrated total
// reflection through a mica of lower index than the matrix.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "fields.h"
#include "inclusions.h"
#include "platelet_optics.h"
#include "platelet_stack.h"

namespace gonio::worker {
namespace {

constexpr double kPi = 3.14159265358979323846;
double Radians(double deg) { return deg * kPi / 180.0; }

PlateletInclusion Platelet(double coating_nm, double mica_nm) {
  PlateletInclusion p;
  p.center = Vec3(3.0, -2.0, 1.0);
  p.n = Normalize(Vec3(std::tan(Radians(12.0)), std::tan(Radians(-7.0)), 1.0));
  p.u = Normalize(Cross(p.n, Vec3(1, 0, 0)));
  p.v = Cross(p.n, p.u);
  p.half_width = 10.0;
  const double t_um = (2 * coating_nm + mica_nm) / 1000.0;
  p.z[0] = -0.5 * t_um;
  p.z[1] = p.z[0] + coating_nm / 1000.0;
  p.z[2] = p.z[1] + mica_nm / 1000.0;
  p.z[3] = 0.5 * t_um;
  return p;
}

std::vector<SigmaBin> Bins() {
  std::vector<SigmaBin> bins;
  for (int b = 0; b < 20; ++b) bins.push_back({1.0 / (400.0 + 20 * b), 1.0 / (380.0 + 20 * b)});
  return bins;
}

// A direction at `theta` (deg) to the platelet's normal, arriving at face `side` (+1: the top),
// with an azimuth about the normal that is neither s nor p of any axis.
Vec3 Arriving(const PlateletInclusion& p, double theta, int side) {
  const double t = Radians(theta), a = Radians(37.0);
  const Vec3 local(std::sin(t) * std::cos(a), std::sin(t) * std::sin(a), -side * std::cos(t));
  return Normalize(ToWorld(p, local));
}

// Two incoherent fields transverse to d, of unequal powers and elliptical: mixed s and p with
// a phase between them.
void Fields(const Vec3& d, CVec3* e1, CVec3* e2) {
  Vec3 b1, b2;
  TransverseBasis(d, &b1, &b2);
  *e1 = Scaled(b1, Complex(0.9, 0.2)) + Scaled(b2, Complex(0.3, -0.5));
  *e2 = Scaled(b1, Complex(-0.1, 0.4)) + Scaled(b2, Complex(0.7, 0.1));
}

// The beams of a hit on the top face (closed form) by light purely s- or p-polarized in the
// platelet's plane of incidence, both incoherent fields alike.
std::vector<PlateletBeam> PurelyPolarized(const PlateletInclusion& p, const PlateletIndices& n,
                                          const Vec3& d, bool p_pol) {
  const Vec3 s = Normalize(Cross(d, p.n)), pp = Cross(s, d);
  const CVec3 e = Scaled(p_pol ? pp : s, Complex(1, 0));
  const std::vector<SigmaBin> bins = Bins();
  PlateletTracer tracer(bins, 1e-14);
  Rng rng(1);
  std::vector<PlateletBeam> beams;
  tracer.Trace(p, n, p.center + p.n * p.z[3], d, e, e, 2, 1, std::vector<char>(bins.size(), 1), rng,
               &beams);
  return beams;
}

struct Hit {
  std::vector<PlateletBeam> beams;
  double cut = 0.0;
  // The first beam of each side (the closed form's s beam; the tree's only one), and per bin the
  // power of all the side's beams (the closed form leaves as s and p beams, issue 25 item 2).
  const PlateletBeam* reflected = nullptr;
  const PlateletBeam* transmitted = nullptr;
  std::vector<double> r, t;
};

Hit Trace(bool trees, const PlateletInclusion& p, const PlateletIndices& n, const Vec3& d,
          int side) {
  const std::vector<SigmaBin> bins = Bins();
  PlateletTracer tracer(bins, 1e-14, trees);
  Rng rng(7);
  CVec3 e1, e2;
  Fields(d, &e1, &e2);
  const Vec3 entry = p.center + p.u * 1.5 + p.v * -2.0 + p.n * (side > 0 ? p.z[3] : p.z[0]);
  Hit h;
  h.cut = tracer.Trace(p, n, entry, d, e1, e2, 2, side, std::vector<char>(bins.size(), 1), rng,
                       &h.beams);
  h.r.assign(bins.size(), 0.0);
  h.t.assign(bins.size(), 0.0);
  for (const PlateletBeam& b : h.beams) {
    const bool through = Dot(b.dir, d) > 1.0 - 1e-12;
    const PlateletBeam*& first = through ? h.transmitted : h.reflected;
    if (first == nullptr) first = &b;
    for (size_t k = 0; k < bins.size(); ++k) (through ? h.t : h.r)[k] += b.power[k];
  }
  return h;
}

// The stack's R for the mixed fields of Fields(): sum over the two fields of R_s |E_s|^2 +
// R_p |E_p|^2, over their power, each R averaged over the bin (fine Simpson in sigma).
double MixedStackR(const PlateletInclusion& p, const PlateletIndices& n, const Vec3& d,
                   double theta, const SigmaBin& bin) {
  CVec3 e1, e2;
  Fields(d, &e1, &e2);
  Vec3 s = Cross(d, p.n);
  if (Length(s) < 1e-12) s = Cross(d, Vec3(1, 0, 0));  // normal incidence: R_s = R_p
  s = Normalize(s);
  const Vec3 pp = Cross(s, d);
  const double ws = std::norm(Project(e1, s)) + std::norm(Project(e2, s));
  const double wp = std::norm(Project(e1, pp)) + std::norm(Project(e2, pp));
  const double dc = 1000.0 * (p.z[1] - p.z[0]), dm = 1000.0 * (p.z[2] - p.z[1]);
  const double rs = testing::PlateletStackBinR(n.matrix, Radians(theta), false, n.coating, dc,
                                               n.mica, dm, bin.lo, bin.hi, 4000);
  const double rp = testing::PlateletStackBinR(n.matrix, Radians(theta), true, n.coating, dc,
                                               n.mica, dm, bin.lo, bin.hi, 4000);
  return (ws * rs + wp * rp) / (ws + wp);
}

// Mixed, elliptical, unequal fields through a tilted platelet from either face, thin to thick
// mica, normal to grazing: each beam's power in every bin against the oblique stack, R + T = 1,
// the beams' directions, and against the tree where the tree is accurate (its Simpson rule has
// at most 8 intervals, and its cut leaves ~1e-6 at grazing angles).
TEST(PlateletClosedForm, BeamsMatchTheObliqueStackAndTheTree) {
  const PlateletIndices n{1.3, 2.3, 1.58};
  const std::vector<SigmaBin> bins = Bins();
  double worst = 0, worst_tree = 0, worst_point = 0, worst_balance = 0;
  int cases = 0;
  for (double mica : {10.0, 120.0, 300.0}) {
    const PlateletInclusion p = Platelet(310.0 / 2.3, mica);
    for (int side : {1, -1}) {
      for (double theta : {0.0, 25.0, 50.0, 75.0, 85.0, 88.0}) {
        const Vec3 d = Arriving(p, theta, side);
        const Hit closed = Trace(false, p, n, d, side), tree = Trace(true, p, n, d, side);
        const std::string what = "mica " + std::to_string(mica) + " side " + std::to_string(side) +
                                 " theta " + std::to_string(theta);
        ASSERT_EQ(closed.beams.size(), 4u) << what << ": reflected and transmitted, s and p";
        ASSERT_TRUE(closed.reflected && closed.transmitted) << what;
        ASSERT_TRUE(tree.reflected && tree.transmitted) << what;
        EXPECT_EQ(closed.cut, 0.0) << what;
        // The mirror direction in the platelet's frame.
        const Vec3 mirror = d - p.n * (2.0 * Dot(d, p.n));
        EXPECT_LT(Length(closed.reflected->dir - mirror), 1e-12) << what;
        // The transmitted beam leaves where the tree's straight-through member (its strongest)
        // does: the refracted walk through the three films.
        const double dp = Length(closed.transmitted->point - tree.transmitted->point);
        EXPECT_LT(dp, 2e-8) << what;
        worst_point = std::max(worst_point, dp);
        for (size_t b = 0; b < bins.size(); ++b) {
          const double r = closed.r[b], t = closed.t[b];
          const double err = std::abs(r - MixedStackR(p, n, d, theta, bins[b]));
          EXPECT_LT(err, 3e-9) << what << " bin " << b;
          worst = std::max(worst, err);
          EXPECT_LT(std::abs(r + t - 1.0), 1e-12) << what << " bin " << b;
          worst_balance = std::max(worst_balance, std::abs(r + t - 1.0));
          if (theta <= 75.0) {
            const double dt = std::abs(r - tree.r[b]);
            EXPECT_LT(dt, 3e-5) << what << " bin " << b;
            worst_tree = std::max(worst_tree, dt);
          }
        }
        ++cases;
      }
    }
  }
  std::printf(
      "closed form, %d hits x 20 bins: max |R - oblique stack| %.2g, max |R + T - 1| %.2g; "
      "against the tree up to 75 deg: max |R difference| %.2g, transmitted exit offset %.2g um\n",
      cases, worst, worst_balance, worst_tree, worst_point);
}

// Against the oblique stack itself (tests/common/platelet_stack.h), fine Simpson over each bin,
// for pure s and pure p light: the closed form refines its nodes until a bin's average settles
// within 1e-8 (6e-10 achieved).
TEST(PlateletClosedForm, PureSAndPMatchTheObliqueStack) {
  const double n0 = 1.3, nc = 2.3, nm = 1.58, dc = 310.0 / 2.3;
  const PlateletIndices n{n0, nc, nm};
  const std::vector<SigmaBin> bins = Bins();
  double worst = 0;
  for (double mica : {10.0, 300.0}) {
    const PlateletInclusion p = Platelet(dc, mica);
    for (double theta : {10.0, 45.0, 80.0}) {
      const Vec3 d = Arriving(p, theta, 1);
      for (bool p_pol : {false, true}) {
        const std::vector<PlateletBeam> beams = PurelyPolarized(p, n, d, p_pol);
        ASSERT_EQ(beams.size(), 2u);
        const PlateletBeam& r = Dot(beams[0].dir, p.n) > 0 ? beams[0] : beams[1];
        for (size_t b = 0; b < bins.size(); ++b) {
          const double expected = testing::PlateletStackBinR(n0, Radians(theta), p_pol, nc, dc, nm,
                                                             mica, bins[b].lo, bins[b].hi);
          EXPECT_NEAR(r.power[b], expected, 3e-9)
              << (p_pol ? "p" : "s") << " mica " << mica << " theta " << theta << " bin " << b;
          worst = std::max(worst, std::abs(r.power[b] - expected));
        }
      }
    }
  }
  std::printf("closed form against the oblique stack (s and p): max |R - stack| %.2g\n", worst);
}

// A matrix of higher index than the mica (1.7 against 1.58): beyond 68.4 degrees the wave in the
// mica is evanescent. The tree sees total reflection there; the stack tunnels through a thin
// mica (frustrated total reflection), which the closed form keeps: with a 3 um mica it agrees
// with the tree (the tunnelled power is ~1e-9), as the mica thins it transmits, and at
// 1e-5 nm it is the two coatings alone, one film of twice their thickness (an independent closed
// form with real angles everywhere; the gap perturbs the matrices by ~2e-5 per 1e-3 nm).
TEST(PlateletClosedForm, FrustratedTotalReflectionThroughAThinMica) {
  const double n0 = 1.7, nc = 2.3, nm = 1.58, dc = 100.0, theta = 75.0;
  const PlateletIndices n{n0, nc, nm};
  const std::vector<SigmaBin> bins = Bins();
  {
    const PlateletInclusion p = Platelet(dc, 3000.0);
    const Vec3 d = Arriving(p, theta, 1);
    const Hit closed = Trace(false, p, n, d, 1), tree = Trace(true, p, n, d, 1);
    ASSERT_TRUE(closed.reflected != nullptr);
    ASSERT_TRUE(tree.reflected != nullptr);
    for (size_t b = 0; b < bins.size(); ++b) {
      EXPECT_NEAR(closed.r[b], tree.r[b], 1e-6) << "bin " << b;
    }
  }
  double thin_t = 0;
  {
    const PlateletInclusion p = Platelet(dc, 10.0);
    const Vec3 d = Arriving(p, theta, 1);
    const Hit closed = Trace(false, p, n, d, 1);
    ASSERT_TRUE(closed.reflected && closed.transmitted);
    for (size_t b = 0; b < bins.size(); ++b) {
      EXPECT_NEAR(closed.r[b] + closed.t[b], 1.0, 1e-12);
      thin_t = std::max(thin_t, closed.t[b]);
    }
    EXPECT_GT(thin_t, 0.1);  // a 10 nm gap at kappa ~ 3e-3 / nm tunnels most of the light
  }
  double worst = 0;
  {
    const PlateletInclusion p = Platelet(dc, 1e-5);
    const Vec3 d = Arriving(p, theta, 1);
    for (bool p_pol : {false, true}) {
      const std::vector<PlateletBeam> beams = PurelyPolarized(p, n, d, p_pol);
      ASSERT_FALSE(beams.empty());
      const PlateletBeam& r = Dot(beams[0].dir, p.n) > 0 ? beams[0] : beams[1];
      for (size_t b = 0; b < bins.size(); ++b) {
        // coating / (no mica) / coating: one film of 2 dc.
        const double expected = testing::PlateletStackBinR(n0, Radians(theta), p_pol, nc, dc, nc,
                                                           0.0, bins[b].lo, bins[b].hi);
        EXPECT_NEAR(r.power[b], expected, 1e-6) << (p_pol ? "p" : "s") << " bin " << b;
        worst = std::max(worst, std::abs(r.power[b] - expected));
      }
    }
  }
  std::printf(
      "frustrated total reflection at %g deg: 10 nm mica transmits up to %.3f; 1e-5 nm mica "
      "against the coatings alone: max |R - closed form| %.2g\n",
      theta, thin_t, worst);
}

// Issue 28: per-bin films (a dispersive coating, as pearl-rutile's TiO2) -- every bin's beams
// against the oblique stack of that bin's indices.
TEST(PlateletClosedForm, PerBinCoatingIndicesAreEachBinsStack) {
  const std::vector<SigmaBin> bins = Bins();
  std::vector<Complex> coating, mica;
  for (size_t b = 0; b < bins.size(); ++b) {
    coating.push_back(2.9 - 0.35 * double(b) / 19.0);  // rutile-like: 2.9 at 390 nm to 2.55
    mica.push_back(1.60 - 0.02 * double(b) / 19.0);
  }
  PlateletIndices n{1.3, 2.3, 1.58};
  n.coating_bins = &coating;
  n.mica_bins = &mica;
  const PlateletInclusion p = Platelet(45.0, 200.0);
  double worst = 0;
  for (double theta : {0.0, 40.0}) {
    const Vec3 d = Arriving(p, theta, 1);
    const Hit closed = Trace(false, p, n, d, 1);
    for (size_t b = 0; b < bins.size(); ++b) {
      const PlateletIndices nb{1.3, coating[b].real(), mica[b].real()};
      const double err = std::abs(closed.r[b] - MixedStackR(p, nb, d, theta, bins[b]));
      EXPECT_LT(err, 3e-9) << "theta " << theta << " bin " << b;
      EXPECT_LT(std::abs(closed.r[b] + closed.t[b] - 1.0), 1e-12);
      worst = std::max(worst, err);
    }
  }
  std::printf("per-bin coating and mica: worst |R - stack| %.1e over 2 angles x 20 bins\n", worst);
}

}  // namespace
}  // namespace gonio::worker
