// Polarimetric capture (issue 32 item 1): the Mueller matrices the tracer stores per record and
// bin against closed forms. A smooth black dielectric (n 1.5) at 30, 56.31 (Brewster) and 70
// degrees: the normalised specular matrix of Fresnel's r_s, r_p (Born and Wolf 1.5.3; the frames
// and signs of storage/mueller.h). The 310.5 nm film at 45 degrees against the Airy amplitudes of
// the coherent stack per bin (a different route from the tracer's sum of rays), with the
// retardance arg(r_s conj(r_p)) shown to matter. A Lambertian backing: a pure depolarizer. Every
// stored matrix realizable (row bounds, Cloude's coherency eigenvalues), and a plain plan's
// records unchanged by the option.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/storage/mueller.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/tracer.h"
#include "mueller_test.h"

namespace gonio::worker {
namespace {

using Complex = std::complex<double>;
using storage::Mueller;

proto::SamplingPlan Plan(double theta, uint64_t rays, bool polarimetric) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(rays);
  p.set_polarimetric(polarimetric);
  return proto::WithDefaults(p);
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double theta,
                         double phi = 0.0) {
  proto::Direction in;
  in.set_theta_deg(theta);
  in.set_phi_deg(phi);
  absl::StatusOr<proto::CaptureTree> tree = TraceTask(m, plan, 0, in);
  EXPECT_TRUE(tree.ok()) << tree.status();
  return tree.ok() ? *tree : proto::CaptureTree();
}

Mueller RecordMueller(const proto::CellRecord& r, int b) {
  Mueller m{};
  for (int k = 0; k < 16; ++k) m[k] = r.mueller(16 * b + k);
  return m;
}

// The brightest reflected record: the specular cell of a smooth surface.
const proto::CellRecord& Specular(const proto::CaptureTree& t) {
  int best = -1;
  for (int j = 0; j < t.records_size(); ++j) {
    if (t.records(j).transmitted()) continue;
    if (best < 0 || t.records(j).ratio(0) > t.records(best).ratio(0)) best = j;
  }
  EXPECT_GE(best, 0);
  return t.records(best);
}

proto::Material BlackDielectric(double n) {
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(n);
  return m;
}

// Every stored matrix realizable: M00 >= |M0j|, |Mi0| and Cloude's eigenvalues >= -noise, the
// noise being 3 standard errors of the matrix (the root of the elements' summed variances, which
// bounds the eigenvalues' perturbation by Weyl's inequality with |dH|_2 <= |dH|_F = |dM|_F / 2)
// plus 1e-12 of M00 for rounding. Returns the worst (most negative) margin seen.
double CheckRealizable(const proto::CaptureTree& t, const char* what) {
  double worst = INFINITY;
  int checked = 0;
  for (const proto::CellRecord& r : t.records()) {
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      const Mueller m = RecordMueller(r, b);
      double var = 0;
      for (int k = 0; k < 16; ++k) var += r.mueller_variance(16 * b + k);
      const double noise = 3.0 * std::sqrt(var) + 1e-12 * m[0];
      const double row = testing::RowBoundExcess(m), lambda = testing::CloudeMinEigenvalue(m);
      EXPECT_LE(row, noise) << what << " record " << r.key() << " bin " << b;
      EXPECT_GE(lambda, -noise) << what << " record " << r.key() << " bin " << b;
      worst = std::min(worst, std::min(-row, lambda) / std::max(m[0], 1e-300));
      ++checked;
    }
  }
  std::printf("%s: %d stored matrices realizable; worst margin %.3g of M00\n", what, checked,
              worst);
  return worst;
}

TEST(MuellerHelpersTest, CloudeCriterionSeesJonesMatricesAsRankOne) {
  // A Jones matrix's Mueller matrix has H of rank 1 (eigenvalues M00, 0, 0, 0); a mirror image of
  // it in M23's sign is not realizable by any Jones matrix in this convention when diattenuating.
  const Complex j[4] = {Complex(0.3, -0.2), Complex(0.1, 0.05), Complex(-0.07, 0.2), 0.6};
  const Mueller m = storage::MuellerFromJones(j);
  EXPECT_NEAR(testing::CloudeMinEigenvalue(m), 0.0, 1e-14);
  EXPECT_LE(testing::RowBoundExcess(m), 0.0);
  Mueller bad = m;
  bad[5] = -bad[5];  // M11 flipped: not a sum of Jones matrices
  EXPECT_LT(testing::CloudeMinEigenvalue(bad), -1e-3);
}

// Fresnel of one interface, real below the critical angle.
void FresnelAmplitudes(double n1, double n2, double theta, double* rs, double* rp) {
  const double ci = std::cos(theta), st = n1 / n2 * std::sin(theta);
  const double ct = std::sqrt(1 - st * st);
  *rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  *rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
}

