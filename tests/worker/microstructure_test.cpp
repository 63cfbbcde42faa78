// The microstructures of section 4 through the whole tracer (TraceTask): energy balance of rough,
// pigmented and platelet materials, the specular lobe against roughness, and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/tracer.h"
#include "platelet_stack.h"

namespace gonio::worker {
namespace {

proto::SamplingPlan Plan(double theta, uint64_t rays) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(rays);
  return proto::WithDefaults(p);
}

proto::Direction Incident(double theta) {
  proto::Direction d;
  d.set_theta_deg(theta);
  return d;
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double theta,
                         int threads = 0) {
  TraceOptions opts;
  opts.threads = threads;
  absl::StatusOr<proto::CaptureTree> tree = TraceTask(m, plan, 0, Incident(theta), opts);
  EXPECT_TRUE(tree.ok()) << tree.status();
  return tree.ok() ? *tree : proto::CaptureTree();
}

double Balance(const proto::EnergyBalance& e, int b) {
  return e.reflected(b) + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b);
}

// Largest |R + T + A + cut_off + lost - 1| over the bins (infinite if any term is not finite).
double WorstBalance(const proto::CaptureTree& t) {
  double worst = 0.0;
  for (int b = 0; b < t.wavelength_nm_size(); ++b) {
    const double d = std::abs(Balance(t.energy(), b) - 1.0);
    if (!std::isfinite(d)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, d);
  }
  return worst;
}

proto::Spectrum Ramp(double at380, double at780) {
  proto::Spectrum s;
  s.add_wavelength_nm(380);
  s.add_value(at380);
  s.add_wavelength_nm(780);
  s.add_value(at780);
  return s;
}

// A Gaussian rough top over a clear matrix of index 1.3 on an index-matched black backing: the
// reflected light is the surface's alone.
proto::Material RoughInterface(double rms, double tile = 400) {
  proto::Material m;
  m.set_tile_width_um(tile);
  proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(100);
  if (rms > 0) {
    proto::GaussianRough* g = l->mutable_top()->mutable_gaussian();
    g->set_rms_height_um(rms);
    g->set_correlation_length_um(20);
    g->set_seed(1994);
  }
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

// Ratio-weighted RMS angle (degrees) of the reflected records from the mirror direction.
double LobeWidthDeg(const proto::CaptureTree& t, double theta_i) {
  const Vec3 mirror = DirectionFromAngles(theta_i, 180.0);
  double sum = 0.0, weight = 0.0;
  for (const proto::CellRecord& r : t.records()) {
    if (r.transmitted()) continue;
    const storage::Triangle tri = storage::CellTriangle(r.key());
    const Vec3 c = Normalize(tri.a + tri.b + tri.c);
    // Records are keyed in the specular frame (mirror at +z) or, for legacy trees, as they leave.
    const double cos_a = r.frame() == proto::CELL_FRAME_SPECULAR ? c.z : Dot(c, mirror);
    const double a = Degrees(std::acos(std::clamp(cos_a, -1.0, 1.0)));
    double ratio = 0.0;
    for (double v : r.ratio()) ratio += v;
    sum += ratio * a * a;
    weight += ratio;
  }
  return weight > 0 ? std::sqrt(sum / weight) : 0.0;
}

TEST(RoughInterfaceTest, EnergyBalancesWithinOnePartPerMillion) {
  for (double theta : {0.0, 30.0, 70.0}) {
    const proto::CaptureTree t = Trace(RoughInterface(3.0), Plan(theta, 4000), theta);
    EXPECT_LT(WorstBalance(t), 1e-6) << theta;
    EXPECT_GT(t.energy().reflected(0), 0.01);
    EXPECT_EQ(t.energy().lost(0), 0.0);
    // Issue 10 item 1: the balance holds by construction (cut_off is what roulette and the
    // bounds took); the cut itself is bounded, both signs.
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      EXPECT_LE(std::abs(t.energy().cut_off(b)), 1e-3) << theta << " bin " << b;
    }
    std::printf(
        "rough interface (rms 3, l 20) at %g deg: R %.4f A %.4f cut %.2g, "
        "max |R+T+A+cut+lost - 1| = %.3g, %.1f segments/ray\n",
        theta, t.energy().reflected(0), t.energy().absorbed(0), t.energy().cut_off(0),
        WorstBalance(t), static_cast<double>(t.segments()) / t.rays());
  }
}

