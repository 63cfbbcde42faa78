#include "gonio/storage/incident_brdf.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "gonio/storage/brdf.h"
#include "interpolation.h"

namespace gonio::storage {
namespace {

// One bracketing sample's records of one flag, by key, with their projected solid angles in the
// query's surface frame (computed when first needed).
struct SampleCells {
  double weight;
  std::unordered_map<CellKey, const proto::CellRecord*> record;
  std::unordered_map<CellKey, double> projected;

  // The record whose cell is c or holds it.
  const proto::CellRecord* Covering(CellKey c) const {
    for (CellKey k = c;; k = ParentKey(k)) {
      auto it = record.find(k);
      if (it != record.end()) return it->second;
      if (KeyLevel(k) == 0) return nullptr;
    }
  }
};

}  // namespace

absl::StatusOr<IncidentBrdf> IncidentBrdf::Create(const proto::BrdfSphere& sphere,
                                                  const proto::Direction& in) {
  absl::StatusOr<internal::Bracket> q =
      internal::BracketIncident(sphere, in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  IncidentBrdf f;
  f.bins_ = sphere.wavelength_nm_size();
  const size_t bins = size_t(f.bins_);
  absl::StatusOr<Albedo> albedo = ComputeAlbedo(sphere, in.theta_deg(), in.phi_deg());
  if (!albedo.ok()) return albedo.status();
  f.albedo_[0] = std::move(albedo->reflectance);
  f.albedo_[1] = std::move(albedo->transmittance);

  for (bool transmitted : {false, true}) {
    for (bool specular : {true, false}) {
      std::vector<SampleCells> samples;
      Rotation rot;
      for (int k = 0; k < q->count; ++k) {
        const proto::IncidentSample& s = sphere.incident(q->incident[k]);
        if ((s.frame() == proto::CELL_FRAME_SPECULAR) != specular) continue;
        // Within one frame the query's transform is the same for every bracketing sample.
        rot = q->Transform(sphere, k, transmitted);
        SampleCells sc{q->weight[k], {}, {}};
        for (const proto::CellRecord& r : s.records()) {
          if (r.transmitted() == transmitted) sc.record.emplace(r.key(), &r);
        }
        if (!sc.record.empty()) samples.push_back(std::move(sc));
      }
      if (samples.empty()) continue;

      // The common group: every record key, and the children of every interior node that some
      // direction's coarser record covers.
      std::unordered_set<CellKey> keys, interior;
      for (const SampleCells& sc : samples) {
        for (const auto& [k, r] : sc.record) {
          keys.insert(k);
          for (CellKey a = k; KeyLevel(a) > 0;) interior.insert(a = ParentKey(a));
        }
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

      Group g;
      g.transmitted = transmitted;
      g.rot = rot;
      const int gi = int(f.groups_.size());
      for (CellKey c : leaves) {
        Cell cell;
        cell.group = gi;
        cell.transmitted = transmitted;
        cell.polygon = internal::SurfaceCell(c, rot, transmitted);
        cell.omega = PolygonSolidAngle(cell.polygon);
        cell.projected = PolygonProjectedSolidAngle(cell.polygon);
        if (!(cell.omega > 0) || !(cell.projected > 0)) continue;
        cell.value.assign(bins, 0.0);
        for (SampleCells& sc : samples) {
          const proto::CellRecord* r = sc.Covering(c);
          if (!r) continue;
          auto [it, fresh] = sc.projected.emplace(r->key(), 0.0);
          if (fresh) {
            it->second =
                PolygonProjectedSolidAngle(internal::SurfaceCell(r->key(), rot, transmitted));
          }
          if (!(it->second > 0)) continue;
          for (size_t b = 0; b < bins && b < size_t(r->ratio_size()); ++b) {
            cell.value[b] += sc.weight * r->ratio(int(b)) / it->second;
          }
        }
        double mean = 0;
        for (double v : cell.value) mean += v;
        mean /= std::max<size_t>(bins, 1);
        if (!(mean > 0)) continue;
        cell.probability = mean * cell.projected;  // the interpolated flux ratio, normalised below
        g.deepest = std::max(g.deepest, KeyLevel(c));
        g.cell.emplace(c, int(f.cells_.size()));
        f.cells_.push_back(std::move(cell));
      }
      if (!g.cell.empty()) f.groups_.push_back(std::move(g));
    }
  }
  int per_flag[2] = {0, 0};
  for (const Group& g : f.groups_) ++per_flag[g.transmitted];
  f.one_group_per_flag_ = per_flag[0] <= 1 && per_flag[1] <= 1;

  double total = 0;
  for (const Cell& c : f.cells_) total += c.probability;
  double run = 0;
  for (Cell& c : f.cells_) {
    c.probability /= total;
    run += c.probability;
    f.cdf_.push_back(run);
  }
  if (!f.cdf_.empty()) f.cdf_.back() = 1.0;
  return f;
}

const IncidentBrdf::Cell* IncidentBrdf::Find(const Group& g, const Vec3& out) const {
  for (CellKey k = LocateCell(ToCaptureFrame(g.rot, out), g.deepest);; k = ParentKey(k)) {
    auto it = g.cell.find(k);
    if (it != g.cell.end()) return &cells_[it->second];
    if (KeyLevel(k) == 0) return nullptr;
  }
}

std::vector<double> IncidentBrdf::Evaluate(const Vec3& out) const {
  std::vector<double> value(bins_, 0.0);
  const bool transmitted = out.z < 0;
  for (const Group& g : groups_) {
    if (g.transmitted != transmitted) continue;
    if (const Cell* c = Find(g, out)) {
      for (int b = 0; b < bins_; ++b) value[b] += c->value[b];
    }
  }
  return value;
}

double IncidentBrdf::Pdf(const Vec3& out) const {
  const bool transmitted = out.z < 0;
  double pdf = 0;
  for (const Group& g : groups_) {
    if (g.transmitted != transmitted) continue;
    if (const Cell* c = Find(g, out)) pdf += c->probability / c->omega;
  }
  return pdf;
}

std::optional<BrdfSample> IncidentBrdf::Sample(double u0, double u1, double u2) const {
  if (cdf_.empty()) return std::nullopt;
  const size_t i = std::min<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), u0) - cdf_.begin(),
                                    cdf_.size() - 1);
  const Cell& c = cells_[i];
  const double lo = i ? cdf_[i - 1] : 0.0;
  // u0 rescaled within the cell picks the fan triangle, in proportion to its solid angle; u1
  // and u2 then place the point (Arvo).
  const double u = std::clamp((u0 - lo) / (cdf_[i] - lo), 0.0, 1.0) * c.omega;
  const SphericalPolygon& p = c.polygon;
  int t = 1;
  for (double acc = 0; t + 2 < p.n; ++t) {
    acc += SolidAngle({p.v[0], p.v[t], p.v[t + 1]});
    if (u < acc) break;
  }
  Vec3 d = SampleSphericalTriangle({p.v[0], p.v[t], p.v[t + 1]}, u1, u2);
  const bool transmitted = c.transmitted;
  if (!transmitted && d.z < 0) d.z = 0;  // a point of the clipped edge, rounded below it
  if (transmitted && !(d.z < 0)) return std::nullopt;
  BrdfSample s;
  s.direction = d;
  if (one_group_per_flag_) {
    s.value = c.value;
    s.pdf = c.probability / c.omega;
  } else {
    s.value = Evaluate(d);
    s.pdf = Pdf(d);
  }
  return s;
}

}  // namespace gonio::storage
