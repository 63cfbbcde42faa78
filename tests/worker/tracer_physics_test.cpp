// The tracer against closed forms and conservation laws (paper section 2, DESIGN.md's optics
// model): a single interface, the thin films of Figure 10, the incoherent glass pane, energy.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/tracer.h"

namespace gonio::worker {
namespace {

using Complex = std::complex<double>;

proto::Material Film(double index, double optical_thickness_nm, proto::Backing::Kind backing) {
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(index);
  l->set_optical_thickness_nm(optical_thickness_nm);
  m.mutable_backing()->set_kind(backing);
  return m;
}

proto::Material Slab(double index, double thickness_um) {
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(index);
  l->set_thickness_um(thickness_um);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  return m;
}

proto::SamplingPlan Plan(double theta, uint64_t rays) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(rays);
  return proto::WithDefaults(p);
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double theta) {
  proto::Direction in;
  in.set_theta_deg(theta);
  absl::StatusOr<proto::CaptureTree> tree = TraceTask(m, plan, 0, in);
  EXPECT_TRUE(tree.ok()) << tree.status();
  return tree.ok() ? *tree : proto::CaptureTree();
}

// Sum of the records' ratios per bin: the directional-hemispherical albedo.
std::vector<double> Albedo(const proto::CaptureTree& t, bool transmitted) {
  std::vector<double> sum(t.wavelength_nm_size(), 0.0);
  for (const proto::CellRecord& r : t.records()) {
    if (r.transmitted() != transmitted) continue;
    for (int b = 0; b < r.ratio_size(); ++b) sum[b] += r.ratio(b);
  }
  return sum;
}

// Bin average of f(sigma) uniformly in wavenumber (DESIGN.md), composite Simpson.
template <typename F>
double BinAverage(const proto::WavelengthBin& bin, F f, int intervals = 4000) {
  const double a = 1.0 / bin.hi_nm, b = 1.0 / bin.lo_nm, h = (b - a) / intervals;
  double s = f(a) + f(b);
  for (int i = 1; i < intervals; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0 / (b - a);
}

struct SP {
  double s, p;
};
SP FresnelR(double n1, double n2, double theta_i) {
  const double ci = std::cos(theta_i), st = n1 / n2 * std::sin(theta_i);
  const double ct = std::sqrt(1 - st * st);
  const double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  const double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
  return {rs * rs, rp * rp};
}
// Incoherent lossless slab: R1 + T1^2 R1 / (1 - R1^2) = 2 R1 / (1 + R1).
double SlabR(double r1) { return r1 + (1 - r1) * (1 - r1) * r1 / (1 - r1 * r1); }

TEST(SingleInterfaceTest, ReflectanceIsTheFresnelAverageAtBrewsterAndElsewhere) {
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(1.5);
  const double brewster = Degrees(std::atan(1.5));
  for (double theta : {0.0, 30.0, brewster, 70.0}) {
    const proto::CaptureTree t = Trace(m, Plan(theta, 16), theta);
    const SP r = FresnelR(1.0, 1.5, Radians(theta));
    const std::vector<double> R = Albedo(t, false), T = Albedo(t, true);
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      EXPECT_NEAR(R[b], 0.5 * (r.s + r.p), 1e-12) << theta;
      EXPECT_NEAR(R[b] + T[b], 1.0, 1e-12) << theta;
    }
    if (theta == brewster) {
      // Issue 10 item 7: not 0.5 r.s (the line above with r.p = 0), but the closed form at
      // Brewster's angle, theta_i + theta_t = 90 deg: r_s = -cos(2 theta_B) = (1 - n^2) / (1 + n^2)
      // and r_p = 0 (Born and Wolf 1.5.3), so R = ((n^2 - 1) / (n^2 + 1))^2 / 2 = 0.0739645.
      const double rs = (1.5 * 1.5 - 1) / (1.5 * 1.5 + 1);
      for (int b = 0; b < t.wavelength_nm_size(); ++b) EXPECT_NEAR(R[b], 0.5 * rs * rs, 1e-12);
    }
  }
}

TEST(SingleInterfaceTest, TotalInternalReflectionReflectsEverything) {
  proto::Material m;
  m.set_ambient_index(1.5);
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  const proto::CaptureTree t = Trace(m, Plan(60, 16), 60);
  for (int b = 0; b < t.wavelength_nm_size(); ++b) {
    EXPECT_NEAR(Albedo(t, false)[b], 1.0, 1e-12);
    EXPECT_EQ(Albedo(t, true)[b], 0.0);
  }
}

// Figure 10: films of index 2.3 in air on a black backing of index 1, normal incidence. Returns
// the largest deviation from the bin-averaged closed form, each bin checked against `tolerance`.
double Figure10Error(double power_threshold, double tolerance) {
  const double n = 2.3, r01 = (1 - n) / (1 + n), r12 = (n - 1) / (n + 1);
  double worst = 0.0;
  for (double ot : {218.5, 264.5, 310.5, 345.0, 448.5, 517.5, 586.5, 667.0}) {
    proto::SamplingPlan plan = Plan(0, 64);
    if (power_threshold > 0) plan.set_power_threshold(power_threshold);
    const proto::CaptureTree t = Trace(Film(n, ot, proto::Backing::BLACK), plan, 0);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    const std::vector<double> R = Albedo(t, false);
    EXPECT_EQ(R.size(), 20u);
    for (size_t b = 0; b < bins.size() && b < R.size(); ++b) {
      const double expected = BinAverage(bins[b], [&](double sigma) {
        const Complex e = std::exp(Complex(0, 2 * 2 * kPi * ot * sigma));  // e^{2 i delta}
        return std::norm((r01 + r12 * e) / (1.0 + r01 * r12 * e));
      });
      EXPECT_NEAR(R[b], expected, tolerance) << "film " << ot << " bin " << bins[b].center_nm;
      EXPECT_NEAR(t.energy().reflected(b), R[b], 1e-12);
      worst = std::max(worst, std::abs(R[b] - expected));
    }
  }
  return worst;
}

TEST(ThinFilmTest, Figure10MatchesTheClosedFormAveragedOverBins) {
  const double worst = Figure10Error(0, 0.002);  // the plan's default power threshold
  std::printf("Figure 10 (default threshold): max |R - closed form| = %.3g\n", worst);
}

// What remains at the default threshold is the cut tail of the Airy series; with a lower one the
// simulation converges on the closed form.
TEST(ThinFilmTest, Figure10ConvergesAsTheThresholdFalls) {
  const double worst = Figure10Error(1e-15, 1e-6);
  std::printf("Figure 10 (threshold 1e-15): max |R - closed form| = %.3g\n", worst);
  // Issue 10 item 4: thresholds below the planar cut of 1e-15 change the trees, and the error
  // of the truncated Airy series must fall with them (its cross terms are ~2 sqrt(cut)).
  const double finer = Figure10Error(1e-19, 1e-6);
  const double finest = Figure10Error(1e-23, 1e-6);
  std::printf("Figure 10 (threshold 1e-19): %.3g, (1e-23): %.3g\n", finer, finest);
  EXPECT_NE(finer, worst);
  EXPECT_LT(finer, worst / 3.0);
  EXPECT_LT(finest, finer / 3.0);
}

// An oblique free-standing film against the Airy formula per polarization. With a tile narrower
// than one round trip's lateral walk the parallel exits wrap around the tile between bounces, so
// this checks that the far-field phase uses the unwrapped exit positions.
TEST(ThinFilmTest, ObliqueFilmMatchesAiryAcrossTileWraps) {
  const double n = 2.3, ot = 310.5, theta = 60;
  const double c0 = std::cos(Radians(theta)), s1 = std::sin(Radians(theta)) / n;
  const double c1 = std::sqrt(1 - s1 * s1);
  const double rs01 = (c0 - n * c1) / (c0 + n * c1), rp01 = (n * c0 - c1) / (n * c0 + c1);
  for (double tile : {2000.0, 0.05}) {
    proto::Material m = Film(n, ot, proto::Backing::TRANSPARENT);
    m.set_tile_width_um(tile);
    proto::SamplingPlan plan = Plan(theta, 64);
    plan.set_power_threshold(1e-15);
    const proto::CaptureTree t = Trace(m, plan, theta);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    const std::vector<double> R = Albedo(t, false), T = Albedo(t, true);
    double worst = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double expected = BinAverage(bins[b], [&](double sigma) {
        const Complex e = std::exp(Complex(0, 2 * 2 * kPi * ot * c1 * sigma));
        const auto airy = [&](double r) {  // r12 = -r01 for a film in air
          return std::norm((r - r * e) / (1.0 - r * r * e));
        };
        return 0.5 * (airy(rs01) + airy(rp01));
      });
      EXPECT_NEAR(R[b], expected, 1e-6) << "tile " << tile << " bin " << b;
      EXPECT_NEAR(R[b] + T[b], 1.0, 1e-6);
      worst = std::max(worst, std::abs(R[b] - expected));
    }
    std::printf("oblique film at 60 deg, tile %g um: max |R - Airy| = %.3g\n", tile, worst);
  }
}