TEST(MuellerTraceTest, SmoothDielectricSpecularMatrixIsFresnels) {
  const double n = 1.5;
  for (double theta : {30.0, Degrees(std::atan(n)), 70.0}) {
    const proto::CaptureTree t = Trace(BlackDielectric(n), Plan(theta, 16, true), theta);
    const proto::CellRecord& spec = Specular(t);
    ASSERT_EQ(spec.mueller_size(), 16 * t.wavelength_nm_size());
    double rs, rp;
    FresnelAmplitudes(1.0, n, Radians(theta), &rs, &rp);
    const double Rs = rs * rs, Rp = rp * rp;
    const double m01 = (Rs - Rp) / (Rs + Rp), m22 = 2 * rs * rp / (Rs + Rp);
    double worst = 0;
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      const Mueller m = RecordMueller(spec, b);
      const double m00 = m[0];
      EXPECT_NEAR(m00, 0.5 * (Rs + Rp), 1e-12);
      // The invariants: |m01| and the retardance circle's radius...
      EXPECT_NEAR(std::abs(m[1] / m00), std::abs(m01), 1e-3) << theta;
      EXPECT_NEAR(std::hypot(m[10], m[11]) / m00, std::abs(m22), 1e-3) << theta;
      // ... and every element with its sign, in storage/mueller.h's frames.
      const double want[16] = {1, m01, 0, 0, m01, 1, 0, 0, 0, 0, m22, 0, 0, 0, 0, m22};
      for (int k = 0; k < 16; ++k) {
        EXPECT_NEAR(m[k] / m00, want[k], 1e-3) << theta << " element " << k;
        worst = std::max(worst, std::abs(m[k] / m00 - want[k]));
      }
    }
    std::printf("theta %.2f: m01 %.6f (closed %.6f), m22 %.6f (closed %.6f), worst |dm| %.2g\n",
                theta, RecordMueller(spec, 0)[1] / RecordMueller(spec, 0)[0], m01,
                RecordMueller(spec, 0)[10] / RecordMueller(spec, 0)[0], m22, worst);
    CheckRealizable(t, "smooth dielectric");
  }
}

// The same surface seen from another azimuth: the matrix is a property of the planes of
// incidence, so it must not change with phi (the frames turn with the plane).
TEST(MuellerTraceTest, FramesTurnWithTheAzimuth) {
  const proto::Material m = BlackDielectric(1.5);
  const proto::CaptureTree a = Trace(m, Plan(40, 16, true), 40, 0);
  const proto::CaptureTree c = Trace(m, Plan(40, 16, true), 40, 123);
  const Mueller ma = RecordMueller(Specular(a), 0), mc = RecordMueller(Specular(c), 0);
  for (int k = 0; k < 16; ++k) EXPECT_NEAR(ma[k], mc[k], 1e-12) << k;
}

// Rouard's recursion with complex amplitudes, in the tracer's phase convention (+2 pi sigma P):
// a film (index nf, thickness d nm) in air over a half-space of index 1 (a BLACK backing of
// index 1: the film's lower face is film-to-air).
void FilmAmplitudes(double nf, double d_nm, double theta, double sigma, Complex* rs, Complex* rp) {
  const double s0 = std::sin(theta), c0 = std::cos(theta);
  const double sf = s0 / nf, cf = std::sqrt(1 - sf * sf);
  for (int pol = 0; pol < 2; ++pol) {
    double r01, r12;
    if (pol == 0) {
      r01 = (c0 - nf * cf) / (c0 + nf * cf);
      r12 = (nf * cf - c0) / (nf * cf + c0);
    } else {
      r01 = (nf * c0 - cf) / (nf * c0 + cf);
      r12 = (cf - nf * c0) / (cf + nf * c0);
    }
    const Complex e2 = std::polar(1.0, 2.0 * 2.0 * kPi * sigma * nf * d_nm * cf);
    const Complex r = (r01 + r12 * e2) / (1.0 + r01 * r12 * e2);
    (pol == 0 ? *rs : *rp) = r;
  }
}

