#include "gonio/render/bsdf.h"

#include <algorithm>
#include <cmath>

namespace gonio::render {

DatabaseBsdf::DatabaseBsdf(std::shared_ptr<const storage::BrdfQuery> query)
    : query_(std::move(query)) {
  for (const proto::IncidentSample& inc : query_->sphere().incident()) {
    for (const proto::CellRecord& r : inc.records()) transmits_ |= r.transmitted();
  }
}

void DatabaseBsdf::Evaluate(const Vec3& wo, const Vec3& wi, double* f) const {
  // Reciprocity (3.5): the view is the incident direction of the captured sphere.
  if (!query_->Evaluate(query_->ClampIncident(wo), wi, f).ok()) {
    std::fill(f, f + bins(), 0.0);
  }
}

double DatabaseBsdf::Pdf(const Vec3& wo, const Vec3& wi) const {
  absl::StatusOr<double> p = query_->Pdf(query_->ClampIncident(wo), wi);
  return p.ok() ? *p : 0.0;
}

std::optional<BsdfSample> DatabaseBsdf::Sample(const Vec3& wo, double u0, double u1, double u2,
                                               double* f) const {
  absl::StatusOr<storage::BrdfSample> s = query_->Sample(query_->ClampIncident(wo), u0, u1, u2);
  if (!s.ok() || !(s->pdf > 0)) return std::nullopt;
  std::copy(s->value.begin(), s->value.end(), f);
  return BsdfSample{s->direction, s->pdf};
}

void LambertianBsdf::Evaluate(const Vec3& wo, const Vec3& wi, double* f) const {
  const bool same = wo.z > 0 && wi.z > 0;
  for (size_t b = 0; b < rho_.size(); ++b) f[b] = same ? rho_[b] / kPi : 0.0;
}

double LambertianBsdf::Pdf(const Vec3& wo, const Vec3& wi) const {
  return (wo.z > 0 && wi.z > 0) ? wi.z / kPi : 0.0;
}

std::optional<BsdfSample> LambertianBsdf::Sample(const Vec3& wo, double u0, double u1, double,
                                                 double* f) const {
  // Cosine-weighted hemisphere (Malley's method).
  const double r = std::sqrt(u0), phi = 2 * kPi * u1;
  const Vec3 wi(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - u0)));
  if (!(wi.z > 0) || !(wo.z > 0)) return std::nullopt;
  Evaluate(wo, wi, f);
  return BsdfSample{wi, wi.z / kPi};
}

}  // namespace gonio::render
