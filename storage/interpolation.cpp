#include "interpolation.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace gonio::storage::internal {
namespace {

constexpr double kSnapDeg = 1e-9;

// Sorted distinct values (exact comparison: sampled angles come from one plan).
std::vector<double> Distinct(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// Index k and fraction t with x = (1 - t) v[k] + t v[k + 1]; t == 0 when x is v[k] within
// kSnapDeg. x must lie in [v.front(), v.back()] (within kSnapDeg).
void Locate(const std::vector<double>& v, double* x, int* k, double* t) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (std::abs(*x - v[i]) <= kSnapDeg) {
      *x = v[i];
      *k = int(i);
      *t = 0;
      return;
    }
  }
  size_t i = std::upper_bound(v.begin(), v.end(), *x) - v.begin();
  i = std::clamp<size_t>(i, 1, v.size() - 1);
  *k = int(i - 1);
  *t = (*x - v[i - 1]) / (v[i] - v[i - 1]);
}

std::string Range(const std::vector<double>& v) {
  return absl::StrCat("[", v.front(), ", ", v.back(), "]");
}

Rotation AboutZ(double angle_deg) {
  const double c = std::cos(Radians(angle_deg)), s = std::sin(Radians(angle_deg));
  Rotation r;
  r.r0 = {c, -s, 0};
  r.r1 = {s, c, 0};
  return r;
}

}  // namespace

absl::StatusOr<Bracket> BracketIncident(const proto::BrdfSphere& sphere, double theta_deg,
                                        double phi_deg, bool transforms) {
  if (!std::isfinite(theta_deg) || !std::isfinite(phi_deg)) {
    return absl::InvalidArgumentError(
        absl::StrCat("incident: (", theta_deg, ", ", phi_deg, ") is not a direction"));
  }
  if (sphere.incident_size() == 0) {
    return absl::FailedPreconditionError("sphere.incident: no sampled incident directions");
  }
  std::vector<double> all_theta, all_phi;
  for (const proto::IncidentSample& s : sphere.incident()) {
    all_theta.push_back(s.incident().theta_deg());
    all_phi.push_back(s.incident().phi_deg());
  }
  const std::vector<double> thetas = Distinct(all_theta), phis = Distinct(all_phi);
  std::vector<int> grid(thetas.size() * phis.size(), -1);
  for (int i = sphere.incident_size() - 1; i >= 0; --i) {  // the first of duplicates wins
    const size_t a = std::lower_bound(thetas.begin(), thetas.end(), all_theta[i]) - thetas.begin();
    const size_t b = std::lower_bound(phis.begin(), phis.end(), all_phi[i]) - phis.begin();
    grid[a * phis.size() + b] = i;
  }
  for (size_t a = 0; a < thetas.size(); ++a) {
    for (size_t b = 0; b < phis.size(); ++b) {
      if (grid[a * phis.size() + b] < 0) {
        return absl::FailedPreconditionError(absl::StrCat(
            "sphere.incident: the sampled directions are not a theta x phi grid; (", thetas[a],
            ", ", phis[b], ") is missing"));
      }
    }
  }
  const bool isotropic = phis.size() == 1;
  const std::string phi_range = isotropic ? "any (isotropic: one azimuth sampled)"
                                          : absl::StrCat(Range(phis), " modulo 360");
  if (theta_deg < thetas.front() - kSnapDeg || theta_deg > thetas.back() + kSnapDeg) {
    return absl::OutOfRangeError(absl::StrCat(
        "incident theta ", theta_deg, " is outside the sampled range: theta ", Range(thetas),
        " degrees, phi ", phi_range));
  }
  Bracket q;
  q.theta_deg = std::clamp(theta_deg, thetas.front(), thetas.back());
  int ti;
  double tt;
  Locate(thetas, &q.theta_deg, &ti, &tt);

  int pi = 0;
  double pt = 0;
  q.phi_deg = phi_deg;
  if (!isotropic) {
    if (q.theta_deg == 0) {
      q.phi_deg = phis.front();  // no azimuth at normal incidence
    } else {
      double r = std::fmod(phi_deg - phis.front(), 360.0);
      if (r < 0) r += 360.0;
      if (360.0 - r <= kSnapDeg) r = 0;
      double p = phis.front() + r;
      if (p > phis.back() + kSnapDeg) {
        return absl::OutOfRangeError(absl::StrCat(
            "incident phi ", phi_deg, " is outside the sampled range: phi ", phi_range,
            " degrees (theta ", Range(thetas), ")"));
      }
      q.phi_deg = std::min(p, phis.back());
    }
    Locate(phis, &q.phi_deg, &pi, &pt);
  }
  const int ncols = int(phis.size());
  auto add = [&](int a, int b, double w) {
    if (!(w > 0)) return;
    q.incident[q.count] = grid[size_t(a) * ncols + b];
    q.weight[q.count] = w;
    ++q.count;
  };
  add(ti, pi, (1 - tt) * (1 - pt));
  if (pt > 0) add(ti, pi + 1, (1 - tt) * pt);
  if (tt > 0) add(ti + 1, pi, tt * (1 - pt));
  if (tt > 0 && pt > 0) add(ti + 1, pi + 1, tt * pt);

  bool needs_tt = false;
  for (int k = 0; k < q.count; ++k) {
    const proto::IncidentSample& s = sphere.incident(q.incident[k]);
    q.surface[k] = isotropic ? AboutZ(s.incident().phi_deg() - q.phi_deg) : Rotation();
    if (s.frame() != proto::CELL_FRAME_SPECULAR) continue;
    for (const proto::CellRecord& r : s.records()) needs_tt |= r.transmitted();
  }
  q.specular[0] = ReflectionTransform(q.theta_deg, q.phi_deg);
  if (needs_tt && transforms) {
    if (!(sphere.ambient_index() > 0 && sphere.backing_index() > 0)) {
      return absl::FailedPreconditionError(
          "sphere.ambient_index: unknown, and Tt of transmitted records needs it (merge with "
          "the material, or read the sphere from its database)");
    }
    q.specular[1] = TransmissionTransform(q.theta_deg, q.phi_deg, sphere.ambient_index(),
                                          sphere.backing_index());
  }
  return q;
}

SphericalPolygon SurfaceCell(CellKey key, const Rotation& rot, bool transmitted) {
  const Triangle t = CellTriangle(key);
  const Triangle s{rot.ApplyInverse(t.a), rot.ApplyInverse(t.b), rot.ApplyInverse(t.c)};
  return ClipToHemisphere(s, !transmitted);
}

RecordIndex::RecordIndex(const proto::IncidentSample& sample, bool transmitted) {
  for (const proto::CellRecord& r : sample.records()) {
    if (r.transmitted() != transmitted) continue;
    by_key_.emplace_back(r.key(), &r);
    deepest_ = std::max(deepest_, std::min(KeyLevel(r.key()), kMaxLevel));
  }
  std::sort(by_key_.begin(), by_key_.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
}

const proto::CellRecord* RecordIndex::Find(const Vec3& v) const {
  if (deepest_ < 0) return nullptr;
  // The cell holding v at every level down to the deepest record, from one descent; records of
  // one flag do not overlap (checked by the merge), so at most one matches.
  for (CellKey k = LocateCell(v, deepest_);; k = ParentKey(k)) {
    auto it = std::lower_bound(by_key_.begin(), by_key_.end(), k,
                               [](const auto& e, CellKey key) { return e.first < key; });
    if (it != by_key_.end() && it->first == k) return it->second;
    if (KeyLevel(k) == 0) return nullptr;
  }
}

}  // namespace gonio::storage::internal
