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
// kSnapDeg (x is then set to v[k]). x must lie in [v.front(), v.back()] (within kSnapDeg).
void LocateIn(const std::vector<double>& v, double* x, int* k, double* t) {
  size_t i = std::upper_bound(v.begin(), v.end(), *x) - v.begin();
  // The nearest sampled values are v[i - 1] and v[i].
  for (size_t j : {i > 0 ? i - 1 : i, i}) {
    if (j < v.size() && std::abs(*x - v[j]) <= kSnapDeg) {
      *x = v[j];
      *k = int(j);
      *t = 0;
      return;
    }
  }
  i = std::clamp<size_t>(i, 1, v.size() - 1);
  *k = int(i - 1);
  *t = std::clamp((*x - v[i - 1]) / (v[i] - v[i - 1]), 0.0, 1.0);
}

std::string Range(const std::vector<double>& v) {
  return absl::StrCat("[", v.front(), ", ", v.back(), "]");
}

}  // namespace

Rotation AboutZ(double angle_deg) {
  const double c = std::cos(Radians(angle_deg)), s = std::sin(Radians(angle_deg));
  Rotation r;
  r.r0 = {c, -s, 0};
  r.r1 = {s, c, 0};
  return r;
}

Rotation Transpose(const Rotation& r) {
  Rotation t;
  t.r0 = {r.r0.x, r.r1.x, r.r2.x};
  t.r1 = {r.r0.y, r.r1.y, r.r2.y};
  t.r2 = {r.r0.z, r.r1.z, r.r2.z};
  return t;
}

Rotation Compose(const Rotation& a, const Rotation& b) {
  // Row i of a * b is sum_j a[i][j] b.row_j.
  auto row = [&](const Vec3& ai) { return b.r0 * ai.x + b.r1 * ai.y + b.r2 * ai.z; };
  Rotation m;
  m.r0 = row(a.r0);
  m.r1 = row(a.r1);
  m.r2 = row(a.r2);
  return m;
}

absl::StatusOr<IncidentGrid> IncidentGrid::Create(const proto::BrdfSphere& sphere) {
  if (sphere.incident_size() == 0) {
    return absl::FailedPreconditionError("sphere.incident: no sampled incident directions");
  }
  std::vector<double> all_theta, all_phi;
  for (const proto::IncidentSample& s : sphere.incident()) {
    all_theta.push_back(s.incident().theta_deg());
    all_phi.push_back(s.incident().phi_deg());
  }
  IncidentGrid g;
  g.thetas_ = Distinct(all_theta);
  g.phis_ = Distinct(all_phi);
  // Issue 26 item 4: only a sphere of the isotropic BRDF (averaged or flat) may turn an azimuth
  // it did not sample onto the one it did. A sphere that does not say (written before issue 26)
  // reads as it always did: one sampled azimuth means isotropic.
  g.isotropic_ = g.phis_.size() == 1 && sphere.orientation() != proto::ORIENTATION_FIXED;
  for (double t : g.thetas_) {
    if (!std::isfinite(t)) return absl::FailedPreconditionError("sphere.incident: bad theta");
  }
  const size_t np = g.phis_.size();
  g.grid_.assign(g.thetas_.size() * np, -1);
  for (int i = sphere.incident_size() - 1; i >= 0; --i) {  // the first of duplicates wins
    const size_t a =
        std::lower_bound(g.thetas_.begin(), g.thetas_.end(), all_theta[i]) - g.thetas_.begin();
    const size_t b = std::lower_bound(g.phis_.begin(), g.phis_.end(), all_phi[i]) - g.phis_.begin();
    g.grid_[a * np + b] = i;
  }
  for (size_t a = 0; a < g.thetas_.size(); ++a) {
    for (size_t b = 0; b < np; ++b) {
      if (g.grid_[a * np + b] < 0) {
        return absl::FailedPreconditionError(
            absl::StrCat("sphere.incident: the sampled directions are not a theta x phi grid; (",
                         g.thetas_[a], ", ", g.phis_[b], ") is missing"));
      }
    }
  }
  if (np >= 2) {
    const double closing = g.phis_.front() + 360.0 - g.phis_.back();
    double widest = 0;
    for (size_t b = 1; b < np; ++b) widest = std::max(widest, g.phis_[b] - g.phis_[b - 1]);
    g.wrap_ = closing > kSnapDeg && closing <= widest + 1e-6;
  }
  return g;
}

