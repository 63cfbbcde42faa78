// The BRDF and BTDF at one incident direction, as a renderer uses them (paper 3.4 and 3.5):
// evaluation, importance sampling and its density.
#ifndef GONIO_STORAGE_INCIDENT_BRDF_H_
#define GONIO_STORAGE_INCIDENT_BRDF_H_

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

struct BrdfSample {
  Vec3 direction;             // outgoing, unit, away from the surface (z < 0: transmitted)
  std::vector<double> value;  // f(in, direction) in 1/sr per bin, as Evaluate gives it
  double pdf = 0;             // density in solid angle, as Pdf gives it
};

// Built for one incident direction `in` inside the sampled range: the bracketing sampled
// directions (3.4) and, per flag, the common group of cells -- their record cells subdivided to
// the finest of them (a cell one direction split keeps the other directions' coarser record,
// spread over its children in proportion to projected solid angle, i.e. at constant BRDF). Each
// common cell gets the bilinearly interpolated ratio, and is taken to the surface frame by the
// inverse of `in`'s own Tr or Tt and clipped to its outgoing hemisphere.
//
// Sampling (3.5): a cell is chosen in proportion to its interpolated flux ratio averaged over
// the wavelength bins (the mean, not a luminance: the sphere holds no colour-matching data),
// then a direction uniformly in solid angle inside it (Arvo 1995 in each fan triangle of the
// clipped cell), so pdf = P(cell) / solid angle of the clipped cell. Cells with no light have
// no probability. Immutable after Create; every method is thread-safe.
class IncidentBrdf {
 public:
  // Errors as EvaluateBrdf's (OUT_OF_RANGE outside the sampled range).
  static absl::StatusOr<IncidentBrdf> Create(const proto::BrdfSphere& sphere,
                                             const proto::Direction& in);

  int bins() const { return bins_; }
  // Interpolated albedo per bin, as ComputeAlbedo gives it.
  const std::vector<double>& reflectance() const { return albedo_[0]; }
  const std::vector<double>& transmittance() const { return albedo_[1]; }

  // f(in, out) per bin in 1/sr (any non-zero out; z < 0 is the BTDF); agrees with
  // EvaluateBrdf to rounding.
  std::vector<double> Evaluate(const Vec3& out) const;
  // The density in solid angle with which Sample returns `out`; integrates to 1 over the sphere
  // (0 everywhere if the sphere holds no light for `in`).
  double Pdf(const Vec3& out) const;
  // From three uniform numbers in [0, 1): the first picks the cell (and the fan triangle), the
  // other two the point. Empty when there is no light, or on the rare rounding that puts the
  // point on the wrong side of the horizon.
  std::optional<BrdfSample> Sample(double u0, double u1, double u2) const;

 // The common group of cells with light, both flags, for a renderer's sum of eq. 11 over them
  // (ratio = value * projected solid angle) and for tests.
  struct Cell {
    SphericalPolygon polygon;   // surface frame, clipped to its flag's hemisphere
    double omega = 0;           // solid angle of the polygon
    double projected = 0;       // its projected solid angle
    double probability = 0;     // of being chosen by Sample
    std::vector<double> value;  // f in 1/sr per bin, constant over the cell
    bool transmitted = false;
    int group = 0;              // which (frame, flag) group of cells it belongs to
  };
  const std::vector<Cell>& common_cells() const { return cells_; }

 private:
  // The cells of one (frame, flag): one rotation takes outgoing directions to their keys.
  struct Group {
    bool transmitted = false;
    Rotation rot;
    int deepest = -1;
    std::unordered_map<CellKey, int> cell;  // key -> index into cells_
  };
  IncidentBrdf() = default;
  const Cell* Find(const Group& g, const Vec3& out) const;

  int bins_ = 0;
  std::vector<Group> groups_;
  std::vector<Cell> cells_;
  std::vector<double> cdf_;  // cdf_[i]: probability of cells 0..i
  std::vector<double> albedo_[2];
  bool one_group_per_flag_ = true;
};

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_INCIDENT_BRDF_H_
