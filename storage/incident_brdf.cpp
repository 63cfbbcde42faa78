#include "gonio/storage/incident_brdf.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "gonio/storage/brdf.h"
#include "gonio/storage/query.h"
#include "interpolation.h"
#include "query_index.h"

namespace gonio::storage {
namespace {

// The 16-point rule over each fan triangle of a cell.
template <typename F>
void CellQuadrature(const Triangle& t, int levels, const F& f) {
  if (levels == 0) {
    f(Normalize(t.a + t.b + t.c), SolidAngle(t));
    return;
  }
  for (const Triangle& s : Subdivide(t)) CellQuadrature(s, levels - 1, f);
}

bool SameRotation(const Rotation& a, const Rotation& b) {
  return a.r0 == b.r0 && a.r1 == b.r1 && a.r2 == b.r2;
}

}  // namespace

absl::StatusOr<IncidentBrdf> IncidentBrdf::Create(const proto::BrdfSphere& sphere,
                                                  const proto::Direction& in) {
  absl::StatusOr<internal::IncidentGrid> grid = internal::IncidentGrid::Create(sphere);
  if (!grid.ok()) return grid.status();
  absl::Status range = grid->Locate(in.theta_deg(), in.phi_deg()).status();
  if (!range.ok()) return range;
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = internal::CachedQuery(sphere);
  if (!q.ok()) return q.status();
  absl::StatusOr<std::vector<internal::QueryAccess::Lookup>> lookups =
      internal::QueryAccess::Lookups(**q, in);
  if (!lookups.ok()) return lookups.status();
  absl::StatusOr<Albedo> albedo = (*q)->AlbedoAt(in);
  if (!albedo.ok()) return albedo.status();

  IncidentBrdf f;
  f.bins_ = (*q)->bins();
  f.in_ = in;
  f.query_ = *q;
  f.albedo_[0] = std::move(albedo->reflectance);
  f.albedo_[1] = std::move(albedo->transmittance);
  const size_t bins = size_t(f.bins_);

  // Groups: the lookups of one flag sharing one rotation (all of them unless the theta = 0 row
  // of an anisotropic sphere is in the bracket, each of whose samples keeps its own frame).
  int group = 0;
  for (bool transmitted : {false, true}) {
    std::vector<const internal::QueryAccess::Lookup*> todo;
    for (const auto& l : *lookups) {
      if (l.transmitted == transmitted) todo.push_back(&l);
    }
    while (!todo.empty()) {
      const Rotation rot = todo.front()->rotation;
      std::unordered_set<CellKey> keys, interior;
      std::vector<const internal::QueryAccess::Lookup*> rest;
      for (const auto* l : todo) {
        if (!SameRotation(l->rotation, rot)) {
          rest.push_back(l);
          continue;
        }
        for (const proto::CellRecord& r : sphere.incident(l->incident).records()) {
          if (r.transmitted() != transmitted || KeyLevel(r.key()) > kMaxLevel) continue;
          keys.insert(r.key());
        }
      }
      todo = std::move(rest);
      for (CellKey k : keys) {
        for (CellKey a = k; KeyLevel(a) > 0;) interior.insert(a = ParentKey(a));
      }
      auto covered = [&](CellKey c) {
        for (CellKey a = c; KeyLevel(a) > 0;) {
          if (keys.count(a = ParentKey(a))) return true;
        }
        return false;
      };
      std::vector<CellKey> leaves;
      for (CellKey k : keys) {
        if (!interior.count(k)) leaves.push_back(k);
      }
      for (CellKey i : interior) {
        for (int c = 0; c < 4; ++c) {
          const CellKey child = ChildKey(i, c);
          if (!interior.count(child) && !keys.count(child) && covered(child)) {
            leaves.push_back(child);
          }
        }
      }
      std::sort(leaves.begin(), leaves.end());
      bool any = false;
      std::vector<double> v(bins);
      for (CellKey c : leaves) {
        Cell cell;
        cell.group = group;
        cell.transmitted = transmitted;
        cell.polygon = internal::SurfaceCell(c, rot, transmitted);
        cell.omega = PolygonSolidAngle(cell.polygon);
        cell.projected = PolygonProjectedSolidAngle(cell.polygon);
        if (!(cell.omega > 0) || !(cell.projected > 0)) continue;
        cell.value.assign(bins, 0.0);
        double weight = 0;
        for (int k = 1; k + 1 < cell.polygon.n; ++k) {
          const SphericalPolygon& p = cell.polygon;
          CellQuadrature({p.v[0], p.v[k], p.v[k + 1]}, 2, [&](const Vec3& m, double omega) {
            Vec3 d = m;
            if (transmitted ? !(d.z < 0) : d.z < 0) return;  // a rounding across the horizon
            const double w = omega * std::abs(d.z);
            if (!(*q)->Evaluate(in, d, v.data()).ok()) return;
            for (size_t b = 0; b < bins; ++b) cell.value[b] += w * v[b];
            weight += w;
            absl::StatusOr<double> pdf = (*q)->Pdf(in, d);
            if (pdf.ok()) cell.probability += *pdf * omega;
          });
        }
        if (weight > 0) {
          for (double& x : cell.value) x /= weight;
        }
        double mean = 0;
        for (double x : cell.value) mean += x;
        if (!(mean > 0) && !(cell.probability > 0)) continue;
        any = true;
        f.cells_.push_back(std::move(cell));
      }
      if (any) ++group;
    }
  }
  return f;
}

std::vector<double> IncidentBrdf::Evaluate(const Vec3& out) const {
  std::vector<double> value(bins_, 0.0);
  if (!query_->Evaluate(in_, out, value.data()).ok()) std::fill(value.begin(), value.end(), 0.0);
  return value;
}

double IncidentBrdf::Pdf(const Vec3& out) const {
  absl::StatusOr<double> p = query_->Pdf(in_, out);
  return p.ok() ? *p : 0.0;
}

std::optional<BrdfSample> IncidentBrdf::Sample(double u0, double u1, double u2) const {
  absl::StatusOr<BrdfSample> s = query_->Sample(in_, u0, u1, u2);
  if (!s.ok()) return std::nullopt;
  return *std::move(s);
}

}  // namespace gonio::storage
