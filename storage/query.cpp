#include "gonio/storage/query.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "interpolation.h"

namespace gonio::storage {

// First implementation: every call re-brackets the query through EvaluateBrdf / IncidentBrdf,
// which is correct but costs a rebuild per call. The per-database index replaces it (issue 7).

proto::Direction AnglesOf(const Vec3& d) {
  proto::Direction a;
  const double r = Length(d);
  a.set_theta_deg(Degrees(std::acos(std::clamp(d.z / r, -1.0, 1.0))));
  double phi = (d.x == 0 && d.y == 0) ? 0.0 : Degrees(std::atan2(d.y, d.x));
  if (phi < 0) phi += 360.0;
  if (phi >= 360.0) phi -= 360.0;
  a.set_phi_deg(phi);
  return a;
}

absl::StatusOr<std::shared_ptr<const BrdfQuery>> BrdfQuery::Create(proto::BrdfSphere sphere) {
  if (sphere.incident_size() == 0) {
    return absl::FailedPreconditionError("BRDF sphere has no incident directions");
  }
  // Validates the grid (and Tt's indices) once, at the first sampled direction.
  const proto::Direction& first = sphere.incident(0).incident();
  absl::StatusOr<internal::Bracket> b =
      internal::BracketIncident(sphere, first.theta_deg(), first.phi_deg());
  if (!b.ok()) return b.status();
  std::shared_ptr<BrdfQuery> q(new BrdfQuery);
  q->min_theta_deg_ = 180, q->max_theta_deg_ = -1;
  for (const proto::IncidentSample& s : sphere.incident()) {
    q->min_theta_deg_ = std::min(q->min_theta_deg_, s.incident().theta_deg());
    q->max_theta_deg_ = std::max(q->max_theta_deg_, s.incident().theta_deg());
  }
  q->wavelength_nm_.assign(sphere.wavelength_nm().begin(), sphere.wavelength_nm().end());
  q->sphere_ = std::move(sphere);
  return std::shared_ptr<const BrdfQuery>(std::move(q));
}

absl::Status BrdfQuery::CheckIncident(const Vec3& in) const {
  const proto::Direction a = AnglesOf(in);
  if (!(in.z > 0) || a.theta_deg() < min_theta_deg_ - 1e-9 || a.theta_deg() > max_theta_deg_ + 1e-9) {
    return absl::OutOfRangeError(absl::StrCat("incident theta ", a.theta_deg(),
                                              " is outside the sampled range [", min_theta_deg_,
                                              ", ", max_theta_deg_, "] degrees"));
  }
  return internal::BracketIncident(sphere_, a.theta_deg(), a.phi_deg(), false).status();
}

Vec3 BrdfQuery::ClampIncident(const Vec3& in) const {
  proto::Direction a = AnglesOf(in);
  const double t = std::clamp(a.theta_deg(), min_theta_deg_, max_theta_deg_);
  return DirectionFromAngles(t, a.phi_deg());
}

absl::Status BrdfQuery::Evaluate(const Vec3& in, const Vec3& out, double* value) const {
  absl::StatusOr<std::vector<double>> f = EvaluateBrdf(sphere_, AnglesOf(in), out);
  if (!f.ok()) return f.status();
  std::copy(f->begin(), f->end(), value);
  return absl::OkStatus();
}

absl::StatusOr<double> BrdfQuery::Pdf(const Vec3& in, const Vec3& out) const {
  absl::StatusOr<IncidentBrdf> f = IncidentBrdf::Create(sphere_, AnglesOf(in));
  if (!f.ok()) return f.status();
  return f->Pdf(out);
}

absl::StatusOr<BrdfSample> BrdfQuery::Sample(const Vec3& in, double u0, double u1,
                                             double u2) const {
  absl::StatusOr<IncidentBrdf> f = IncidentBrdf::Create(sphere_, AnglesOf(in));
  if (!f.ok()) return f.status();
  std::optional<BrdfSample> s = f->Sample(u0, u1, u2);
  if (!s) return absl::NotFoundError("no light to sample for this incident direction");
  return *std::move(s);
}

absl::StatusOr<Albedo> BrdfQuery::AlbedoAt(const Vec3& in) const {
  const proto::Direction a = AnglesOf(in);
  return ComputeAlbedo(sphere_, a.theta_deg(), a.phi_deg());
}

}  // namespace gonio::storage