TEST(RoughInterfaceTest, SpecularLobeWidensWithRmsHeight) {
  const double theta = 30;
  double last = -1.0;
  for (double rms : {0.0, 0.75, 1.5, 3.0, 6.0}) {
    const proto::CaptureTree t = Trace(RoughInterface(rms), Plan(theta, 4000), theta);
    const double width = LobeWidthDeg(t, theta);
    std::printf("rms %.2f um (alpha %.3f): reflected lobe RMS width %.2f deg, R %.4f\n", rms,
                rms / 10, width, t.energy().reflected(0));
    EXPECT_GT(width, last) << rms;
    last = width;
  }
}

// Pigment spheres (paper 4.1): a rough-topped matrix with absorbing spheres over black, and
// clear spheres in a slab over a transparent half-space (every exit kind at once).
proto::Material SpherePaint(bool transparent) {
  proto::Material m = RoughInterface(transparent ? 0.0 : 3.0, 300);
  proto::PigmentSpheres* s = m.mutable_layers(0)->mutable_spheres();
  s->set_diameter_um(20);
  s->set_diameter_spread(0.1);
  s->set_index(2.0);
  s->set_volume_fraction(0.2);
  s->set_seed(3);
  if (!transparent) *s->mutable_absorption() = Ramp(0.002, 0.05);
  if (transparent) m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  return m;
}

TEST(SpherePaintTest, EnergyBalancesWithinOnePartPerMillionAndStaysBounded) {
  for (bool transparent : {false, true}) {
    for (double theta : {0.0, 45.0}) {
      const proto::CaptureTree t = Trace(SpherePaint(transparent), Plan(theta, 3000), theta);
      EXPECT_LT(WorstBalance(t), 1e-6) << transparent << " " << theta;
      EXPECT_EQ(t.energy().lost(0), 0.0);
      for (int b = 0; b < t.wavelength_nm_size(); ++b) {  // issue 10 item 1: the cut bounded
        EXPECT_LE(std::abs(t.energy().cut_off(b)), 1e-3) << transparent << " " << theta << " " << b;
      }
      // Russian roulette keeps a ray's tree small: a path plus a few branches.
      const double per_ray = static_cast<double>(t.segments()) / t.rays();
      EXPECT_LT(per_ray, 2000.0);
      std::printf(
          "spheres (%s) at %g deg: R %.4f T %.4f A %.4f cut %.2g, max |R+T+A+cut+lost - 1| "
          "= %.3g, %.0f segments/ray\n",
          transparent ? "clear, transparent backing" : "absorbing, rough top, black", theta,
          t.energy().reflected(0), t.energy().transmitted(0), t.energy().absorbed(0),
          t.energy().cut_off(0), WorstBalance(t), per_ray);
    }
  }
}

// Coated-mica platelets (paper 4.2) in a matrix under a flat top, over black.
proto::Material PlateletPaint(double tilt_deg, int count) {
  proto::Material m;
  m.set_tile_width_um(200);
  proto::Layer* l = m.add_layers();
  l->set_index(1.3);
  l->set_thickness_um(30);
  proto::Platelets* p = l->mutable_platelets();
  p->set_width_um(20);
  p->set_coating_optical_thickness_nm(310);
  p->set_coating_index(2.3);
  p->set_mica_index(1.58);
  p->set_mica_min_thickness_nm(10);
  p->set_mica_max_thickness_nm(300);
  p->set_tilt_sigma_deg(tilt_deg);
  p->set_count(count);
  p->set_seed(5);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.3);
  return m;
}

