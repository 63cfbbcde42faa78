// Physics: the sunglasses preset (paper Fig. 8) against its closed form (issue 10, "a closed form
// for every preset figure"): the coherent Airy reflectance of the coating on the glass, combined
// in power with the lens's two faces and the Bouguer tint of its 2 mm of glass, per polarization,
// averaged over each bin in wavenumber; R and T at 0 and 45 degrees.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>

#include "gonio/proto/plan.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

constexpr double kPi = 3.14159265358979323846;

double SpectrumAt(const proto::Spectrum& s, double nm) {
  const int n = s.value_size();
  if (nm <= s.wavelength_nm(0)) return s.value(0);
  if (nm >= s.wavelength_nm(n - 1)) return s.value(n - 1);
  int i = 1;
  while (s.wavelength_nm(i) < nm) ++i;
  const double f = (nm - s.wavelength_nm(i - 1)) / (s.wavelength_nm(i) - s.wavelength_nm(i - 1));
  return s.value(i - 1) + f * (s.value(i) - s.value(i - 1));
}

// Fresnel amplitude coefficient from n1 to n2 for one polarization, at sin(theta) * n = s0.
double Amplitude(double n1, double n2, double s0, bool p) {
  const double c1 = std::sqrt(1 - (s0 / n1) * (s0 / n1)), c2 = std::sqrt(1 - (s0 / n2) * (s0 / n2));
  return p ? (n2 * c1 - n1 * c2) / (n2 * c1 + n1 * c2) : (n1 * c1 - n2 * c2) / (n1 * c1 + n2 * c2);
}

struct RT {
  double r, t;
};

// The lens at wavenumber sigma (1/nm), one polarization: coating (index nf, optical thickness
// ot_nm) on glass (index ng, thickness d_um, intensity absorption alpha per um) in air.
RT Lens(double theta, bool p, double nf, double ot_nm, double ng, double d_um, double alpha,
        double sigma) {
  const double s0 = std::sin(theta);
  const double cf = std::sqrt(1 - (s0 / nf) * (s0 / nf)), cg = std::sqrt(1 - (s0 / ng) * (s0 / ng));
  const double r01 = Amplitude(1.0, nf, s0, p), r12 = Amplitude(nf, ng, s0, p);
  const std::complex<double> e =
      std::polar(1.0, 2 * 2 * kPi * sigma * ot_nm * cf);                 // e^{2 i delta}
  const double rf = std::norm((r01 + r12 * e) / (1.0 + r01 * r12 * e));  // lossless: same both ways
  const double tf = 1 - rf;
  const double rb = std::pow(Amplitude(ng, 1.0, s0, p), 2), tb = 1 - rb;
  const double a = std::exp(-alpha * d_um / cg);  // one pass through the tinted glass
  const double loop = 1.0 / (1.0 - rf * rb * a * a);
  return {rf + tf * tf * rb * a * a * loop, tf * tb * a * loop};
}

TEST(Sunglasses, ReflectanceAndTransmittanceAreTheAiryCoatingTimesTheBouguerTint) {
  absl::StatusOr<proto::Material> m = Preset("sunglasses");
  ASSERT_TRUE(m.ok()) << m.status();
  const double nf = m->layers(0).index(), ot = m->layers(0).optical_thickness_nm();
  const double ng = m->layers(1).index(), d = m->layers(1).thickness_um();
  for (double theta_deg : {0.0, 45.0}) {
    const proto::SamplingPlan plan = OnePlan(theta_deg, 64, 20);
    absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan);
    ASSERT_TRUE(t.ok()) << t.status();
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    double worst_r = 0, worst_t = 0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const double alpha = SpectrumAt(m->layers(1).absorption(), bins[b].center_nm);
      const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
      const int steps = 2000;
      double r = 0, tt = 0;
      for (int k = 0; k <= steps; ++k) {
        const double w = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
        const double sigma = lo + (hi - lo) * k / steps;
        for (bool p : {false, true}) {
          const RT x = Lens(theta_deg * kPi / 180, p, nf, ot, ng, d, alpha, sigma);
          r += 0.5 * w * x.r;
          tt += 0.5 * w * x.t;
        }
      }
      r /= 3.0 * steps;
      tt /= 3.0 * steps;
      const double got_r = t->energy().reflected(b), got_t = t->energy().transmitted(b);
      // The glass's faces are 6 mm of optical path apart: their cross terms are down by the
      // bin's sinc, |sinc| <= 1 / (pi dP d_sigma) ~ 5e-4, on amplitudes of ~0.2 x 0.2: errors
      // of 1.7e-5 (R) and 3.2e-6 (T) are achieved; the limits are three times those.
      EXPECT_NEAR(got_r, r, 5e-5) << theta_deg << " deg, bin " << bins[b].center_nm;
      EXPECT_NEAR(got_t, tt, 1e-5) << theta_deg << " deg, bin " << bins[b].center_nm;
      worst_r = std::max(worst_r, std::abs(got_r - r));
      worst_t = std::max(worst_t, std::abs(got_t - tt));
    }
    std::printf(
        "sunglasses at %2.0f deg: R(bin 0) %.5f T(bin 0) %.5f; max |R - closed form| "
        "%.2g, max |T - closed form| %.2g\n",
        theta_deg, t->energy().reflected(0), t->energy().transmitted(0), worst_r, worst_t);
  }
}

}  // namespace
}  // namespace gonio::paints
