#include "gonio/storage/interpolation_error.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "gonio/storage/capture_error.h"

namespace gonio::storage {
namespace {

double BinMean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / double(v.size());
}

// Theta_o signed along the plane of incidence: > 0 on the mirror side (phi_in + 180).
proto::Direction InPlane(const proto::Direction& in, double signed_theta) {
  proto::Direction d;
  d.set_theta_deg(std::abs(signed_theta));
  d.set_phi_deg(std::fmod(in.phi_deg() + (signed_theta >= 0 ? 180.0 : 0.0), 360.0));
  return d;
}

}  // namespace

absl::StatusOr<InterpolationError> MeasureInterpolationError(const BrdfQuery& interpolated,
                                                             const BrdfQuery& traced,
                                                             const proto::Direction& in) {
  const int bins = traced.bins();
  if (interpolated.bins() != bins) {
    return absl::FailedPreconditionError(
        absl::StrCat("interpolated query has ", interpolated.bins(), " bins, the trace ", bins));
  }
  InterpolationError err;
  // Hemisphere integrals: AlbedoAt is the integral of what Evaluate returns (query.h).
  absl::StatusOr<Albedo> ai = interpolated.AlbedoAt(in);
  if (!ai.ok()) return ai.status();
  absl::StatusOr<Albedo> at = traced.AlbedoAt(in);
  if (!at.ok()) return at.status();
  std::vector<double> total(size_t(bins), 0.0);
  double brightest = 0;
  for (int b = 0; b < bins; ++b) {
    total[size_t(b)] = at->reflectance[size_t(b)] + at->transmittance[size_t(b)];
    brightest = std::max(brightest, total[size_t(b)]);
  }
  for (int b = 0; b < bins; ++b) {
    const double t = total[size_t(b)];
    if (t <= 0 || t < kErrorBinShare * brightest) continue;
    const double i = ai->reflectance[size_t(b)] + ai->transmittance[size_t(b)];
    err.albedo = std::max(err.albedo, std::abs(i - t) / t);
  }

  // The traced lobe's peak in the plane of incidence, on a half-degree scan of theta_o. The lobe
  // is f cos theta_o, the flux per solid angle (eq. 8's ratios over d omega): f alone of a
  // dielectric grows towards the horizon, where it says little about the lobe.
  std::vector<double> f(static_cast<size_t>(bins));
  auto value = [&](const BrdfQuery& q, const proto::Direction& out) -> absl::StatusOr<double> {
    const Vec3 o = DirectionFromAngles(out.theta_deg(), out.phi_deg());
    if (absl::Status s = q.Evaluate(in, o, f.data()); !s.ok()) return s;
    return BinMean(f) * std::abs(o.z);
  };
  // A lobe point's value is f cos theta_o averaged over a 6-degree window about it (5 x 5
  // directions 1.5 degrees apart along theta_o and across it), as an instrument's aperture
  // takes it: a few cells, so a record's Monte Carlo noise counts a few times less than at a
  // point, while a lobe 20 or more degrees wide is not blurred.
  auto window = [&](const BrdfQuery& q, const proto::Direction& c) -> absl::StatusOr<double> {
    double sum = 0;
    int n = 0;
    const double across = 1.0 / std::max(0.1, std::sin(c.theta_deg() * M_PI / 180.0));
    for (int i = -2; i <= 2; ++i) {
      for (int j = -2; j <= 2; ++j) {
        proto::Direction d;
        d.set_theta_deg(std::clamp(c.theta_deg() + 1.5 * i, 0.0, 89.5));
        d.set_phi_deg(c.phi_deg() + 1.5 * j * across);
        absl::StatusOr<double> v = value(q, d);
        if (!v.ok()) return v.status();
        sum += *v;
        ++n;
      }
    }
    return sum / n;
  };
  double peak = 0, peak_theta = 0;
  for (int k = -178; k <= 178; ++k) {
    absl::StatusOr<double> v = value(traced, InPlane(in, 0.5 * k));
    if (!v.ok()) return v.status();
    if (*v > peak) peak = *v, peak_theta = 0.5 * k;
  }
  if (!(peak > 0)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the trace at theta ", in.theta_deg(), " reflects nothing in its plane"));
  }
  std::vector<proto::Direction> outs;
  for (double d : {0.0, -10.0, -5.0, 5.0, 10.0}) {
    const double s = peak_theta + d;
    if (std::abs(s) <= 89.0) outs.push_back(InPlane(in, s));
  }
  proto::Direction turned = InPlane(in, peak_theta);
  turned.set_phi_deg(std::fmod(turned.phi_deg() + 10.0, 360.0));
  outs.push_back(turned);
  double sum2 = 0;
  for (const proto::Direction& out : outs) {
    LobePoint p;
    p.out = out;
    absl::StatusOr<double> t = window(traced, out);
    if (!t.ok()) return t.status();
    if (*t < kLobeShare * peak) continue;
    absl::StatusOr<double> i = window(interpolated, out);
    if (!i.ok()) return i.status();
    p.traced = *t;
    p.interpolated = *i;
    sum2 += p.relative() * p.relative();
    err.points.push_back(p);
  }
  err.lobe = err.points.empty() ? 0.0 : std::sqrt(sum2 / double(err.points.size()));
  return err;
}

}  // namespace gonio::storage