TEST(PlateletPaintTest, EnergyBalancesWithinOnePartPerMillion) {
  for (double theta : {0.0, 40.0, 75.0}) {
    const proto::CaptureTree t = Trace(PlateletPaint(5, 200), Plan(theta, 400), theta);
    EXPECT_LT(WorstBalance(t), 1e-6) << theta;
    double cut = 0.0;
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      cut = std::max(cut, std::abs(t.energy().cut_off(b)));
      EXPECT_TRUE(std::isfinite(t.energy().absorbed(b)));
    }
    EXPECT_LT(cut, 1e-3);
    std::printf(
        "platelets at %g deg: R(390) %.4f R(590) %.4f A(590) %.4f max |cut| %.2g, "
        "max |R+T+A+cut+lost - 1| = %.3g, %.0f segments/ray\n",
        theta, t.energy().reflected(0), t.energy().reflected(10), t.energy().absorbed(10), cut,
        WorstBalance(t), static_cast<double>(t.segments()) / t.rays());
  }
}

// Normal-incidence reflectance of a coating / mica / coating stack between media of index n0
// (characteristic matrices, Born and Wolf 1.6), at wavenumber sigma in 1/nm.
double StackReflectance(double n0, double nc, double dc_nm, double nm, double dm_nm, double sigma) {
  using C = std::complex<double>;
  C m11 = 1, m12 = 0, m21 = 0, m22 = 1;
  const double ns[3] = {nc, nm, nc}, ds[3] = {dc_nm, dm_nm, dc_nm};
  for (int k = 0; k < 3; ++k) {
    const double delta = 2 * kPi * ns[k] * ds[k] * sigma;
    const C a = std::cos(delta), b = C(0, std::sin(delta) / ns[k]),
            c = C(0, ns[k] * std::sin(delta));
    const C n11 = m11 * a + m12 * c, n12 = m11 * b + m12 * a;
    const C n21 = m21 * a + m22 * c, n22 = m21 * b + m22 * a;
    m11 = n11, m12 = n12, m21 = n21, m22 = n22;
  }
  const C num = n0 * m11 + n0 * n0 * m12 - m21 - n0 * m22;
  const C den = n0 * m11 + n0 * n0 * m12 + m21 + n0 * m22;
  return std::norm(num / den);
}

// One untilted platelet covering 81% of the tile, in a matrix matched to the ambient and the
// backing: at normal incidence the only reflection is the platelet's, which must be the closed
// form of its three films averaged over each bin (in wavenumber) times the covered fraction c.
// c is fitted (rays land at random, so it is 0.81 only within sampling error) and checked
// against 0.81; the spectrum R / c must match the closed form bin by bin within 2e-9 (the
// tracer's closed form of a face hit, 6.7e-10 seen; its ray tree of internal waves, the tracer
// before issue 9, was 2.6e-5 off).
TEST(PlateletPaintTest, SinglePlateletReflectsLikeTheThreeFilmStack) {
  const double n0 = 1.3, nc = 2.3, nmica = 1.58, dc = 310.0 / 2.3;
  for (double dm : {40.0, 200.0}) {
    proto::Material m;
    m.set_ambient_index(n0);
    m.set_tile_width_um(100);
    proto::Layer* l = m.add_layers();
    l->set_index(n0);
    l->set_thickness_um(10);
    proto::Platelets* p = l->mutable_platelets();
    p->set_width_um(90);
    p->set_coating_optical_thickness_nm(310);
    p->set_coating_index(nc);
    p->set_mica_index(nmica);
    p->set_mica_min_thickness_nm(dm);
    p->set_mica_max_thickness_nm(dm);
    p->set_tilt_sigma_deg(0);
    p->set_count(1);
    m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
    m.mutable_backing()->set_index(n0);
    // Every beam of the hit traced (platelet_splits 1), not one per bin by roulette: R per ray
    // is then the closed form's, and only where rays land is random.
    proto::SamplingPlan plan = Plan(0, 4000);
    plan.set_platelet_splits(1);
    const proto::CaptureTree t = Trace(m, plan, 0);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    std::vector<double> expected(bins.size());
    double rr = 0.0, re = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double a = 1.0 / bins[b].hi_nm, c = 1.0 / bins[b].lo_nm;
      const int steps = 2000;
      for (int k = 0; k <= steps; ++k) {
        const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
        expected[b] += w * StackReflectance(n0, nc, dc, nmica, dm, a + (c - a) * k / steps);
      }
      expected[b] /= 3.0 * steps;
      rr += t.energy().reflected(b) * expected[b];
      re += expected[b] * expected[b];
      // Lossless: what R + T miss is the truncated tree's shortfall, counted as cut off.
      EXPECT_NEAR(t.energy().reflected(b) + t.energy().transmitted(b) + t.energy().cut_off(b), 1.0,
                  1e-9);
      EXPECT_LT(std::abs(t.energy().cut_off(b)), 2e-4);
    }
    const double coverage = rr / re;
    EXPECT_NEAR(coverage, 0.81, 0.03);  // 5 sigma of 4000 random landings
    double worst = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double measured = t.energy().reflected(b) / coverage;
      EXPECT_NEAR(measured, expected[b], 2e-9) << "mica " << dm << " bin " << bins[b].center_nm;
      worst = std::max(worst, std::abs(measured - expected[b]));
    }
    std::printf(
        "single platelet, mica %g nm: covered fraction %.4f (0.81), max |R / c - stack "
        "closed form| = %.2g\n",
        dm, coverage, worst);
  }
}

