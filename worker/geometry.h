// Microstructure geometry of a sample on Embree (DESIGN.md, "The optics model"; paper section 4):
// layer boundaries (flat planes or Gaussian rough height fields), pigment microspheres and coated
// mica platelets over the periodic square tile [0, W]^2. Every surface knows the media on its two
// sides; a ray carries its medium, and surfaces that do not bound it are ignored. Embree finds
// the candidates in float; the one accepted is refined in double against its exact primitive
// (plane, triangle, sphere, platelet box). Private to gonio_worker; the only file that includes
// embree3/rtcore.h is geometry.cpp.
#ifndef GONIO_WORKER_GEOMETRY_H_
#define GONIO_WORKER_GEOMETRY_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"
#include "height_field.h"
#include "inclusions.h"
#include "platelet_optics.h"

namespace gonio::worker {

// A medium: index of refraction and absorption (alpha in 1/um of intensity; null: clear).
struct MediumSpec {
  double index = 1.0;
  const proto::Spectrum* absorption = nullptr;  // points into the material given to Build
  bool black = false;                           // an ideal absorber: whatever enters it is absorbed
};

// Medium numbering: 0 is the ambient medium above z = 0, 1 + k is material.layers(k), 1 + L the
// backing half-space below the last layer (L = layer count; no such medium for a LAMBERTIAN
// backing, which is an opaque surface); then one medium per layer with pigment spheres (their
// interior), then one per layer with flakes (their metal). Platelets are traced inside by
// PlateletTracer and need no media of their own.
//
// Surface k < L is the top of layer k, between media k and k + 1; surface L is the bottom of the
// stack, between medium L and the backing (or the Lambertian reflector itself).
struct Surface {
  enum class Kind { kFresnel, kLambertian };
  Kind kind = Kind::kFresnel;
  int upper = 0;                       // medium above (the side the normal points into)
  int lower = -1;                      // medium below; -1 for an opaque (Lambertian) surface
  double z_um = 0.0;                   // the plane z = z_um, or the rough field's mean height
  const HeightField* rough = nullptr;  // null: flat
};

// A sphere of a layer (or a periodic image of one straddling a side wall).
struct SphereSurface {
  SphereInclusion shape;
  int outside = 0, inside = 0;  // media
};

// A platelet (or periodic image) in the matrix of medium `matrix`. A metallic flake (issue 28)
// is an opaque platelet: `flake` is then its interior's medium (per-bin N, ray_tree.h), met by
// complex Fresnel on its faces and edges; -1 for a coated mica platelet.
struct PlateletBody {
  PlateletInclusion shape;
  int matrix = 0;
  PlateletIndices indices;
  int flake = -1;
};

// Where a ray next meets something, all in double.
struct Event {
  enum class Kind {
    kSurface,   // crossed or reflects off a two-media surface (layer boundary, sphere)
    kPlatelet,  // reached a platelet's box from its matrix: trace it with PlateletTracer
    kSide,      // reached a side wall of the tile; `point` is where it re-enters on the opposite
                // wall (TILE)
    kEscape,    // left the sample region for good (up through the ambient, down through the
                // backing) at `point`
    kMiss,      // no event found where one must exist (the ray cannot be traced)
  };
  Kind kind = Kind::kMiss;
  double distance = 0.0;  // geometric, um
  // Inside the tile (wrapped; see lattice_shift) -- except for the far side of a sphere seen from
  // inside, which is on the periodic image the ray is in and may lie beyond the tile: a ray
  // leaving the sphere there is wrapped by the tracer (SampleGeometry::Wrap).
  Vec3 point;
  // Lattice vector to add to the ray's accumulated shift so its unwrapped position stays
  // continuous (a side wall, or an event on a periodic image beyond the tile).
  Vec3 lattice_shift;
  // kSurface.
  Vec3 normal;                                   // unit, pointing into `upper`
  int upper = 0, lower = -1;                     // media; lower -1: opaque Lambertian
  int upper_instance = -1, lower_instance = -1;  // sphere whose interior that side is, or -1
  bool lambertian = false;
  bool planar = false;  // a flat layer boundary (its children's exits may be parallel: coherent)
  int surface = -1;     // the layer boundary, or -1 for a sphere
  // kPlatelet.
  int platelet = -1, axis = 0, side = 0;
};

class SampleGeometry {
 public:
  // Builds the geometry of a validated material on a new Embree device: rough height fields,
  // sphere and platelet placement (INVALID_ARGUMENT naming the field when they do not fit, or
  // when rough interfaces above and below a layer would cross). Embree errors become INTERNAL;
  // never aborts.
  static absl::StatusOr<std::unique_ptr<SampleGeometry>> Build(const proto::Material& material);