TEST(MuellerTraceTest, ThinFilmMatchesTheCoherentStackPerBin) {
  const double nf = 2.3, ot = 310.5, theta = 45.0;
  proto::Material m;
  proto::Layer* l = m.add_layers();
  l->set_index(nf);
  l->set_optical_thickness_nm(ot);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(1.0);
  const proto::SamplingPlan plan = Plan(theta, 16, true);
  const proto::CaptureTree t = Trace(m, plan, theta);
  const proto::CellRecord& spec = Specular(t);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  double worst = 0, worst_no_retardance = 0;
  for (size_t b = 0; b < bins.size(); ++b) {
    // Bin averages in wavenumber (DESIGN.md), composite Simpson.
    const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
    const int steps = 2000;
    double Rs = 0, Rp = 0, mod = 0, wsum = 0;
    Complex cross = 0;
    for (int k = 0; k <= steps; ++k) {
      const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
      Complex rs, rp;
      FilmAmplitudes(nf, ot / nf, Radians(theta), lo + (hi - lo) * k / steps, &rs, &rp);
      Rs += w * std::norm(rs);
      Rp += w * std::norm(rp);
      cross += w * rs * std::conj(rp);
      mod += w * std::abs(rs) * std::abs(rp);
      wsum += w;
    }
    Rs /= wsum, Rp /= wsum, cross /= wsum, mod /= wsum;
    const double m01 = (Rs - Rp) / (Rs + Rp), m22 = 2 * cross.real() / (Rs + Rp),
                 m23 = 2 * cross.imag() / (Rs + Rp);
    const Mueller mm = RecordMueller(spec, int(b));
    EXPECT_NEAR(mm[0], 0.5 * (Rs + Rp), 1e-6) << b;
    const double got01 = mm[1] / mm[0], got22 = mm[10] / mm[0], got23 = mm[11] / mm[0];
    EXPECT_NEAR(got01, m01, 1e-3) << "bin " << b;
    EXPECT_NEAR(got22, m22, 1e-3) << "bin " << b;
    EXPECT_NEAR(got23, m23, 1e-3) << "bin " << b;
    EXPECT_NEAR(mm[14] / mm[0], -m23, 1e-3) << "bin " << b;  // M32 = -M23
    worst = std::max({worst, std::abs(got01 - m01), std::abs(got22 - m22), std::abs(got23 - m23)});
    // Without the retardance (r_s conj(r_p) taken as |r_s| |r_p| with the sign of its real part):
    // what a tracer that added s and p in power, or dropped their relative phase, would store.
    const double no22 = 2 * mod * (cross.real() < 0 ? -1 : 1) / (Rs + Rp);
    worst_no_retardance =
        std::max({worst_no_retardance, std::abs(got22 - no22), std::abs(got23 - 0.0)});
    if (b % 5 == 0) {
      std::printf("bin %.0f nm: m01 %.5f/%.5f m22 %.5f/%.5f m23 %.5f/%.5f (traced/closed)\n",
                  bins[b].center_nm, got01, m01, got22, m22, got23, m23);
    }
  }
  std::printf("thin film 45 deg: worst |dm| %.2g; against the matrix without retardance %.3g\n",
              worst, worst_no_retardance);
  // The retardance matters: the stored matrix misses the no-retardance one by far more than the
  // tolerance above, so a tracer that lost the phase between s and p fails this test.
  EXPECT_GT(worst_no_retardance, 0.1);
  CheckRealizable(t, "thin film");
}

TEST(MuellerTraceTest, LambertianBackingIsAPureDepolarizer) {
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m.mutable_backing()->mutable_reflectance()->add_wavelength_nm(500);
  m.mutable_backing()->mutable_reflectance()->add_value(0.8);
  const proto::CaptureTree t = Trace(m, Plan(35, 20000, true), 35);
  int checked = 0;
  double worst = 0;
  for (const proto::CellRecord& r : t.records()) {
    for (int b = 0; b < t.wavelength_nm_size(); ++b) {
      for (int k = 1; k < 16; ++k) {
        const double v = r.mueller(16 * b + k), se = std::sqrt(r.mueller_variance(16 * b + k));
        // 3 standard errors, or rounding (1e-12 of M00) where the elements' noise is rounding.
        EXPECT_LE(std::abs(v), std::max(3 * se, 1e-12 * r.ratio(b)))
            << "record " << r.key() << " bin " << b << " element " << k;
        worst = std::max(worst, std::abs(v) / r.ratio(b));
        ++checked;
      }
    }
  }
  std::printf("Lambertian: %d off-diagonal elements, worst |m_ij| %.3g of M00\n", checked, worst);
  CheckRealizable(t, "Lambertian");
}

TEST(MuellerTraceTest, PlainPlanRecordsAreUnchangedByTheOption) {
  // The same records, bit for bit, with and without polarimetric (the power path is untouched),
  // and no Mueller fields without it.
  proto::Material m;
  m.mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m.mutable_backing()->mutable_reflectance()->add_wavelength_nm(500);
  m.mutable_backing()->mutable_reflectance()->add_value(0.5);
  proto::Layer* l = m.add_layers();
  l->set_index(1.5);
  l->set_thickness_um(10);
  l->mutable_top()->mutable_gaussian()->set_rms_height_um(0.5);
  l->mutable_top()->mutable_gaussian()->set_correlation_length_um(5);
  m.set_tile_width_um(100);
  const proto::CaptureTree plain = Trace(m, Plan(30, 3000, false), 30);
  const proto::CaptureTree polar = Trace(m, Plan(30, 3000, true), 30);
  ASSERT_EQ(plain.records_size(), polar.records_size());
  for (int j = 0; j < plain.records_size(); ++j) {
    proto::CellRecord a = plain.records(j), c = polar.records(j);
    EXPECT_EQ(a.mueller_size(), 0);
    c.clear_mueller();
    c.clear_mueller_variance();
    EXPECT_EQ(a.SerializeAsString(), c.SerializeAsString()) << j;
  }
  CheckRealizable(polar, "rough coat over a Lambertian");
}

}  // namespace
}  // namespace gonio::worker