// The same stack with its layers added in power (every interference dropped): interfaces
// combined pairwise, R = R1 + T1^2 R2 / (1 - R1 R2), per polarization.
double IncoherentStackR(double n0, double theta0, bool p_pol, double nc, double nm) {
  const double s0 = n0 * std::sin(theta0);
  auto fresnel = [&](double n1, double n2) {
    const double c1 = std::sqrt(1.0 - (s0 / n1) * (s0 / n1));
    const double c2 = std::sqrt(1.0 - (s0 / n2) * (s0 / n2));
    const double r = p_pol ? (n2 * c1 - n1 * c2) / (n2 * c1 + n1 * c2)
                           : (n1 * c1 - n2 * c2) / (n1 * c1 + n2 * c2);
    return r * r;
  };
  const double faces[4] = {fresnel(n0, nc), fresnel(nc, nm), fresnel(nm, nc), fresnel(nc, n0)};
  double r = faces[0];
  for (int k = 1; k < 4; ++k) {
    const double t = 1.0 - r;
    r = r + t * t * faces[k] / (1.0 - r * faces[k]);
  }
  return r;
}

// Issue 9 item 1: one untilted 20 um platelet (coating 310 nm optical, mica 200 nm, coverage
// 0.81, all media n = 1.3) at 20, 45 and 60 degrees. Fitted as R = a R_coherent + b R_incoherent
// over the bins (R_coherent the oblique transfer-matrix stack, R_incoherent its power sum), the
// incoherent share b / (a + b) must stay within 3% (it was 9.9%, 26.7% and 43.5% when hits
// whose waves reached a side wall were summed in power), and the coherent fit R / c must match
// the oblique stack bin by bin within 2e-9 (5e-10 seen; the ray tree was 2.4e-5 to 8.1e-5 off).
TEST(PlateletPaintTest, ObliqueSinglePlateletStaysCoherent) {
  const double n0 = 1.3, nc = 2.3, nmica = 1.58, dc = 310.0 / 2.3, dm = 200.0;
  for (double theta_deg : {20.0, 45.0, 60.0}) {
    proto::Material m;
    m.set_ambient_index(n0);
    m.set_tile_width_um(20.0 / 0.9);
    proto::Layer* l = m.add_layers();
    l->set_index(n0);
    l->set_thickness_um(10);
    proto::Platelets* p = l->mutable_platelets();
    p->set_width_um(20);
    p->set_coating_optical_thickness_nm(310);
    p->set_coating_index(nc);
    p->set_mica_index(nmica);
    p->set_mica_min_thickness_nm(dm);
    p->set_mica_max_thickness_nm(dm);
    p->set_tilt_sigma_deg(0);
    p->set_count(1);
    m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
    m.mutable_backing()->set_index(n0);
    proto::SamplingPlan plan = Plan(theta_deg, 3000);
    plan.set_platelet_splits(1);  // every beam traced (as in SinglePlatelet... above)
    const proto::CaptureTree t = Trace(m, plan, theta_deg);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    const double th = theta_deg * kPi / 180.0;
    const double incoherent = 0.5 * (IncoherentStackR(n0, th, false, nc, nmica) +
                                     IncoherentStackR(n0, th, true, nc, nmica));
    std::vector<double> coherent(bins.size(), 0.0);
    double cc = 0, ci = 0, ii = 0, rc = 0, ri = 0;
    double worst_cut = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
      const int steps = 1000;
      for (int k = 0; k <= steps; ++k) {
        const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
        const double sigma = lo + (hi - lo) * k / steps;
        coherent[b] += w * 0.5 *
                       (testing::PlateletStackR(n0, th, false, nc, dc, nmica, dm, sigma) +
                        testing::PlateletStackR(n0, th, true, nc, dc, nmica, dm, sigma));
      }
      coherent[b] /= 3.0 * steps;
      const double r = t.energy().reflected(b);
      cc += coherent[b] * coherent[b];
      ci += coherent[b] * incoherent;
      ii += incoherent * incoherent;
      rc += r * coherent[b];
      ri += r * incoherent;
      worst_cut = std::max(worst_cut, std::abs(t.energy().cut_off(b)));
      EXPECT_NEAR(r + t.energy().transmitted(b) + t.energy().cut_off(b), 1.0, 1e-9);
    }
    // Least squares for (a, b): [cc ci; ci ii] (a, b) = (rc, ri).
    const double det = cc * ii - ci * ci;
    const double a = (rc * ii - ri * ci) / det, bb = (cc * ri - ci * rc) / det;
    const double share = bb / (a + bb);
    const double coverage = rc / cc;
    double worst = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double measured = t.energy().reflected(b) / coverage;
      EXPECT_NEAR(measured, coherent[b], 2e-9) << theta_deg << " deg, bin " << bins[b].center_nm;
      worst = std::max(worst, std::abs(measured - coherent[b]));
    }
    std::printf(
        "single 20 um platelet at %2.0f deg: fit a %.4f b %.4f, incoherent share %.2f%% "
        "(<= 3%%); coverage %.4f (0.81); max |R / c - oblique stack| %.2g; max |cut| "
        "%.2g\n",
        theta_deg, a, bb, 100.0 * share, coverage, worst, worst_cut);
    EXPECT_LE(std::abs(share), 0.03) << theta_deg;
    // The fitted coverage is the platelet's shadow: its face continued past the rim by the
    // thickness seen along the ray (platelet_optics.cpp), within 5 sigma of 3000 landings.
    const double thickness_um = (2 * dc + dm) / 1000.0;
    EXPECT_NEAR(coverage, 0.81 * (1.0 + thickness_um * std::tan(th) / 20.0), 0.035) << theta_deg;
    EXPECT_LE(worst_cut, 1e-3) << theta_deg;
  }
}

