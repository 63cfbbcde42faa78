// Issue 28 item 3: the tracer with complex, per-bin indices against closed forms -- a smooth metal
// against complex Fresnel, an absorbing gold film and a dispersive rutile film on glass against
// the bin-averaged transfer-matrix result (Rouard's recursion, tests/common/thin_stack.h, a route
// independent of the tracer's characteristic matrices), and the shipped metals' reflectances.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/worker/tracer.h"
#include "thin_stack.h"

namespace gonio::worker {
namespace {

using ::testing::HasSubstr;
using C = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

proto::Material Parse(const std::string& text) {
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(text, "test");
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : proto::Material();
}

proto::SamplingPlan Plan(double theta, double min_nm = 380, double max_nm = 780, int bins = 20) {
  proto::SamplingPlan p;
  p.add_theta_deg(theta);
  p.set_rays(64);  // every ray of a flat sample is alike: a few suffice
  p.set_min_nm(min_nm);
  p.set_max_nm(max_nm);
  p.set_wavelengths(bins);
  return proto::WithDefaults(p);
}

proto::CaptureTree Trace(const proto::Material& m, const proto::SamplingPlan& plan, double theta) {
  proto::Direction in;
  in.set_theta_deg(theta);
  TraceOptions opts;
  opts.threads = 2;
  absl::StatusOr<proto::CaptureTree> tree = TraceTask(m, plan, 0, in, opts);
  EXPECT_TRUE(tree.ok()) << tree.status();
  return tree.ok() ? *tree : proto::CaptureTree();
}

// Reflectance of natural light from air onto a smooth half-space N = n - i k (Born and Wolf
// 13.2, eqs. 13.2(4)-(5) with complex N): cos_t = sqrt(1 - sin^2 / N^2).
double MetalReflectance(C n, double theta) {
  const double ci = std::cos(theta), si = std::sin(theta);
  const C ct = std::sqrt(1.0 - si * si / (n * n));
  const C rs = (ci - n * ct) / (ci + n * ct);
  const C rp = (n * ci - ct) / (n * ci + ct);
  return 0.5 * (std::norm(rs) + std::norm(rp));
}

TEST(PerBinOptics, SmoothMetalReflectsAsComplexFresnel) {
  // An aluminium-like n, k at every wavelength (a one-row table).
  for (const char* kind : {"BLACK", "TRANSPARENT"}) {
    const proto::Material m =
        Parse(std::string("backing { kind: ") + kind +
              " refractive_index { table { wavelength_nm: 550 n: 0.96 k: 6.69 } } }");
    for (double theta : {0.0, 60.0}) {
      const proto::CaptureTree t = Trace(m, Plan(theta), theta);
      const double expected = MetalReflectance(C(0.96, -6.69), theta * kPi / 180.0);
      double worst = 0.0;
      for (int b = 0; b < t.energy().reflected_size(); ++b) {
        worst = std::max(worst, std::abs(t.energy().reflected(b) - expected));
        // Issue 28 asks 1e-4; the closed form is met to rounding.
        EXPECT_NEAR(t.energy().reflected(b), expected, 1e-12) << kind << " bin " << b;
        EXPECT_EQ(t.energy().transmitted(b), 0.0) << kind;  // opaque
        EXPECT_NEAR(t.energy().absorbed(b), 1.0 - expected, 1e-12) << kind;
      }
      std::printf("%s theta %g: R %.6f (complex Fresnel %.6f), worst |diff| %.2e\n", kind, theta,
                  t.energy().reflected(0), expected, worst);
    }
  }
}

// n, k linear between rows at the bin's centre (NkTable's rule), for the closed form.
C TableAt(const std::vector<std::array<double, 3>>& rows, double nm) {
  for (size_t i = 0; i + 1 < rows.size(); ++i) {
    if (nm <= rows[i + 1][0]) {
      const double u = (nm - rows[i][0]) / (rows[i + 1][0] - rows[i][0]);
      return {rows[i][1] + u * (rows[i + 1][1] - rows[i][1]),
              rows[i][2] + u * (rows[i + 1][2] - rows[i][2])};
    }
  }
  return {rows.back()[1], rows.back()[2]};
}

// R and T per bin of `films` (index per bin) on glass against Rouard's recursion averaged over
// the bin in wavenumber, the films' N held at the bin centre's value.
void ExpectFilmOnGlass(const proto::Material& m, double thickness_nm,
                       const std::function<C(double nm)>& index, double tolerance,
                       const char* what) {
  for (double theta : {0.0, 45.0}) {
    const proto::SamplingPlan plan = Plan(theta);
    const proto::CaptureTree t = Trace(m, plan, theta);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    double worst = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const C n = index(bins[b].center_nm);  // n - i k
      const std::vector<testing::Film> films = {{n.real(), thickness_nm, -n.imag()}};
      const double lo = 1.0 / bins[b].hi_nm, hi = 1.0 / bins[b].lo_nm;
      const double r = testing::SimpsonMean(lo, hi, 200, [&](double s) {
        return testing::ThinStackRT(1.0, 1.5, theta * kPi / 180.0, films, s).R();
      });
      const double tt = testing::SimpsonMean(lo, hi, 200, [&](double s) {
        return testing::ThinStackRT(1.0, 1.5, theta * kPi / 180.0, films, s).T();
      });
      EXPECT_NEAR(t.energy().reflected(b), r, tolerance)
          << what << " theta " << theta << " bin " << b;
      EXPECT_NEAR(t.energy().transmitted(b), tt, tolerance) << what << " theta " << theta;
      worst = std::max(
          {worst, std::abs(t.energy().reflected(b) - r), std::abs(t.energy().transmitted(b) - tt)});
      if (b == 0 || b == 10) {
        std::printf("%s theta %g bin %zu: R %.6f (closed %.6f) T %.6f (closed %.6f)\n", what, theta,
                    b, t.energy().reflected(b), r, t.energy().transmitted(b), tt);
      }
    }
    std::printf("%s theta %g: worst |diff| over R and T, 20 bins: %.2e\n", what, theta, worst);
  }
}

TEST(PerBinOptics, GoldFilmOnGlassIsTheBinAveragedTransferMatrix) {
  // Johnson and Christy's gold, four rows spanning the spectrum.
  const std::vector<std::array<double, 3>> rows = {
      {380, 1.46, 1.93}, {500, 0.97, 1.87}, {620, 0.21, 3.27}, {780, 0.15, 4.80}};
  const proto::Material m = Parse(
      "layers { thickness_um: 0.04 refractive_index { table { wavelength_nm: [380, 500, 620, 780] "
      "n: [1.46, 0.97, 0.21, 0.15] k: [1.93, 1.87, 3.27, 4.80] } } }\n"
      "backing { kind: TRANSPARENT index: 1.5 }");
  // Issue 28 asks 1e-3; the stack's bin averages settle within 1e-6 (kStackTolerance).
  ExpectFilmOnGlass(
      m, 40.0, [&](double nm) { return std::conj(TableAt(rows, nm)); }, 1e-6, "gold 40 nm");
}

TEST(PerBinOptics, DispersiveRutileFilmOnGlassIsTheTransferMatrixPerBin) {
  // DeVore's rutile: n from 2.9 to 2.5 across the spectrum, one direction outside the film.
  const proto::Material m = Parse(
      "layers { thickness_um: 0.1 refractive_index { library: \"TiO2-rutile\" } }\n"
      "backing { kind: TRANSPARENT index: 1.5 }");
  ExpectFilmOnGlass(
      m, 100.0,
      [](double nm) {
        const double l2 = nm * nm * 1e-6;
        return C(std::sqrt(5.913 + 0.2441 / (l2 - 0.0803)), 0.0);
      },
      1e-6, "rutile 100 nm");  // issue 28 asks 1e-4; kStackTolerance is 1e-6
}

// A clear film on a metal: its interference depends on the phase the metal gives on reflection,
// which the stack's complex exit admittance carries (Rouard with a complex exit to compare).
TEST(PerBinOptics, AFilmOnAMetalInterferesWithTheMetalsReflectionPhase) {
  const proto::Material m = Parse(
      "layers { index: 1.5 thickness_um: 0.1 }\n"
      "backing { kind: BLACK refractive_index { table { wavelength_nm: 550 n: 0.96 k: 6.69 } } }");
  for (double theta : {0.0, 45.0}) {
    const proto::SamplingPlan plan = Plan(theta);
    const proto::CaptureTree t = Trace(m, plan, theta);
    const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
    double worst = 0.0, lo_r = 1.0, hi_r = 0.0;
    for (size_t b = 0; b < bins.size(); ++b) {
      const std::vector<testing::Film> films = {{1.5, 100.0, 0.0}};
      const double r =
          testing::SimpsonMean(1.0 / bins[b].hi_nm, 1.0 / bins[b].lo_nm, 200, [&](double s) {
            return testing::ThinStackRT(1.0, 0.96, theta * kPi / 180.0, films, s, 6.69).R();
          });
      EXPECT_NEAR(t.energy().reflected(int(b)), r, 1e-6) << "theta " << theta << " bin " << b;
      worst = std::max(worst, std::abs(t.energy().reflected(int(b)) - r));
      lo_r = std::min(lo_r, r);
      hi_r = std::max(hi_r, r);
    }
    std::printf(
        "100 nm n 1.5 on metal, theta %g: R %.4f to %.4f across the bins, worst |diff| "
        "%.1e\n",
        theta, lo_r, hi_r, worst);
    EXPECT_GT(hi_r - lo_r, 0.01);  // the interference shows (a bare metal would be flat)
  }
}

TEST(PerBinOptics, ShippedMetalsReflectAsPublished) {
  // One 20 nm bin centred on the wavelength.
  auto r0 = [](const char* name, double nm) {
    const proto::Material m = Parse(
        std::string("backing { kind: BLACK refractive_index { library: \"") + name + "\" } }");
    return Trace(m, Plan(0.0, nm - 10, nm + 10, 1), 0.0).energy().reflected(0);
  };
  const double al = r0("Al", 550), ag = r0("Ag", 550), au450 = r0("Au", 450), au650 = r0("Au", 650);
  std::printf("traced R(0): Al 550 %.4f, Ag 550 %.4f, Au 450 %.4f, Au 650 %.4f\n", al, ag, au450,
              au650);
  EXPECT_NEAR(al, 0.92, 0.015);
  EXPECT_NEAR(ag, 0.975, 0.02);
  EXPECT_LT(au450, 0.45);
  EXPECT_GT(au650, 0.90);
}

}  // namespace
}  // namespace gonio::worker