absl::StatusOr<Bracket> IncidentGrid::Locate(double theta_deg, double phi_deg) const {
  if (!std::isfinite(theta_deg) || !std::isfinite(phi_deg)) {
    return absl::InvalidArgumentError(
        absl::StrCat("incident: (", theta_deg, ", ", phi_deg, ") is not a direction"));
  }
  // Built only for an error message (the hot path allocates nothing).
  auto phi_range = [this] {
    return isotropic() ? std::string("any (isotropic: one azimuth sampled)")
           : phis_.size() == 1
               ? absl::StrCat(phis_.front(), " only (one azimuth of a fixed-orientation sphere)")
               : absl::StrCat(
                     wrap_ ? absl::StrCat(Range(phis_), " and round through 360") : Range(phis_),
                     " modulo 360");
  };
  if (theta_deg < thetas_.front() - kSnapDeg || theta_deg > thetas_.back() + kSnapDeg) {
    return absl::OutOfRangeError(absl::StrCat("incident theta ", theta_deg,
                                              " is outside the sampled range: theta ",
                                              Range(thetas_), " degrees, phi ", phi_range()));
  }
  Bracket q;
  q.theta_deg = std::clamp(theta_deg, thetas_.front(), thetas_.back());
  int ti = 0;
  double tt = 0;
  LocateIn(thetas_, &q.theta_deg, &ti, &tt);

  const int np = int(phis_.size());
  int pi = 0, pj = 0;  // the two bracketing phi columns
  double pt = 0;
  q.phi_deg = phi_deg;
  if (!isotropic()) {
    if (q.theta_deg == 0) {
      q.phi_deg = phis_.front();  // no azimuth at normal incidence
    } else {
      double r = std::fmod(phi_deg - phis_.front(), 360.0);
      if (r < 0) r += 360.0;
      if (360.0 - r <= kSnapDeg) r = 0;
      double p = phis_.front() + r;
      if (p > phis_.back() + kSnapDeg) {
        if (!wrap_) {
          return absl::OutOfRangeError(
              absl::StrCat("incident phi ", phi_deg, " is outside the sampled range: phi ",
                           phi_range(), " degrees (theta ", Range(thetas_), ")"));
        }
        const double span = phis_.front() + 360.0 - phis_.back();
        if (phis_.front() + 360.0 - p <= kSnapDeg) {
          q.phi_deg = phis_.front();
          pi = pj = 0;
        } else {
          q.phi_deg = p;
          pi = np - 1;
          pj = 0;
          pt = (p - phis_.back()) / span;
        }
      } else {
        q.phi_deg = std::min(p, phis_.back());
        LocateIn(phis_, &q.phi_deg, &pi, &pt);
        pj = pt > 0 ? pi + 1 : pi;
      }
    }
  }
  auto add = [&](int a, int b, double w, bool normal_row) {
    if (!(w > 0)) return;
    q.entries.push_back({grid_[size_t(a) * np + b], w, normal_row});
  };
  auto row = [&](int a, double w) {
    if (!(w > 0)) return;
    if (!isotropic() && thetas_[a] == 0) {
      // One direction sampled np times: each in its own frame, sharing the row's weight.
      for (int b = 0; b < np; ++b) add(a, b, w / np, true);
      return;
    }
    add(a, pi, w * (1 - pt), false);
    if (pt > 0) add(a, pj, w * pt, false);
  };
  row(ti, 1 - tt);
  if (tt > 0) row(ti + 1, tt);
  q.theta_index = ti;
  q.theta_t = tt;
  q.phi_a = pi;
  q.phi_b = pj;
  q.phi_t = pt;
  return q;
}

void RatioSums(const proto::IncidentSample& s, size_t bins, std::vector<double>* r,
               std::vector<double>* t) {
  r->assign(bins, 0.0);
  t->assign(bins, 0.0);
  for (const proto::CellRecord& rec : s.records()) {
    std::vector<double>& sum = rec.transmitted() ? *t : *r;
    for (size_t b = 0; b < bins && b < size_t(rec.ratio_size()); ++b) sum[b] += rec.ratio(int(b));
  }
}

SphericalPolygon SurfaceCell(CellKey key, const Rotation& rot, bool transmitted) {
  const Triangle t = CellTriangle(key);
  const Triangle s{rot.ApplyInverse(t.a), rot.ApplyInverse(t.b), rot.ApplyInverse(t.c)};
  return ClipToHemisphere(s, !transmitted);
}

}  // namespace gonio::storage::internal