// The same task and seed give byte-identical trees with 1 and 2 threads, for a material with
// every microstructure at once.
TEST(DeterminismTest, RoughSpheresAndPlateletsOneAndTwoThreads) {
  proto::Material m = RoughInterface(1.5, 200);
  m.mutable_layers(0)->set_thickness_um(60);
  proto::PigmentSpheres* s = m.mutable_layers(0)->mutable_spheres();
  s->set_diameter_um(15);
  s->set_index(2.0);
  *s->mutable_absorption() = Ramp(0.01, 0.04);
  s->set_count(150);
  *m.mutable_layers(0)->mutable_platelets() = PlateletPaint(5, 30).layers(0).platelets();
  const proto::SamplingPlan plan = Plan(35, 1500);  // two chunks of rays
  proto::CaptureTree a = Trace(m, plan, 35, 1), b = Trace(m, plan, 35, 2);
  EXPECT_GT(a.records_size(), 4);
  EXPECT_LT(WorstBalance(a), 1e-6);
  a.set_trace_seconds(0);
  b.set_trace_seconds(0);
  EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString());
  std::printf(
      "rough + spheres + platelets: %d records, %llu segments, identical with 1 and 2 "
      "threads\n",
      a.records_size(), static_cast<unsigned long long>(a.segments()));
}

}  // namespace
}  // namespace gonio::worker
