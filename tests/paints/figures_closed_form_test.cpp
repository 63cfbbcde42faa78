// Physics: the preset figures against closed forms (issue 10, "a closed form for every preset
// figure"), traced with the real tracer (worker::TraceTask). Sunglasses (Fig. 8) are in
// sunglasses_test.cpp; here:
//  - iridescent-blue (Figs. 11-12): the colour's shift with angle against the oblique transfer
//    matrices of its platelet stack (coating / mica / coating, Born and Wolf 1.6.2), combined
//    over the platelets a ray meets and with the paint's flat top;
//  - paint-rough-* (Fig. 6): the gloss, i.e. the specular peak's height and width, against the
//    microfacet BRDF of Walter et al. 2007 for the top interface alone, the pigment's diffuse
//    light below it measured away from the lobe and subtracted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "colour.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"
#include "paint_util.h"
#include "platelet_stack.h"
#include "walter.h"

namespace gonio::paints {
namespace {

// ---------------------------------------------------------------------------------------------
// iridescent-blue

// Fresnel power reflectance from n1 into n2 at angle theta1 (rad) in n1, one polarization.
double FresnelR(double n1, double n2, double theta1, bool p_pol) {
  const double s = n1 * std::sin(theta1), c1 = std::cos(theta1);
  const double c2 = std::sqrt(1.0 - (s / n2) * (s / n2));
  const double r =
      p_pol ? (n2 * c1 - n1 * c2) / (n2 * c1 + n1 * c2) : (n1 * c1 - n2 * c2) / (n1 * c1 + n2 * c2);
  return r * r;
}

// The closed form of the iridescent paint's directional-hemispherical reflectance per bin, at
// incidence theta_deg in air, from the preset's own numbers:
//  - a platelet is met at the refracted angle theta_m in the matrix (Snell), turned by its tilt
//    (Gaussian about x and y, as placed: 5 x 5 Gauss-Hermite nodes per axis); its reflectance is
//    the transfer-matrix one above, per polarization, averaged over each bin in wavenumber
//    (Simpson) as the tracer averages a platelet's coherent sums (platelet_optics.h), and over
//    the mica thickness (uniform between the preset's bounds; 5 nm midpoint grid);
//  - the platelets over a point of the tile are a Poisson number of mean count x width^2 /
//    tile^2 (2.0); lossless and mutually incoherent (their tilts send their reflections apart),
//    their stack reflects R = Q / (1 + Q) with Q the sum of their odds R_i / (1 - R_i) (two
//    incoherent reflectors combine as R1 + T1^2 R2 / (1 - R1 R2), whose odds are the sum), over
//    the black undercoat, which takes what they pass; the expectation over the number and the
//    thicknesses is a fixed-seed Monte Carlo sum of 40000 draws, the same draws in every bin;
//  - the flat top (air to matrix) combines with the stack in power: R0 + T0^2 Rs / (1 - R0 Rs),
//    per polarization (reciprocity: the top reflects R0 from either side below the critical angle).
// Not modelled: a tilted platelet's reflection meeting the top beyond the critical angle and
// coming back down (at 60 degrees a few % of it), and the rotation of s and p by the tilts.
std::vector<double> IridescentClosedForm(const proto::Material& m,
                                         const std::vector<proto::WavelengthBin>& bins,
                                         double theta_deg) {
  const proto::Platelets& pl = m.layers(0).platelets();
  const double n_air = m.ambient_index(), n0 = m.layers(0).index();
  const double nc = pl.coating_index(), dc = pl.coating_optical_thickness_nm() / nc;
  const double nmica = pl.mica_index();
  const double mean_count =
      pl.count() * pl.width_um() * pl.width_um() / (m.tile_width_um() * m.tile_width_um());
  const double theta = Radians(theta_deg);
  const double theta_m = std::asin(n_air * std::sin(theta) / n0);
  const double tilt_sigma = Radians(pl.tilt_sigma_deg());
  // Gauss-Hermite nodes and weights (probabilists', 5 points): E[f(X)], X ~ N(0, 1).
  const double gh_x[5] = {-2.856970013872806, -1.355626179974266, 0.0, 1.355626179974266,
                          2.856970013872806};
  const double gh_w[5] = {0.011257411327721, 0.222075922005613, 0.533333333333333,
                          0.222075922005613, 0.011257411327721};
  const Vec3 d(std::sin(theta_m), 0.0, -std::cos(theta_m));  // refracted, downwards
  struct Node {
    double cos_i, w;
  };
  std::vector<Node> tilts;
  for (int a = 0; a < 5; ++a) {
    for (int b = 0; b < 5; ++b) {
      const double ax = tilt_sigma * gh_x[a], ay = tilt_sigma * gh_x[b];
      const Vec3 n = Normalize(Vec3(std::tan(ax), std::tan(ay), 1.0));
      tilts.push_back({std::abs(Dot(d, n)), gh_w[a] * gh_w[b]});
    }
  }
  const double dm_lo = pl.mica_min_thickness_nm(), dm_hi = pl.mica_max_thickness_nm();
  const int n_dm = std::max(1, static_cast<int>(std::lround((dm_hi - dm_lo) / 5.0)));
  // odds[pol][bin][dm]
  std::vector<double> odds[2];
  for (int pol = 0; pol < 2; ++pol) {
    odds[pol].assign(bins.size() * n_dm, 0.0);
    for (size_t b = 0; b < bins.size(); ++b) {
      const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
      for (int j = 0; j < n_dm; ++j) {
        const double dm = dm_lo + (dm_hi - dm_lo) * (j + 0.5) / n_dm;
        double r = 0;
        const int steps = 64;
        for (int k = 0; k <= steps; ++k) {
          const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
          const double sigma = lo + (hi - lo) * k / steps;
          for (const Node& t : tilts) {
            r +=
                w * t.w *
                testing::PlateletStackR(n0, std::acos(t.cos_i), pol == 1, nc, dc, nmica, dm, sigma);
          }
        }
        r /= 3.0 * steps;
        odds[pol][b * n_dm + j] = r / (1.0 - r);
      }
    }
  }
  // Draws of (number of platelets, their thicknesses), shared by the bins.
  std::mt19937_64 gen(1994);
  std::poisson_distribution<int> count(mean_count);
  std::uniform_int_distribution<int> pick(0, n_dm - 1);
  const int draws = 40000;
  std::vector<std::vector<int>> stacks(draws);
  for (std::vector<int>& s : stacks) {
    s.resize(count(gen));
    for (int& j : s) j = pick(gen);
  }
  std::vector<double> out(bins.size(), 0.0);
  for (int pol = 0; pol < 2; ++pol) {
    const double r0 = FresnelR(n_air, n0, theta, pol == 1);
    for (size_t b = 0; b < bins.size(); ++b) {
      double rs = 0;
      for (const std::vector<int>& s : stacks) {
        double q = 0;
        for (int j : s) q += odds[pol][b * n_dm + j];
        rs += q / (1.0 + q);
      }
      rs /= draws;
      out[b] += 0.5 * (r0 + (1 - r0) * (1 - r0) * rs / (1 - r0 * rs));
    }
  }
  return out;
}

// The CIE dominant wavelength (CIE 015:2018, 9.1) of a binned reflectance under D65: where the
// line from the white point (the perfect reflector over the same bins) through the colour's
// chromaticity meets the spectral locus, found to 0.01 nm on the locus over 380-700 nm. NaN for
// a purple (no crossing on the locus).
double DominantWavelength(const std::vector<proto::WavelengthBin>& bins,
                          const std::vector<double>& r) {
  absl::StatusOr<client::Xyz> white =
      client::ReflectanceToXyz(bins, std::vector<double>(r.size(), 1));
  absl::StatusOr<client::Xyz> xyz = client::ReflectanceToXyz(bins, r);
  if (!white.ok() || !xyz.ok()) return std::nan("");
  const client::Chromaticity w = client::ChromaticityOf(*white), c = client::ChromaticityOf(*xyz);
  const double dx = c.x - w.x, dy = c.y - w.y;
  auto side = [&](double nm, double* along) {
    const client::ColourMatch cm = client::ColourMatchAt(nm);
    const double s = cm.x_bar + cm.y_bar + cm.z_bar;
    const double lx = cm.x_bar / s - w.x, ly = cm.y_bar / s - w.y;
    *along = lx * dx + ly * dy;
    return lx * dy - ly * dx;
  };
  double prev_along = 0, prev = side(380.0, &prev_along);
  for (double nm = 380.01; nm <= 700.0; nm += 0.01) {
    double along = 0;
    const double cur = side(nm, &along);
    if ((cur > 0) != (prev > 0) && along > 0) {
      return nm - 0.01 * cur / (cur - prev);
    }
    prev = cur;
  }
  return std::nan("");
}

// The wavelength of the spectrum's trough (the coating's half-wave node, 620 nm at normal
// incidence for its 310 nm optical thickness): the vertex of the least-squares parabola through
// the lowest bin and two neighbours on each side (five bins: less sensitive to one bin's noise).
double TroughWavelength(const std::vector<proto::WavelengthBin>& bins,
                        const std::vector<double>& r) {
  size_t k = 2;
  for (size_t b = 2; b + 2 < r.size(); ++b) {
    if (r[b] < r[k]) k = b;
  }
  double sy = 0, sxy = 0, sx2y = 0;
  for (int x = -2; x <= 2; ++x) {
    const double y = r[k + x];
    sy += y;
    sxy += x * y;
    sx2y += x * x * y;
  }
  const double slope = sxy / 10.0, curv = (sx2y - 2.0 * sy) / 14.0;  // y = c + slope x + curv x^2
  const double h = bins[k].center_nm - bins[k - 1].center_nm;
  return bins[k].center_nm - h * slope / (2.0 * curv);
}

// Issue 10: the iridescent paint's colour moves with angle as its platelet stack's interference
// does. At 0, 30 and 60 degrees (1200 rays each) the traced reflectance's dominant wavelength
// (CIE, D65) must be within kIridescentTolNm of the closed form's, and so must its shift from
// normal incidence (closed form: -2.5 nm at 30, -12.1 nm at 60 degrees; 3.3 nm is the largest
// difference achieved, at 60 degrees, where the closed form leaves out light trapped under the
// top). The trough wavelength, which moves ~47 nm by 60 degrees, must be within the same 10 nm
// of the closed form's at each angle (4.4 nm achieved; its five-bin fit moves by ~3 nm with the
// noise of 1200 rays): a platelet traced with its normal-incidence phases at every angle keeps
// it at ~628 nm and fails.
constexpr double kIridescentTolNm = 10.0;

TEST(Iridescent, DominantWavelengthShiftsWithAngleAsTheObliqueStackSays) {
  absl::StatusOr<proto::Material> m = Preset("iridescent-blue");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->layers_size(), 1);
  ASSERT_TRUE(m->layers(0).has_platelets());
  ASSERT_EQ(m->backing().kind(), proto::Backing::BLACK);
  const uint64_t rays = 1200;
  double dom0_traced = 0, dom0_closed = 0, trough0_traced = 0, trough0_closed = 0;
  for (double theta : {0.0, 30.0, 60.0}) {
    const proto::SamplingPlan plan = OnePlan(theta, rays, 20);
    const double start = Now();
    absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
    ASSERT_TRUE(t.ok()) << t.status();
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    std::vector<double> traced(bins.size());
    for (size_t b = 0; b < bins.size(); ++b) traced[b] = t->energy().reflected(b);
    const std::vector<double> closed = IridescentClosedForm(*m, bins, theta);
    std::printf("iridescent-blue at %2.0f deg (%llu rays, %.1f s):\n  nm     traced  closed\n",
                theta, static_cast<unsigned long long>(rays), SecondsSince(start));
    for (size_t b = 0; b < bins.size(); ++b) {
      std::printf("  %5.1f  %.4f  %.4f\n", bins[b].center_nm, traced[b], closed[b]);
    }
    const double dom_t = DominantWavelength(bins, traced), dom_c = DominantWavelength(bins, closed);
    const double tr_t = TroughWavelength(bins, traced), tr_c = TroughWavelength(bins, closed);
    std::printf(
        "  dominant wavelength traced %.2f closed form %.2f; trough traced %.2f closed %.2f\n",
        dom_t, dom_c, tr_t, tr_c);
    ASSERT_TRUE(std::isfinite(dom_c) && std::isfinite(tr_c)) << theta;
    EXPECT_NEAR(dom_t, dom_c, kIridescentTolNm) << theta << " deg";
    EXPECT_NEAR(tr_t, tr_c, kIridescentTolNm) << theta << " deg";
    if (theta == 0.0) {
      dom0_traced = dom_t, dom0_closed = dom_c, trough0_traced = tr_t, trough0_closed = tr_c;
    } else {
      std::printf(
          "  shift from 0 deg: dominant traced %+.2f closed %+.2f; trough traced %+.2f "
          "closed %+.2f\n",
          dom_t - dom0_traced, dom_c - dom0_closed, tr_t - trough0_traced, tr_c - trough0_closed);
      EXPECT_NEAR(dom_t - dom0_traced, dom_c - dom0_closed, kIridescentTolNm) << theta << " deg";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// paint-rough-*: gloss

constexpr double kGlossThetaIn = 30.0;

// Walter et al.'s BRDF of the top interface averaged over a captured cell as eq. 9 averages the
// capture (tests/storage/walter.h), its fan triangles subdivided 4 times.
double WalterCellAverage(const storage::SphericalPolygon& p, const Vec3& i, double alpha,
                         double n) {
  return testing::WalterCellAverage(p, i, alpha, n, 4);
}

Vec3 Centre(const storage::SphericalPolygon& p) {
  Vec3 c;
  for (int k = 0; k < p.n; ++k) c += p.v[k];
  return Normalize(c);
}

struct Gloss {
  double walter_peak = 0;  // the highest cell average of Walter's BRDF
  // Flux-weighted means over the core (cells with Walter >= half its peak), 1/sr.
  double core_captured = 0, core_walter = 0, core_diffuse = 0;
  // RMS angle about the mirror (degrees) over the lobe (Walter >= 5% of its peak).
  double rms_captured = 0, rms_walter = 0;
  double diffuse = 0, diffuse_spread = 0;   // the pigment's BRDF away from the lobe; its RMS spread
  double mirror_flux = 0, fresnel = 0;      // flat top only: the mirror cell's f P, and Fresnel
  double mirror_omega = 0, mirror_psi = 0;  // its projected solid angle; its centre's angle
  int core_cells = 0, lobe_cells = 0, diffuse_cells = 0;
};

// Traces `name` at kGlossThetaIn and measures its gloss in the bins where the pigment absorbs
// most (sphere absorption >= 0.02 / um, 580-780 nm for the blue pigment: one sphere passes
// <= 20%), where the diffuse light under the gloss is weakest. The diffuse part is taken as the
// flux-weighted mean of the captured BRDF over the cells where Walter's is below 1% of its peak
// (theta_o < 70 degrees), and subtracted; its spread over those cells is reported.
// `tolerance` (if > 0) is the plan's subdivision tolerance; `diffuse` (if >= 0) is the diffuse
// level to subtract, measured elsewhere, for a lobe that leaves no cell below 1% of its peak.
Gloss MeasureGloss(const std::string& name, uint64_t rays, double tolerance = 0,
                   double diffuse = -1) {
  Gloss g;
  absl::StatusOr<proto::Material> m = Preset(name);
  EXPECT_TRUE(m.ok()) << name << ": " << m.status();
  if (!m.ok()) return g;
  const proto::Layer& layer = m->layers(0);
  const double n = layer.index();
  const double alpha = layer.top().has_gaussian()
                           ? 2.0 * layer.top().gaussian().rms_height_um() /
                                 layer.top().gaussian().correlation_length_um()
                           : 0.0;
  proto::SamplingPlan plan = OnePlan(kGlossThetaIn, rays, 20);
  if (tolerance > 0) plan.set_subdivision_tolerance(tolerance);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  std::vector<size_t> dark;
  for (size_t b = 0; b < bins.size(); ++b) {
    // SpectrumAt as the tracer reads it: linear, constant beyond the ends.
    const proto::Spectrum& a = layer.spheres().absorption();
    double v = a.value(0);
    for (int k = 1; k < a.value_size(); ++k) {
      if (bins[b].center_nm >= a.wavelength_nm(k - 1) && bins[b].center_nm <= a.wavelength_nm(k)) {
        const double f = (bins[b].center_nm - a.wavelength_nm(k - 1)) /
                         (a.wavelength_nm(k) - a.wavelength_nm(k - 1));
        v = a.value(k - 1) + f * (a.value(k) - a.value(k - 1));
      } else if (bins[b].center_nm > a.wavelength_nm(k)) {
        v = a.value(k);
      }
    }
    if (v >= 0.02) dark.push_back(b);
  }
  EXPECT_GE(dark.size(), 5u) << name;
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> tree = Trace(*m, plan);
  EXPECT_TRUE(tree.ok()) << name << ": " << tree.status();
  if (!tree.ok()) return g;
  absl::StatusOr<proto::BrdfSphere> sphere = SphereOf(*m, plan, *tree);
  EXPECT_TRUE(sphere.ok()) << sphere.status();
  if (!sphere.ok()) return g;
  const proto::Direction in = proto::IncidentDirections(plan).at(0);
  absl::StatusOr<storage::IncidentBrdf> brdf = storage::IncidentBrdf::Create(*sphere, in);
  EXPECT_TRUE(brdf.ok()) << brdf.status();
  if (!brdf.ok()) return g;
  const Vec3 i = DirectionFromAngles(kGlossThetaIn, 0.0);
  const Vec3 mirror = DirectionFromAngles(kGlossThetaIn, 180.0);
  struct C {
    double captured, walter, projected, psi;
    Vec3 centre;
  };
  std::vector<C> cells;
  for (const storage::IncidentBrdf::Cell& cell : brdf->common_cells()) {
    if (cell.transmitted) continue;
    C c;
    c.captured = 0;
    for (size_t b : dark) c.captured += cell.value[b] / dark.size();
    c.walter = alpha > 0 ? WalterCellAverage(cell.polygon, i, alpha, n) : 0.0;
    c.projected = cell.projected;
    c.centre = Centre(cell.polygon);
    c.psi = std::acos(std::clamp(Dot(c.centre, mirror), -1.0, 1.0));
    cells.push_back(c);
    g.walter_peak = std::max(g.walter_peak, c.walter);
  }
  // The diffuse level.
  double dsum = 0, dsum2 = 0, dp = 0;
  for (const C& c : cells) {
    const bool away = alpha > 0 ? c.walter < 0.01 * g.walter_peak : c.psi > Radians(20.0);
    if (!away || c.centre.z < std::cos(Radians(70.0))) continue;
    dsum += c.captured * c.projected;
    dsum2 += c.captured * c.captured * c.projected;
    dp += c.projected;
    ++g.diffuse_cells;
  }
  g.diffuse = dp > 0 ? dsum / dp : 0.0;
  g.diffuse_spread = dp > 0 ? std::sqrt(std::max(0.0, dsum2 / dp - g.diffuse * g.diffuse)) : 0.0;
  if (diffuse >= 0) g.diffuse = diffuse;
  if (alpha == 0) {
    const double s = std::sin(Radians(kGlossThetaIn)), ci = std::cos(Radians(kGlossThetaIn));
    const double ct = std::sqrt(1 - s * s / (n * n));
    const double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
    g.fresnel = 0.5 * (rs * rs + rp * rp);
    // The mirror direction's cell (the capture's smallest, at the pole of the specular frame):
    // a flat top sends every ray's reflection there, F in every bin.
    const C* best = nullptr;
    for (const C& c : cells) {
      if (best == nullptr || c.psi < best->psi) best = &c;
    }
    if (best != nullptr) {
      g.mirror_flux = (best->captured - g.diffuse) * best->projected;
      g.mirror_omega = best->projected;
      g.mirror_psi = Degrees(best->psi);
    }
  } else {
    double cp = 0, wp = 0, pp = 0, cm = 0, cm2 = 0, wm = 0, wm2 = 0;
    for (const C& c : cells) {
      if (c.walter >= 0.5 * g.walter_peak) {
        cp += (c.captured - g.diffuse) * c.projected;
        wp += c.walter * c.projected;
        pp += c.projected;
        ++g.core_cells;
      }
      if (c.walter >= 0.05 * g.walter_peak) {
        cm += (c.captured - g.diffuse) * c.projected;
        cm2 += (c.captured - g.diffuse) * c.projected * c.psi * c.psi;
        wm += c.walter * c.projected;
        wm2 += c.walter * c.projected * c.psi * c.psi;
        ++g.lobe_cells;
      }
    }
    g.core_captured = cp / pp;
    g.core_walter = wp / pp;
    g.core_diffuse = g.diffuse;
    g.rms_captured = Degrees(std::sqrt(cm2 / cm));
    g.rms_walter = Degrees(std::sqrt(wm2 / wm));
  }
  std::printf(
      "%s (alpha %.2f): %llu rays in %.1f s, %d records, %zu dark bins; diffuse %.5f /sr "
      "(spread %.5f over %d cells)\n",
      name.c_str(), alpha, static_cast<unsigned long long>(rays), SecondsSince(start),
      tree->records_size(), dark.size(), g.diffuse, g.diffuse_spread, g.diffuse_cells);
  return g;
}

// paint-rough-0: a flat top sends every ray's reflection into the mirror cell, F(30 deg) of air
// to the matrix in every bin; the pigment's diffuse light adds its BRDF times the cell's
// 1e-6 sr (~2e-9). 1.2e-7 achieved.
TEST(Gloss, FlatTopMirrorCellHoldsTheFresnelReflectance) {
  const Gloss g = MeasureGloss("paint-rough-0", 3000);
  std::printf(
      "paint-rough-0: mirror cell (P %.3g sr, %.3f deg off) f P - diffuse %.8f, Fresnel %.8f\n",
      g.mirror_omega, g.mirror_psi, g.mirror_flux, g.fresnel);
  EXPECT_NEAR(g.mirror_flux, g.fresnel, 5e-7);
}

// paint-rough-1.5 (alpha = 2 * 1.5 / 20 = 0.15; 3000 rays) and paint-rough-3 (alpha 0.3; 20000
// rays, which its capture needs to split the wider lobe into 36 cells) at 30 degrees. The core
// of the specular peak (cells where Walter's BRDF is above half its peak) holds ~900 and ~6000
// of the specular exits, relative standard errors of ~3.3% and ~1.3%, so its height is held to
// 10% (-0.5% and -1.9% achieved); the lobe's RMS angle about the mirror (cells above 5% of the
// peak) to 5% (-1.2% and -0.4% achieved). The diffuse light under the peak is 5% and 20% of it
// in these bins (0.0025 and 0.0029 /sr). paint-rough-6 has a test of its own below.
TEST(Gloss, RoughTopPeakHeightAndWidthAreWalters) {
  const struct {
    const char* name;
    uint64_t rays;
  } kPaints[] = {{"paint-rough-1.5", 3000}, {"paint-rough-3", 20000}};
  for (const auto& paint : kPaints) {
    const Gloss g = MeasureGloss(paint.name, paint.rays);
    std::printf(
        "%s: core (%d cells): captured - diffuse %.5f, Walter %.5f (rel %+.3f); lobe (%d "
        "cells) rms angle captured %.2f Walter %.2f deg (rel %+.3f)\n",
        paint.name, g.core_cells, g.core_captured, g.core_walter,
        g.core_captured / g.core_walter - 1, g.lobe_cells, g.rms_captured, g.rms_walter,
        g.rms_captured / g.rms_walter - 1);
    ASSERT_GE(g.core_cells, 3) << paint.name;
    ASSERT_GE(g.lobe_cells, 8) << paint.name;
    ASSERT_GE(g.diffuse_cells, 5) << paint.name;
    // The gloss stands well above the pigment's light.
    EXPECT_LT(g.diffuse, 0.25 * g.core_walter) << paint.name;
    EXPECT_NEAR(g.core_captured, g.core_walter, 0.10 * g.core_walter) << paint.name;
    EXPECT_NEAR(g.rms_captured, g.rms_walter, 0.05 * g.rms_walter) << paint.name;
  }
}

// paint-rough-6 (alpha 0.6): the lobe covers the hemisphere, so no cell lies below 1% of Walter's
// peak to measure the pigment's light under it; that is taken from paint-rough-0, the same
// pigment under a flat top (cells more than 20 degrees off the mirror, theta_o < 70). Traced
// with 4 10^4 rays and the subdivision tolerance at 0.1 to resolve the lobe (~80 cells).
// The lobe's RMS angle about the mirror is Walter's within 5% (+0.7% achieved). Its core (cells
// above half of Walter's peak, which lies near grazing, theta_o 60-85) is held only to 20%: it
// stands 10-17% above Walter plus the flat top's diffuse light (at 4 10^4 and 10^5 rays, and
// for cores limited to theta_o < 60, 70 or 80), growing with theta_o from ~0% below 20 degrees,
// while the diffuse light is 40-60% of Walter there. That excess is the pigment's light, not
// the gloss: through a rough top it also leaves at angles a flat top traps by total internal
// reflection (the diffuse share, captured minus Walter, rises from 0.0027 at theta_o < 20 to
// 0.0035 beyond 70 under this top, and falls from 0.0028 to 0.0017 under the flat one).
TEST(Gloss, RoughestTopLobeWidthIsWalters) {
  const Gloss flat = MeasureGloss("paint-rough-0", 3000);
  ASSERT_GE(flat.diffuse_cells, 5);
  const Gloss g = MeasureGloss("paint-rough-6", 40000, 0.1, flat.diffuse);
  std::printf(
      "paint-rough-6: flat-top diffuse %.5f /sr; core (%d cells): captured - diffuse %.5f, "
      "Walter %.5f (rel %+.3f); lobe (%d cells) rms angle captured %.2f Walter %.2f deg (rel "
      "%+.3f)\n",
      flat.diffuse, g.core_cells, g.core_captured, g.core_walter,
      g.core_captured / g.core_walter - 1, g.lobe_cells, g.rms_captured, g.rms_walter,
      g.rms_captured / g.rms_walter - 1);
  ASSERT_GE(g.core_cells, 3);
  ASSERT_GE(g.lobe_cells, 30);
  EXPECT_NEAR(g.rms_captured, g.rms_walter, 0.05 * g.rms_walter);
  EXPECT_NEAR(g.core_captured, g.core_walter, 0.20 * g.core_walter);
}

}  // namespace
}  // namespace gonio::paints