  ~SampleGeometry();
  SampleGeometry(const SampleGeometry&) = delete;
  SampleGeometry& operator=(const SampleGeometry&) = delete;

  // The next event of a ray at `origin` (x and y in [0, W]) travelling along the unit vector
  // `dir` in medium `medium`, inside sphere `instance` (or -1 outside any). Surfaces that do not
  // bound the medium are ignored, and so is a hit that the ray would cross from the wrong side
  // (its medium is not the one on the side it arrives from) -- which also rejects the surface a
  // ray starts on. `left_sphere`, if not -1, is a sphere the ray has just left outwards from its
  // surface (refracted out of it or reflected off its outside), in this frame: a convex surface
  // left outwards is never met again, so its candidates are rejected untested. Thread-safe.
  Event Next(const Vec3& origin, const Vec3& dir, int medium, int instance,
             int left_sphere = -1) const;

  // Off by default. On, Next takes no shortcut: one query of the whole scene (not the body and
  // then the rough fields), every Embree candidate refined in double, and the sphere a ray has
  // left tested like any other. The shortcuts must give the same events bit
  // for bit (tests/worker/query_shortcuts_test.cpp). Set before tracing.
  void set_strict_queries(bool on) { strict_queries_ = on; }

  // Brings a point back into the tile, adding the lattice vector taken off to `shift`.
  void Wrap(Vec3* point, Vec3* shift) const;

  const std::vector<MediumSpec>& media() const { return media_; }
  const std::vector<Surface>& surfaces() const { return surfaces_; }
  const std::vector<SphereSurface>& spheres() const { return spheres_; }
  const std::vector<PlateletBody>& platelets() const { return platelets_; }
  double tile_width_um() const { return tile_width_; }
  bool periodic() const { return periodic_; }
  double top_z() const { return top_z_; }  // highest point of the top surface

  // For the throughput benchmark: casts `rays` (origin x, y, z, direction x, y, z as floats)
  // with plain rtcIntersect1 -- no filter, no medium test, no refinement -- through one Embree
  // scene of every geometry Next queries (Next asks it in two parts), and returns how many hit
  // something. Thread-compatible.
  uint64_t CastRaw(const std::vector<float>& rays) const;

  // OK unless Embree reported an error since construction (e.g. while tracing).
  absl::Status status() const;

 private:
  struct Embree;
  SampleGeometry() = default;
  absl::Status BuildScene();

  std::vector<MediumSpec> media_;
  std::vector<Surface> surfaces_;
  std::vector<std::unique_ptr<HeightField>> fields_;
  std::vector<SphereSurface> spheres_;
  std::vector<PlateletBody> platelets_;
  double tile_width_ = 0.0;
  bool periodic_ = true;
  double top_z_ = 0.0;     // highest point of the top surface: above it the ambient is empty
  double bottom_z_ = 0.0;  // lowest point of the bottom surface
  int backing_medium_ = -1;
  bool strict_queries_ = false;
  double backup_ = 0.0;  // Embree rays start this far behind the true origin (um)
  std::unique_ptr<Embree> embree_;
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_GEOMETRY_H_
