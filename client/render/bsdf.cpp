#include "gonio/render/bsdf.h"

#include <algorithm>
#include <cmath>
#include <vector>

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

void Bsdf::Mueller(const Vec3&, const Vec3&, const Vec3&, const Vec3&, const double* f,
                   double* m) const {
  const int n = bins();
  std::fill(m, m + 16 * size_t(n), 0.0);
  for (int b = 0; b < n; ++b) m[16 * size_t(b)] = f[b];
}

void DatabaseBsdf::Mueller(const Vec3& wo, const Vec3& wi, const Vec3& x_o, const Vec3& x_i,
                           const double* f, double* m) const {
  const int n = bins();
  if (!query_->polarimetric()) return Bsdf::Mueller(wo, wi, x_o, x_i, f, m);
  // The query looks out from the view (reciprocity, 3.5): its light travels along -wo (clamped
  // into the sampled range, phi kept, so x_o stays nearly normal to it) and leaves along wi.
  const Vec3 in = query_->ClampIncident(wo);
  Vec3 x_in = x_o - in * Dot(x_o, in);
  x_in = Length(x_in) > 1e-9 ? Normalize(x_in) : x_o;
  thread_local std::vector<double> q;
  q.resize(16 * size_t(n));
  if (!query_->EvaluateMueller(in, wi, x_in, x_i, q.data()).ok()) {
    return Bsdf::Mueller(wo, wi, x_o, x_i, f, m);
  }
  // The light's own path is the reverse one. By reciprocity the far-field amplitude matrix of
  // the reversed path is the transpose in the same polarization vectors (Saxon 1955); in
  // right-handed frames with the same x axes that is M = Q M_query^T Q, Q = diag(1, 1, -1, 1)
  // (Schoenhofer and Kuball 1987, "Symmetry properties of the Mueller matrix"). Element 00 is
  // the power BRDF the plain renderer uses, f, exactly; the rest keep the query's M / M00.
  static constexpr double kQ[4] = {1, 1, -1, 1};
  for (int b = 0; b < n; ++b) {
    const double* mq = &q[16 * size_t(b)];
    double* mb = &m[16 * size_t(b)];
    const double scale = mq[0] > 0 ? f[b] / mq[0] : 0.0;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) mb[4 * i + j] = kQ[i] * mq[4 * j + i] * kQ[j] * scale;
    }
    mb[0] = f[b];
  }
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
