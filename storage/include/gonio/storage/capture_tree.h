// Building one per-angle capture tree from exiting rays (paper section 3.2).
#ifndef GONIO_STORAGE_CAPTURE_TREE_H_
#define GONIO_STORAGE_CAPTURE_TREE_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

// Exiting rays of one task, after coherent summation, in a flat layout (one allocation per
// array, not per ray). power[i * bins + b] is the power of exit i in bin b as a fraction of ONE
// incident ray's power; the ratio of eq. 8 is the sum over a cell divided by the incident ray
// count. `direction` points away from the surface (z < 0 for transmitted light); `source` is the
// index of the incident ray the exit came from.
struct ExitSamples {
  int bins = 0;
  std::vector<Vec3> direction;
  std::vector<uint8_t> transmitted;
  std::vector<uint64_t> source;
  std::vector<double> power;

  size_t size() const { return direction.size(); }
  void Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray, const double* spectrum);
  // Keeps order (deterministic concatenation). Both must have the same `bins`; an empty
  // ExitSamples with bins == 0 takes other's.
  void Append(const ExitSamples& other);
};

// Subdivision (3.2). A cell with rays splits when the mean over wavelength of the RMSD of its
// four children's spectral flux densities (ratio / solid angle) about its own, divided by its
// own flux density averaged over wavelength, exceeds `tolerance` -- and only while it holds at
// least `min_rays` exits and is above `max_level`, so Monte Carlo noise in sparse cells does not
// drive splitting. A cell with no power never splits.
struct SubdivisionOptions {
  double tolerance = 0.1;
  uint32_t min_rays = 64;
  uint32_t max_level = 10;
};
inline constexpr SubdivisionOptions kDefaultSubdivision{};

// Builds the records of one incident direction: one record per non-empty leaf, reflected and
// transmitted exits in separate trees over the same key space; records sorted by
// (transmitted, key). Deterministic: depends only on the samples and their order.
// `incident_rays` is the number of rays cast (the denominator of eq. 8); zero gives no records.
// ratio[b] = (sum of power) / incident_rays; variance[b] estimates Var(ratio) with the incident
// rays as independent trials (consecutive exits of one source ray are added first).
std::vector<proto::CellRecord> BuildCaptureRecords(const ExitSamples& samples,
                                                   uint64_t incident_rays,
                                                   const SubdivisionOptions& options);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_CAPTURE_TREE_H_
