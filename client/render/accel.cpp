#include "accel.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace gonio::render::internal {
namespace {

template <typename Handle, void (*Release)(Handle)>
class Owned {
 public:
  Owned() = default;
  explicit Owned(Handle h) : h_(h) {}
  Owned(Owned&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Owned& operator=(Owned&& o) noexcept {
    if (this != &o) {
      if (h_) Release(h_);
      h_ = std::exchange(o.h_, nullptr);
    }
    return *this;
  }
  Owned(const Owned&) = delete;
  Owned& operator=(const Owned&) = delete;
  ~Owned() {
    if (h_) Release(h_);
  }
  Handle get() const { return h_; }

 private:
  Handle h_ = nullptr;
};
using Device = Owned<RTCDevice, rtcReleaseDevice>;
using SceneHandle = Owned<RTCScene, rtcReleaseScene>;
using Geometry = Owned<RTCGeometry, rtcReleaseGeometry>;

// Embree reports errors through a callback; keep the first as a status.
struct ErrorSink {
  std::mutex mu;
  std::string first;
  static void Callback(void* user, RTCError code, const char* message) {
    auto* self = static_cast<ErrorSink*>(user);
    std::lock_guard<std::mutex> lock(self->mu);
    if (self->first.empty()) {
      self->first = absl::StrCat("embree error ", int(code), ": ", message ? message : "");
    }
  }
};

struct GeomRef {
  int object = -1, light = -1;
};

constexpr float kInfF = std::numeric_limits<float>::infinity();

void SetRay(RTCRay& r, const Vec3& o, const Vec3& d, double tmin, double tmax) {
  r.org_x = float(o.x), r.org_y = float(o.y), r.org_z = float(o.z);
  r.dir_x = float(d.x), r.dir_y = float(d.y), r.dir_z = float(d.z);
  r.tnear = float(tmin);
  r.tfar = std::isfinite(tmax) ? float(tmax) : kInfF;
  r.time = 0, r.mask = 0xFFFFFFFFu, r.id = 0, r.flags = 0;
}

}  // namespace

struct Accel::Impl {
  const Scene* scene = nullptr;
  std::unique_ptr<ErrorSink> errors = std::make_unique<ErrorSink>();
  Device device;
  SceneHandle rtc;
  std::vector<GeomRef> geoms;  // by geometry id
};

Accel::Accel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Accel::~Accel() = default;

absl::StatusOr<std::unique_ptr<Accel>> Accel::Build(const Scene& scene) {
  auto impl = std::make_unique<Impl>();
  impl->scene = &scene;
  impl->device = Device(rtcNewDevice("verbose=0"));
  if (!impl->device.get()) return absl::InternalError("embree: cannot create a device");
  rtcSetDeviceErrorFunction(impl->device.get(), &ErrorSink::Callback, impl->errors.get());
  impl->rtc = SceneHandle(rtcNewScene(impl->device.get()));
  rtcSetSceneFlags(impl->rtc.get(), RTC_SCENE_FLAG_ROBUST);
  auto attach = [&](Geometry g, GeomRef ref) {
    rtcCommitGeometry(g.get());
    const unsigned id = rtcAttachGeometry(impl->rtc.get(), g.get());
    if (impl->geoms.size() <= id) impl->geoms.resize(id + 1);
    impl->geoms[id] = ref;
  };
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& obj = scene.objects[i];
    if (obj.kind == Object::Kind::kSphere) {
      Geometry g(rtcNewGeometry(impl->device.get(), RTC_GEOMETRY_TYPE_SPHERE_POINT));
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
          g.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
      v[0] = float(obj.centre.x), v[1] = float(obj.centre.y), v[2] = float(obj.centre.z);
      v[3] = float(obj.radius);
      attach(std::move(g), {int(i), -1});
    } else {
      const Mesh& m = obj.mesh;
      if (m.positions.empty() || m.triangles.empty()) continue;
      Geometry g(rtcNewGeometry(impl->device.get(), RTC_GEOMETRY_TYPE_TRIANGLE));
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0,
                                                            RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                            m.positions.size()));
      for (size_t k = 0; k < m.positions.size(); ++k) {
        v[3 * k] = float(m.positions[k].x), v[3 * k + 1] = float(m.positions[k].y);
        v[3 * k + 2] = float(m.positions[k].z);
      }
      auto* idx = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), m.triangles.size()));
      for (size_t k = 0; k < m.triangles.size(); ++k) {
        for (int c = 0; c < 3; ++c) idx[3 * k + c] = m.triangles[k][c];
      }
      attach(std::move(g), {int(i), -1});
    }
  }
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    const RectLight& l = scene.lights[i];
    Geometry g(rtcNewGeometry(impl->device.get(), RTC_GEOMETRY_TYPE_QUAD));
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
    const Vec3 p[4] = {l.corner, l.corner + l.u, l.corner + l.u + l.v, l.corner + l.v};
    for (int k = 0; k < 4; ++k) {
      v[3 * k] = float(p[k].x), v[3 * k + 1] = float(p[k].y), v[3 * k + 2] = float(p[k].z);
    }
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        g.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(unsigned), 1));
    for (int k = 0; k < 4; ++k) idx[k] = unsigned(k);
    attach(std::move(g), {-1, int(i)});
  }
  rtcCommitScene(impl->rtc.get());
  {
    std::lock_guard<std::mutex> lock(impl->errors->mu);
    if (!impl->errors->first.empty()) return absl::InternalError(impl->errors->first);
  }
  return std::unique_ptr<Accel>(new Accel(std::move(impl)));
}