// The same film near grazing incidence (issue 9 item 5), one traced tree reused for every ray:
// inside the film the rays run at the critical angle (sin theta_1 = sin 89 deg / 2.3), so R
// is near 1 at every internal bounce and each exit direction gathers hundreds of parallel exits
// on one path lattice -- the cluster sums that take their lag sums by FFT (LatticeSum). Against
// the bin-averaged Airy formula per polarization, and R + T = 1.
TEST(ThinFilmTest, GrazingFilmMatchesAiry) {
  const double n = 2.3, ot = 310.5;
  for (double theta : {85.0, 88.0, 89.0}) {
    const double c0 = std::cos(Radians(theta)), s1 = std::sin(Radians(theta)) / n;
    const double c1 = std::sqrt(1 - s1 * s1);
    const double rs01 = (c0 - n * c1) / (c0 + n * c1), rp01 = (n * c0 - c1) / (n * c0 + c1);
    const proto::SamplingPlan plan = Plan(theta, 4);
    const proto::CaptureTree t = Trace(Film(n, ot, proto::Backing::TRANSPARENT), plan, theta);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    const std::vector<double> R = Albedo(t, false), T = Albedo(t, true);
    ASSERT_EQ(R.size(), bins.size());
    double worst = 0.0, worst_sum = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double expected = BinAverage(bins[b], [&](double sigma) {
        const Complex e = std::exp(Complex(0, 2 * 2 * kPi * ot * c1 * sigma));
        const auto airy = [&](double r) { return std::norm((r - r * e) / (1.0 - r * r * e)); };
        return 0.5 * (airy(rs01) + airy(rp01));
      });
      EXPECT_NEAR(R[b], expected, 5e-8) << "theta " << theta << " bin " << b;
      EXPECT_NEAR(R[b] + T[b], 1.0, 5e-8) << "theta " << theta << " bin " << b;
      worst = std::max(worst, std::abs(R[b] - expected));
      worst_sum = std::max(worst_sum, std::abs(R[b] + T[b] - 1.0));
    }
    std::printf("film at %g deg: max |R - Airy| = %.3g, max |R + T - 1| = %.3g\n", theta, worst,
                worst_sum);
  }
}

