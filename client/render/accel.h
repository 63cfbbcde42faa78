// The scene on Embree: closest hits and shadow rays. The only file that includes
// embree3/rtcore.h is accel.cpp. Embree finds hits in float; a sphere's hit is refined in double
// against the exact sphere.
#ifndef GONIO_RENDER_ACCEL_H_
#define GONIO_RENDER_ACCEL_H_

#include <memory>

#include "absl/status/statusor.h"
#include "gonio/render/scene.h"

namespace gonio::render::internal {

struct Hit {
  double t = 0;
  int object = -1;  // index into Scene::objects, or -1
  int light = -1;   // index into Scene::lights, or -1
  Vec3 point;
  Vec3 normal;     // shading normal, unit (outward for spheres and meshes as wound)
  Vec3 geometric;  // geometric normal, unit
};

// Immutable after Build; Intersect and Occluded are thread-safe. Keeps a pointer to `scene`,
// which must outlive it.
class Accel {
 public:
  static absl::StatusOr<std::unique_ptr<Accel>> Build(const Scene& scene);
  ~Accel();
  Accel(const Accel&) = delete;
  Accel& operator=(const Accel&) = delete;

  // The closest hit along o + t d, t in (tmin, tmax); `d` unit.
  bool Intersect(const Vec3& o, const Vec3& d, double tmin, double tmax, Hit* hit) const;
  // Whether anything lies along o + t d, t in (tmin, tmax).
  bool Occluded(const Vec3& o, const Vec3& d, double tmin, double tmax) const;

  struct Impl;

 private:
  explicit Accel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gonio::render::internal

#endif  // GONIO_RENDER_ACCEL_H_
