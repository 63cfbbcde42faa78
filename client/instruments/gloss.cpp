#include "gonio/instruments/gloss.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "absl/strings/str_cat.h"
#include "colour.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/worker/optics.h"

namespace gonio::instruments {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// The radical inverse in base b of i (Halton 1960): a low-discrepancy point set, fixed, so two
// readings of one database agree to the last digit.
double RadicalInverse(int base, uint32_t i) {
  double inv = 1.0 / base, f = inv, r = 0.0;
  while (i > 0) {
    r += f * double(i % base);
    i /= base;
    f *= inv;
  }
  return r;
}

// Length of [-s/2, s/2] inside [x - w/2, x + w/2], over s: the share of a source of width s
// whose image, shifted by x, a receptor of width w collects.
double Overlap(double s, double w, double x) {
  const double lo = std::max(-0.5 * s, x - 0.5 * w), hi = std::min(0.5 * s, x + 0.5 * w);
  return hi > lo ? (hi - lo) / s : 0.0;
}

std::vector<double> LuminousWeights(const storage::BrdfQuery& q) {
  proto::SamplingPlan p;
  p.set_wavelengths(uint32_t(q.bins()));
  p.set_min_nm(q.sphere().min_nm());
  p.set_max_nm(q.sphere().max_nm());
  absl::StatusOr<std::vector<client::Xyz>> w = client::XyzWeightsD65(proto::WavelengthBins(p));
  std::vector<double> y(q.bins(), 1.0 / std::max(1, q.bins()));
  if (w.ok()) {
    for (int b = 0; b < q.bins(); ++b) y[b] = (*w)[b].y;
  }
  return y;
}

}  // namespace

const std::vector<GlossGeometry>& StandardGlossGeometries() {
  static const std::vector<GlossGeometry> kGeometries = {
      {20, 0.75, 2.5, 1.80, 3.6},
      {60, 0.75, 2.5, 4.4, 11.7},
      {85, 0.75, 2.5, 4.0, 6.0},
  };
  return kGeometries;
}

double ApertureWeight(const GlossGeometry& g, double alpha_deg, double beta_deg) {
  return Overlap(g.source_in_plane_deg, g.receptor_in_plane_deg, alpha_deg) *
         Overlap(g.source_perpendicular_deg, g.receptor_perpendicular_deg, beta_deg);
}

absl::StatusOr<std::vector<double>> ApertureReflectance(const storage::BrdfQuery& q,
                                                        const GlossGeometry& g, int samples) {
  if (!storage::FindIncident(q.sphere(), g.theta_deg, 0.0).ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("no sampled incident direction at theta ", g.theta_deg, ", phi 0"));
  }
  const double t = g.theta_deg * kDeg;
  const Vec3 in(std::sin(t), 0.0, std::cos(t));  // towards the source, phi 0
  std::vector<double> sum(q.bins(), 0.0);
  for (int i = 0; i < samples; ++i) {
    const double u0 = (i + 0.5) / samples;
    absl::StatusOr<storage::BrdfSample> s =
        q.Sample(in, u0, RadicalInverse(2, uint32_t(i)), RadicalInverse(3, uint32_t(i)));
    if (!s.ok() || !(s->pdf > 0) || s->direction.z <= 0) continue;
    const Vec3& d = s->direction;
    // Offsets from the mirror direction (-sin t, 0, cos t): beta across the plane of measurement
    // (latitude from it), alpha the in-plane polar angle's excess, positive away from the source.
    const double beta = std::asin(std::clamp(d.y, -1.0, 1.0)) / kDeg;
    const double alpha = std::atan2(-d.x, d.z) / kDeg - g.theta_deg;
    const double w = ApertureWeight(g, alpha, beta);
    if (w <= 0) continue;
    const double scale = w * d.z / s->pdf;
    for (int b = 0; b < q.bins(); ++b) sum[b] += scale * s->value[b];
  }
  for (double& v : sum) v /= samples;
  return sum;
}