bool Accel::Intersect(const Vec3& o, const Vec3& d, double tmin, double tmax, Hit* hit) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  double from = tmin;
  // A float hit on a sphere that the double test rejects (a grazing ray leaving the surface it
  // starts on) is skipped: the query resumes just past it.
  for (int attempt = 0; attempt < 8; ++attempt) {
    SetRay(rh.ray, o, d, from, tmax);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->rtc.get(), &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    const GeomRef ref = impl_->geoms[rh.hit.geomID];
    hit->object = ref.object;
    hit->light = ref.light;
    hit->t = rh.ray.tfar;
    if (ref.light >= 0) {
      const RectLight& l = impl_->scene->lights[ref.light];
      const Vec3 n = Normalize(Cross(l.u, l.v));
      // Exact plane hit in double.
      const double denom = Dot(d, n);
      if (denom != 0) hit->t = Dot(l.corner - o, n) / denom;
      hit->point = o + d * hit->t;
      hit->normal = hit->geometric = n;
      return true;
    }
    const Object& obj = impl_->scene->objects[ref.object];
    if (obj.kind != Object::Kind::kSphere) break;
    // Refine in double: the first root of |o + t d - c|^2 = r^2 beyond tmin.
    const Vec3 oc = o - obj.centre;
    const double b = Dot(oc, d), c = Dot(oc, oc) - obj.radius * obj.radius;
    const double disc = b * b - c;
    double t = -1;
    if (disc >= 0) {
      const double s = std::sqrt(disc);
      const double t0 = -b - s, t1 = -b + s;
      t = t0 > tmin ? t0 : t1;
    }
    if (t > tmin && t < tmax) {
      hit->t = t;
      hit->point = o + d * t;
      hit->normal = hit->geometric = Normalize(hit->point - obj.centre);
      return true;
    }
    from = std::nextafter(float(rh.ray.tfar), INFINITY);
  }
  if (hit->object < 0 || impl_->scene->objects[hit->object].kind == Object::Kind::kSphere) {
    return false;
  }
  const Object& obj = impl_->scene->objects[hit->object];
  const Mesh& m = obj.mesh;
  const auto& tri = m.triangles[rh.hit.primID];
  const double u = rh.hit.u, v = rh.hit.v, w = 1 - u - v;
  const Vec3 &p0 = m.positions[tri[0]], &p1 = m.positions[tri[1]], &p2 = m.positions[tri[2]];
  hit->point = p0 * w + p1 * u + p2 * v;
  Vec3 ng = Cross(p1 - p0, p2 - p0);
  const double len = Length(ng);
  ng = len > 0 ? ng / len : Vec3(0, 0, 1);
  hit->geometric = ng;
  if (m.normals.size() == m.positions.size()) {
    const Vec3 n = m.normals[tri[0]] * w + m.normals[tri[1]] * u + m.normals[tri[2]] * v;
    const double nl = Length(n);
    hit->normal = nl > 0 ? n / nl : ng;
    if (Dot(hit->normal, ng) < 0) hit->geometric = -ng;  // winding opposite to the normals
  } else {
    hit->normal = ng;
  }
  return true;
}

bool Accel::Occluded(const Vec3& o, const Vec3& d, double tmin, double tmax) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  SetRay(r, o, d, tmin, tmax);
  rtcOccluded1(impl_->rtc.get(), &ctx, &r);
  return r.tfar < 0;
}

}  // namespace gonio::render::internal