TEST(CoherenceTest, ThickGlassPaneAddsInPowerWithoutFringes) {
  const proto::CaptureTree t = Trace(Slab(1.5, 3000), Plan(0, 64), 0);
  const double r1 = 0.04, expected = SlabR(r1);
  const std::vector<double> R = Albedo(t, false);
  double worst = 0.0, fringe = 0.0;
  for (size_t b = 0; b < R.size(); ++b) {
    // Issue 10 item 5: 1e-4 (the error achieved is ~3e-5; a sinc without its pi is 1.9e-4 off).
    EXPECT_NEAR(R[b], expected, 1e-4) << b;
    worst = std::max(worst, std::abs(R[b] - expected));
    if (b > 0) fringe = std::max(fringe, std::abs(R[b] - R[b - 1]));
  }
  EXPECT_LT(fringe, 5e-4);
  std::printf("glass pane: max |R - slab formula| = %.3g, max adjacent-bin step = %.3g\n", worst,
              fringe);
}

TEST(CoherenceTest, ObliqueGlassPaneMatchesThePolarizedSlabAverage) {
  const double theta = 45;
  const proto::CaptureTree t = Trace(Slab(1.5, 3000), Plan(theta, 64), theta);
  const SP r = FresnelR(1.0, 1.5, Radians(theta));
  const double expected = 0.5 * (SlabR(r.s) + SlabR(r.p));
  const std::vector<double> R = Albedo(t, false);
  double worst = 0.0;
  for (size_t b = 0; b < R.size(); ++b) {
    // Issue 10 item 5: 1e-4 (the error achieved is ~3e-5; a sinc without its pi is 1.9e-4 off).
    EXPECT_NEAR(R[b], expected, 1e-4) << b;
    worst = std::max(worst, std::abs(R[b] - expected));
  }
  std::printf("glass pane at 45 deg: max |R - slab formula| = %.3g\n", worst);
}