double MirrorApertureReflectance(double index, const GlossGeometry& g) {
  const worker::Fresnel f = worker::FresnelCoefficients(1.0, index, std::cos(g.theta_deg * kDeg));
  const double r = 0.5 * (std::norm(f.rs) + std::norm(f.rp));  // natural light
  return r * ApertureWeight(g, 0.0, 0.0);
}

absl::StatusOr<double> Gloss(const storage::BrdfQuery& q, const GlossGeometry& g, int samples,
                             double standard_index) {
  absl::StatusOr<std::vector<double>> r = ApertureReflectance(q, g, samples);
  if (!r.ok()) return r.status();
  const std::vector<double> y = LuminousWeights(q);
  double num = 0, den = 0;
  for (int b = 0; b < q.bins(); ++b) {
    num += y[b] * (*r)[b];
    den += y[b];
  }
  return 100.0 * (num / den) / MirrorApertureReflectance(standard_index, g);
}

const HazeGeometry& E430HazeGeometry() {
  static const HazeGeometry kGeometry = {20, 1.9, 0.75, 2.5, 0.44, 3.6};
  return kGeometry;
}

absl::StatusOr<std::vector<double>> WindowReflectance(const storage::BrdfQuery& q,
                                                      const HazeGeometry& g, double offset_deg,
                                                      int n) {
  if (!storage::FindIncident(q.sphere(), g.theta_deg, 0.0).ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("no sampled incident direction at theta ", g.theta_deg, ", phi 0"));
  }
  const GlossGeometry w{g.theta_deg, g.source_in_plane_deg, g.source_perpendicular_deg,
                        g.window_in_plane_deg, g.window_perpendicular_deg};
  const double t = g.theta_deg * kDeg;
  const Vec3 in(std::sin(t), 0.0, std::cos(t));
  // The weight's support: the window widened by the source on each side.
  const double ha = 0.5 * (g.window_in_plane_deg + g.source_in_plane_deg);
  const double hb = 0.5 * (g.window_perpendicular_deg + g.source_perpendicular_deg);
  const double da = 2 * ha / n, db = 2 * hb / n;
  std::vector<double> sum(q.bins(), 0.0), f(q.bins());
  for (int i = 0; i < n; ++i) {
    const double alpha = -ha + (i + 0.5) * da;  // from the window's centre
    const double polar = (g.theta_deg + offset_deg + alpha) * kDeg;
    for (int j = 0; j < n; ++j) {
      const double beta = -hb + (j + 0.5) * db;
      const double weight = ApertureWeight(w, alpha, beta);
      if (weight <= 0) continue;
      const double cb = std::cos(beta * kDeg);
      // In-plane polar angle `polar` on the mirror side (phi 180), latitude beta across the
      // plane: the parametrisation ApertureReflectance inverts; its solid angle is cos(beta).
      const Vec3 d(-std::sin(polar) * cb, std::sin(beta * kDeg), std::cos(polar) * cb);
      if (d.z <= 0) continue;
      if (absl::Status s = q.Evaluate(in, d, f.data()); !s.ok()) return s;
      const double scale = weight * d.z * cb * (da * kDeg) * (db * kDeg);
      for (int b = 0; b < q.bins(); ++b) sum[b] += scale * f[b];
    }
  }
  return sum;
}

absl::StatusOr<double> Haze(const storage::BrdfQuery& q, const HazeGeometry& g,
                            double standard_index) {
  const std::vector<double> y = LuminousWeights(q);
  double num = 0, den = 0;
  for (double offset : {-g.offset_deg, g.offset_deg}) {
    absl::StatusOr<std::vector<double>> r = WindowReflectance(q, g, offset);
    if (!r.ok()) return r.status();
    for (int b = 0; b < q.bins(); ++b) num += 0.5 * y[b] * (*r)[b];
  }
  for (int b = 0; b < q.bins(); ++b) den += y[b];
  const GlossGeometry w{g.theta_deg, g.source_in_plane_deg, g.source_perpendicular_deg,
                        g.window_in_plane_deg, g.window_perpendicular_deg};
  return 100.0 * (num / den) / MirrorApertureReflectance(standard_index, w);
}

}  // namespace gonio::instruments
