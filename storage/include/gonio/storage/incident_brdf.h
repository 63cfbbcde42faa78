// The BRDF and BTDF at one incident direction, as a renderer uses them (paper 3.4 and 3.5):
// evaluation, importance sampling and its density.
#ifndef GONIO_STORAGE_INCIDENT_BRDF_H_
#define GONIO_STORAGE_INCIDENT_BRDF_H_

#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

class BrdfQuery;

struct BrdfSample {
  Vec3 direction;             // outgoing, unit, away from the surface (z < 0: transmitted)
  std::vector<double> value;  // f(in, direction) in 1/sr per bin, as Evaluate gives it
  double pdf = 0;             // density in solid angle, as Pdf gives it
};

// BrdfQuery (query.h) fixed at one incident direction `in` inside the sampled range: Evaluate,
// Pdf and Sample are BrdfQuery's at `in` (one implementation; the index is shared with
// EvaluateBrdf's cache). For a renderer's sum of eq. 11 and for tests it also lists the common
// group of cells: per flag, the record cells of the bracketing samples (3.4) subdivided to the
// finest of them, taken to the surface frame by the inverse of `in`'s lookup rotation and
// clipped to the flag's hemisphere, each with the flux-weighted average of the point BRDF over
// it and the probability Sample gives it (both by a 16-point rule per fan triangle). Immutable
// after Create; every method is thread-safe.
class IncidentBrdf {
 public:
  // Errors as EvaluateBrdf's (OUT_OF_RANGE outside the sampled range).
  static absl::StatusOr<IncidentBrdf> Create(const proto::BrdfSphere& sphere,
                                             const proto::Direction& in);

  int bins() const { return bins_; }
  // Interpolated albedo per bin, as ComputeAlbedo gives it.
  const std::vector<double>& reflectance() const { return albedo_[0]; }
  const std::vector<double>& transmittance() const { return albedo_[1]; }

  // f(in, out) per bin in 1/sr (any non-zero out; z < 0 is the BTDF); equal to EvaluateBrdf.
  std::vector<double> Evaluate(const Vec3& out) const;
  // The density in solid angle with which Sample returns `out`; integrates to 1 over the sphere
  // (0 everywhere if the sphere holds no light for `in`).
  double Pdf(const Vec3& out) const;
  // From three uniform numbers in [0, 1) (BrdfQuery::Sample). Empty when there is no light, or
  // on the rare rounding that puts the point on the horizon.
  std::optional<BrdfSample> Sample(double u0, double u1, double u2) const;

  struct Cell {
    SphericalPolygon polygon;   // surface frame, clipped to its flag's hemisphere
    double omega = 0;           // solid angle of the polygon
    double projected = 0;       // its projected solid angle
    double probability = 0;     // of Sample returning a direction in it
    std::vector<double> value;  // flux-weighted mean of f over the cell, 1/sr per bin
    bool transmitted = false;
    int group = 0;  // which (rotation, flag) group of cells it belongs to
  };
  const std::vector<Cell>& common_cells() const { return cells_; }

 private:
  IncidentBrdf() = default;
  int bins_ = 0;
  proto::Direction in_;
  std::shared_ptr<const BrdfQuery> query_;
  std::vector<Cell> cells_;
  std::vector<double> albedo_[2];
};

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_INCIDENT_BRDF_H_