TEST(EnergyTest, LosslessSlabsConserveEnergy) {
  struct Case {
    const char* name;
    proto::Material m;
  };
  const Case cases[] = {{"glass pane", Slab(1.5, 3000)},
                        {"free-standing film", Film(2.3, 310.5, proto::Backing::TRANSPARENT)}};
  for (const Case& c : cases) {
    for (double theta : {0.0, 45.0, 80.0}) {
      const proto::CaptureTree t = Trace(c.m, Plan(theta, 64), theta);
      const std::vector<double> R = Albedo(t, false), T = Albedo(t, true);
      double worst_records = 0.0, worst_energy = 0.0;
      for (size_t b = 0; b < R.size(); ++b) {
        const proto::EnergyBalance& e = t.energy();
        EXPECT_NEAR(R[b] + T[b], 1.0, 1e-4) << c.name << " theta " << theta << " bin " << b;
        EXPECT_NEAR(e.reflected(b) + e.transmitted(b), 1.0, 1e-4) << c.name << " " << theta;
        EXPECT_EQ(e.absorbed(b), 0.0);
        EXPECT_EQ(e.lost(b), 0.0);
        EXPECT_LE(std::abs(e.cut_off(b)), 1e-3) << c.name << " " << theta;  // issue 10 item 1
        worst_records = std::max(worst_records, std::abs(R[b] + T[b] - 1));
        worst_energy = std::max(worst_energy, std::abs(e.reflected(b) + e.transmitted(b) - 1));
      }
      std::printf("%s at %g deg: max |R + T - 1| records %.3g, energy %.3g, cut_off %.3g\n", c.name,
                  theta, worst_records, worst_energy, t.energy().cut_off(0));
    }
  }
}

double Balance(const proto::EnergyBalance& e, int b) {
  return e.reflected(b) + e.transmitted(b) + e.absorbed(b) + e.cut_off(b) + e.lost(b);
}

proto::Spectrum Ramp(double at380, double at780) {
  proto::Spectrum s;
  s.add_wavelength_nm(380);
  s.add_value(at380);
  s.add_wavelength_nm(780);
  s.add_value(at780);
  return s;
}

// An absorbing layer index-matched to the ambient: one pass down, Fresnel at the bottom, one
// pass up, so Bouguer's law gives closed forms; TIR at the bottom at 45 degrees.
TEST(AbsorptionTest, BouguerAttenuationAndFullBalance) {
  proto::Material m = Slab(1.5, 100);
  m.set_ambient_index(1.5);
  *m.mutable_layers(0)->mutable_absorption() = Ramp(0.002, 0.01);
  for (double theta : {0.0, 45.0}) {
    const proto::SamplingPlan plan = Plan(theta, 64);
    const proto::CaptureTree t = Trace(m, plan, theta);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    const std::vector<double> R = Albedo(t, false), T = Albedo(t, true);
    const double path = 100 / std::cos(Radians(theta));
    const SP r12 = FresnelR(1.5, 1.0, Radians(theta));
    const double rb = theta == 0 ? 0.04 : 1.0;  // 45 degrees is beyond the critical angle
    EXPECT_NEAR(theta == 0 ? 0.5 * (r12.s + r12.p) : 1.0, rb, 1e-15);
    for (size_t b = 0; b < bins.size(); ++b) {
      const double alpha = 0.002 + 0.008 * (bins[b].center_nm - 380) / 400;
      EXPECT_NEAR(R[b], rb * std::exp(-2 * alpha * path), 1e-12) << theta << " " << b;
      EXPECT_NEAR(T[b], (1 - rb) * std::exp(-alpha * path), 1e-12) << theta << " " << b;
      EXPECT_NEAR(Balance(t.energy(), static_cast<int>(b)), 1.0, 1e-12);
      EXPECT_GT(t.energy().absorbed(b), 0.1);
      EXPECT_LE(std::abs(t.energy().cut_off(b)), 1e-3) << theta << " " << b;  // issue 10 item 1
    }
  }
}

