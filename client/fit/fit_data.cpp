// CollectFitData: a database's reflected cells at its sampled incident directions, each with the
// quadrature the fit averages the model over it with (fit.h).
#include <algorithm>
#include <cmath>
#include <functional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "gonio/fit/fit.h"
#include "gonio/storage/incident_brdf.h"

namespace gonio::fit {
namespace {

double AngleBetween(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(Dot(a, b), -1.0, 1.0));
}

double LongestEdge(const storage::Triangle& t) {
  return std::max({AngleBetween(t.a, t.b), AngleBetween(t.b, t.c), AngleBetween(t.c, t.a)});
}

// Subdivides t until its sub-triangles are no larger than `fine` radians near `mirror` and a
// quarter of their distance from it further out (capped at `coarse`): the model's lobe is
// centred on the mirror direction and varies on the scale of that distance away from it (and
// of alpha, at least kMinAlpha, near it). Each leaf adds its normalised centroid with weight
// solid angle x cos theta (the eq. 9 average), skipping what rounding puts below the horizon.
void Quadrature(const storage::Triangle& t, const Vec3& mirror, double fine, double coarse,
                int depth, std::vector<Vec3>* points, std::vector<double>* weights) {
  const Vec3 c = Normalize(t.a + t.b + t.c);
  const double edge = LongestEdge(t);
  const double allowed = std::clamp(0.25 * AngleBetween(c, mirror), fine, coarse);
  if (edge > allowed && depth < 10) {
    for (const storage::Triangle& sub : storage::Subdivide(t)) {
      Quadrature(sub, mirror, fine, coarse, depth + 1, points, weights);
    }
    return;
  }
  if (c.z <= 0) return;
  const double w = storage::SolidAngle(t) * c.z;
  if (!(w > 0)) return;
  points->push_back(c);
  weights->push_back(w);
}

}  // namespace

FitCell MakeFitCell(const storage::SphericalPolygon& polygon, std::vector<double> value,
                    const Vec3& in, const FitOptions& options) {
  FitCell c;
  c.polygon = polygon;
  c.projected = storage::PolygonProjectedSolidAngle(polygon);
  c.value = std::move(value);
  const Vec3 mirror(-in.x, -in.y, in.z);
  const double fine = Radians(options.quadrature_deg), coarse = Radians(8.0);
  for (int k = 1; k + 1 < polygon.n; ++k) {
    Quadrature({polygon.v[0], polygon.v[k], polygon.v[k + 1]}, mirror, fine, coarse, 0, &c.points,
               &c.weights);
  }
  double sum = 0;
  for (double w : c.weights) sum += w;
  if (!(sum > 0)) {
    c.points.clear();
    c.weights.clear();
    return c;
  }
  for (double& w : c.weights) w /= sum;
  return c;
}

absl::StatusOr<FitData> CollectFitData(const storage::BrdfQuery& query, const FitOptions& options) {
  const proto::BrdfSphere& sphere = query.sphere();
  FitData data;
  data.wavelength_nm = query.wavelength_nm();
  data.ambient_index = sphere.ambient_index() > 0 ? sphere.ambient_index() : 1.0;
  int skipped_theta = 0, transmitted_cells = 0;
  for (const proto::IncidentSample& sample : sphere.incident()) {
    const proto::Direction& dir = sample.incident();
    if (dir.theta_deg() > options.max_theta_deg) {
      ++skipped_theta;
      continue;
    }
    absl::StatusOr<storage::IncidentBrdf> brdf = storage::IncidentBrdf::Create(sphere, dir);
    if (!brdf.ok()) return brdf.status();
    absl::StatusOr<storage::Albedo> albedo = query.AlbedoAt(dir);
    if (!albedo.ok()) return albedo.status();
    FitIncident inc;
    inc.direction = dir;
    inc.in = DirectionFromAngles(dir.theta_deg(), dir.phi_deg());
    inc.rays = sample.rays();
    inc.reflectance = albedo->reflectance;
    for (const storage::IncidentBrdf::Cell& cell : brdf->common_cells()) {
      if (cell.transmitted) {
        ++transmitted_cells;
        continue;
      }
      if (!(cell.projected > 0) || cell.polygon.n < 3) continue;
      FitCell c = MakeFitCell(cell.polygon, cell.value, inc.in, options);
      if (c.points.empty()) continue;
      inc.cells.push_back(std::move(c));
    }
    if (!inc.cells.empty()) data.incident.push_back(std::move(inc));
  }
  if (data.incident.empty()) {
    if (sphere.incident_size() == skipped_theta) {
      return absl::FailedPreconditionError(
          absl::StrFormat("no incident direction to fit: every sampled theta is above %g degrees",
                          options.max_theta_deg));
    }
    if (transmitted_cells > 0) {
      return absl::FailedPreconditionError(
          "no reflected light to fit: the database holds transmission only (the models are "
          "BRDFs of reflection)");
    }
    return absl::FailedPreconditionError("no reflected light to fit: the database is empty");
  }
  return data;
}

}  // namespace gonio::fit
