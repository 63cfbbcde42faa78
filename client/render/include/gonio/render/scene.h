// A scene for the spectral renderer: objects (exact spheres and triangle meshes) each with a
// Bsdf, rectangular area lights, an environment and a pinhole camera. Plain data; the renderer
// builds its Embree acceleration structure from it.
//
// Radiance and emission are spectra with one value per wavelength bin of the scene, relative to
// CIE D65: an emitter of 1 in every bin is D65 white of luminance 1, so a white Lambertian lit
// by it renders white (colour.h's XyzWeightsD65 turns such spectra into XYZ).
#ifndef GONIO_RENDER_SCENE_H_
#define GONIO_RENDER_SCENE_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gonio/proto/plan.h"
#include "gonio/render/bsdf.h"
#include "gonio/storage/vec3.h"

namespace gonio::render {

struct Mesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  // per vertex (shading), unit
  std::vector<std::array<uint32_t, 3>> triangles;
};

struct Object {
  enum class Kind { kSphere, kMesh };
  Kind kind = Kind::kSphere;
  Vec3 centre;        // kSphere
  double radius = 1;  // kSphere
  Mesh mesh;          // kMesh
  int material = 0;   // index into Scene::materials
  // The local frame's first tangent follows this direction projected onto the tangent plane
  // (phi = 0 of the BRDF); isotropic materials do not care.
  Vec3 tangent_hint{1, 0, 0};
};

// A parallelogram corner + s u + t v (s, t in [0, 1]) emitting `radiance` from the side of
// Cross(u, v) only.
struct RectLight {
  Vec3 corner, u, v;
  std::vector<double> radiance;
};

struct Environment {
  enum class Kind {
    kNone,
    kUniform,  // `scale` in every direction and bin
    kSky,      // a bluish zenith over a white horizon, a dark ground below it
    kPattern,  // a procedural coloured checkerboard with stripes (to look through lenses)
    kStudio,   // neutral (flat spectrum) grey: a bright overhead, a dim horizon and ground
  };
  Kind kind = Kind::kNone;
  double scale = 1.0;
};

struct Camera {
  Vec3 eye{0, -5, 0}, target{0, 0, 0}, up{0, 0, 1};
  double fov_deg = 40;  // vertical
};

struct Scene {
  std::vector<proto::WavelengthBin> bins;  // every material's and emitter's bins
  std::vector<std::shared_ptr<const Bsdf>> materials;
  std::vector<Object> objects;
  std::vector<RectLight> lights;
  Environment environment;
  Camera camera;

  // INVALID_ARGUMENT when a material, light or index disagrees with the bins.
  absl::Status Validate() const;
};

// Environment radiance per bin arriving from direction `d` (pointing away from the scene).
void EnvironmentRadiance(const Environment& env, const std::vector<proto::WavelengthBin>& bins,
                         const Vec3& d, double* out);

// The bins of a database sphere (centres and range as stored).
std::vector<proto::WavelengthBin> BinsOf(const storage::BrdfQuery& query);

}  // namespace gonio::render

#endif  // GONIO_RENDER_SCENE_H_