// The same slab with a spectrum of six knots (Figure 6's blue pigment, scaled): alpha is linear
// between knots, so the tracer takes Bouguer's factors run by run as geometric progressions
// (Medium::runs, ray_tree.h), and every bin must still give exp(-alpha(lambda_b) s) exactly.
TEST(AbsorptionTest, PiecewiseLinearSpectrumAttenuatesEveryBinByItsOwnAlpha) {
  proto::Material m = Slab(1.5, 100);
  m.set_ambient_index(1.5);
  const double nm[] = {380, 460, 530, 600, 700, 780};
  const double alpha[] = {0.006, 0.001, 0.02, 0.035, 0.03, 0.015};
  proto::Spectrum* a = m.mutable_layers(0)->mutable_absorption();
  for (int i = 0; i < 6; ++i) {
    a->add_wavelength_nm(nm[i]);
    a->add_value(alpha[i]);
  }
  const proto::SamplingPlan plan = Plan(0.0, 16);
  const proto::CaptureTree t = Trace(m, plan, 0.0);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const std::vector<double> T = Albedo(t, true);
  double worst = 0;
  for (size_t b = 0; b < bins.size(); ++b) {
    const double c = bins[b].center_nm;
    int k = 0;
    while (nm[k + 1] < c) ++k;
    const double al = alpha[k] + (alpha[k + 1] - alpha[k]) * (c - nm[k]) / (nm[k + 1] - nm[k]);
    const double want = 0.96 * std::exp(-al * 100);
    EXPECT_NEAR(T[b] / want, 1.0, 1e-12) << b;
    worst = std::max(worst, std::abs(T[b] / want - 1.0));
    EXPECT_NEAR(Balance(t.energy(), static_cast<int>(b)), 1.0, 1e-12);
  }
  std::printf("six-knot absorption spectrum: max |T / closed form - 1| %.2g\n", worst);
}

// An absorbing clear-coat over a coloured Lambertian reflector: every exit of a Lambertian
// bounce is its own coherence group, so the per-ray ledger balances exactly.
TEST(AbsorptionTest, AbsorbingLayerOverLambertianBalances) {
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(1.5);
  l->set_thickness_um(20);
  *l->mutable_absorption() = Ramp(0.05, 0.001);
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  *m.mutable_backing()->mutable_reflectance() = Ramp(0.2, 0.9);
  const proto::CaptureTree t = Trace(m, Plan(30, 2000), 30);
  double worst = 0.0;
  for (int b = 0; b < t.wavelength_nm_size(); ++b) {
    EXPECT_NEAR(Balance(t.energy(), b), 1.0, 1e-6) << b;
    EXPECT_GT(t.energy().absorbed(b), 0.05);
    EXPECT_LE(std::abs(t.energy().cut_off(b)), 1e-3) << b;  // issue 10 item 1
    worst = std::max(worst, std::abs(Balance(t.energy(), b) - 1));
  }
  EXPECT_GT(t.records_size(), 1);
  std::printf("absorbing layer over Lambertian: max |R+T+A+cut+lost - 1| = %.3g\n", worst);
}

// A bare Lambertian reflector returns rho(lambda) of the light, all of it diffusely.
TEST(AbsorptionTest, BareLambertianReturnsItsReflectance) {
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  *m.mutable_backing()->mutable_reflectance() = Ramp(0.2, 0.9);
  const proto::CaptureTree t = Trace(m, Plan(10, 500), 10);
  for (int b = 0; b < t.wavelength_nm_size(); ++b) {
    const double rho = 0.2 + 0.7 * (t.wavelength_nm(b) - 380) / 400;
    EXPECT_NEAR(Albedo(t, false)[b], rho, 1e-12);
    EXPECT_NEAR(t.energy().absorbed(b), 1 - rho, 1e-12);
  }
}

// DISCARD sides: a pane much thicker than the tile is wide loses the refracted light at the
// sides, and the loss is reported.
TEST(SidesTest, DiscardCountsLostRays) {
  proto::Material m = Slab(1.5, 3000);
  m.set_tile_width_um(100);
  m.set_sides(proto::Material::DISCARD);
  const proto::CaptureTree t = Trace(m, Plan(45, 256), 45);
  const SP r = FresnelR(1.0, 1.5, Radians(45));
  for (int b = 0; b < t.wavelength_nm_size(); ++b) {
    EXPECT_NEAR(t.energy().reflected(b), 0.5 * (r.s + r.p), 1e-12);
    EXPECT_NEAR(t.energy().lost(b), 1 - 0.5 * (r.s + r.p), 1e-12);
    EXPECT_NEAR(Balance(t.energy(), b), 1.0, 1e-12);
  }
  // The same pane tiled loses nothing.
  m.set_sides(proto::Material::TILE);
  const proto::CaptureTree tiled = Trace(m, Plan(45, 256), 45);
  EXPECT_EQ(tiled.energy().lost(0), 0.0);
}

}  // namespace
}  // namespace gonio::worker
