// The one file that sees Embree. Everything else uses SampleGeometry (geometry.h).
#include "geometry.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"

namespace gonio::worker {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Collects the first Embree error; the device callback may fire on any thread.
class ErrorSink {
 public:
  static void Callback(void* user, RTCError code, const char* what) {
    static_cast<ErrorSink*>(user)->Record(code, what);
  }
  void Record(RTCError code, const char* what) {
    std::lock_guard<std::mutex> lock(mu_);
    if (status_.ok()) {
      status_ = absl::InternalError(
          absl::StrCat("embree error ", static_cast<int>(code), ": ", what ? what : "?"));
    }
  }
  absl::Status status() const {
    std::lock_guard<std::mutex> lock(mu_);
    return status_;
  }

 private:
  mutable std::mutex mu_;
  absl::Status status_;
};

// Move-only owners of Embree handles: a move steals the handle, the destructor releases it.
template <typename Handle, void (*Release)(Handle)>
class Owned {
 public:
  Owned() = default;
  explicit Owned(Handle h) : h_(h) {}
  Owned(Owned&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Owned& operator=(Owned&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = std::exchange(o.h_, nullptr);
    }
    return *this;
  }
  Owned(const Owned&) = delete;
  Owned& operator=(const Owned&) = delete;
  ~Owned() { reset(); }
  Handle get() const { return h_; }
  explicit operator bool() const { return h_ != nullptr; }
  void reset() {
    if (h_) Release(h_);
    h_ = nullptr;
  }

 private:
  Handle h_ = nullptr;
};
using Device = Owned<RTCDevice, rtcReleaseDevice>;
using Scene = Owned<RTCScene, rtcReleaseScene>;
using GeometryHandle = Owned<RTCGeometry, rtcReleaseGeometry>;

// Exact intersection distance of a ray with a surface's primitive; +inf when there is none.
double ExactDistance(const Surface& s, const Vec3& o, const Vec3& d) {
  if (d.z == 0.0) return kInf;
  const double t = (s.z_um - o.z) / d.z;
  return t > 0.0 ? t : kInf;  // a ray starting on the plane (t == 0) does not hit it again
}

}  // namespace

struct SampleGeometry::Embree {
  // Declared first so it outlives the device whose callback points at it.
  std::unique_ptr<ErrorSink> errors = std::make_unique<ErrorSink>();
  Device device;
  Scene scene;
  std::vector<int> surface_of_geometry;  // Embree geometry id -> surface index
};

namespace {

// The intersection context extended with the query, for the filter (Embree passes our context
// pointer through unchanged, so the cast back is the documented way to carry user data).
struct QueryContext {
  RTCIntersectContext base;
  const std::vector<Surface>* surfaces;
  const std::vector<int>* surface_of_geometry;
  Vec3 origin, dir;  // in double: the filter decides with the exact primitive
  int medium;
};

// Rejects hits on surfaces that do not bound the ray's medium and the zero-distance hit on the
// surface the ray leaves from; float hit distances cannot tell a 0.1 um film from its own top.
void Filter(const RTCFilterFunctionNArguments* args) {
  const auto* q = reinterpret_cast<const QueryContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const unsigned geom = RTCHitN_geomID(args->hit, args->N, i);
    if (geom >= q->surface_of_geometry->size()) {
      args->valid[i] = 0;
      continue;
    }
    const Surface& s = (*q->surfaces)[(*q->surface_of_geometry)[geom]];
    if ((s.upper != q->medium && s.lower != q->medium) ||
        ExactDistance(s, q->origin, q->dir) == kInf) {
      args->valid[i] = 0;
    }
  }
}

}  // namespace

SampleGeometry::~SampleGeometry() = default;

absl::Status SampleGeometry::status() const { return embree_->errors->status(); }

absl::StatusOr<std::unique_ptr<SampleGeometry>> SampleGeometry::FromLayers(
    const proto::Material& material) {
  std::unique_ptr<SampleGeometry> g(new SampleGeometry());
  const int layers = material.layers_size();
  const bool lambertian = material.backing().kind() == proto::Backing::LAMBERTIAN;
  g->tile_width_ = proto::TileWidthUm(material);
  g->periodic_ = material.sides() == proto::Material::TILE;
  g->media_ = layers + (lambertian ? 1 : 2);
  double z = 0.0;
  for (int k = 0; k <= layers; ++k) {
    Surface s;
    s.z_um = z;
    s.upper = k;
    s.lower = (k == layers && lambertian) ? -1 : k + 1;
    s.kind = (k == layers && lambertian) ? Surface::Kind::kLambertian : Surface::Kind::kFresnel;
    g->surfaces_.push_back(s);
    if (k < layers) z -= proto::LayerThicknessUm(material.layers(k));
  }
  g->top_z_ = g->surfaces_.front().z_um;
  g->bottom_z_ = g->surfaces_.back().z_um;

  g->embree_ = std::make_unique<Embree>();
  Embree& e = *g->embree_;
  e.device = Device(rtcNewDevice("verbose=0"));
  if (!e.device) {
    return absl::InternalError(absl::StrCat("embree: cannot create device (error ",
                                            static_cast<int>(rtcGetDeviceError(nullptr)), ")"));
  }
  rtcSetDeviceErrorFunction(e.device.get(), &ErrorSink::Callback, e.errors.get());
  if (!rtcGetDeviceProperty(e.device.get(), RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED)) {
    return absl::FailedPreconditionError("embree: built without filter function support");
  }
  e.scene = Scene(rtcNewScene(e.device.get()));
  if (!e.scene)
    return e.errors->status().ok() ? absl::InternalError("embree: no scene") : e.errors->status();
  rtcSetSceneFlags(
      e.scene.get(),
      static_cast<RTCSceneFlags>(RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION | RTC_SCENE_FLAG_ROBUST));

  // Two triangles per flat interface. They overhang the tile by a margin so a hit right at a
  // side wall is never missed in float; whether it counts is decided in double against the wall.
  const double w = g->tile_width_, m = 0.01 * w;
  for (size_t i = 0; i < g->surfaces_.size(); ++i) {
    GeometryHandle geom(rtcNewGeometry(e.device.get(), RTC_GEOMETRY_TYPE_TRIANGLE));
    if (!geom) break;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom.get(), RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 2));
    if (!v || !idx) break;
    const float zf = static_cast<float>(g->surfaces_[i].z_um);
    const float lo = static_cast<float>(-m), hi = static_cast<float>(w + m);
    const float verts[12] = {lo, lo, zf, hi, lo, zf, hi, hi, zf, lo, hi, zf};
    std::copy(verts, verts + 12, v);
    const unsigned tris[6] = {0, 1, 2, 0, 2, 3};
    std::copy(tris, tris + 6, idx);
    rtcCommitGeometry(geom.get());
    const unsigned id = rtcAttachGeometry(e.scene.get(), geom.get());
    if (id == RTC_INVALID_GEOMETRY_ID) break;
    if (e.surface_of_geometry.size() <= id) e.surface_of_geometry.resize(id + 1, 0);
    e.surface_of_geometry[id] = static_cast<int>(i);
  }
  rtcCommitScene(e.scene.get());
  if (absl::Status s = e.errors->status(); !s.ok()) return s;
  return g;
}

Vec3 SampleGeometry::Normal(int surface, const Vec3& point) const { return {0.0, 0.0, 1.0}; }

Event SampleGeometry::Next(const Vec3& o, const Vec3& d, int medium) const {
  const double w = tile_width_;
  // Side walls, in double.
  double t_side = kInf;
  int side_axis = -1;
  const double oc[2] = {o.x, o.y}, dc[2] = {d.x, d.y};
  for (int a = 0; a < 2; ++a) {
    double t = kInf;
    if (dc[a] > 0.0) t = (w - oc[a]) / dc[a];
    if (dc[a] < 0.0) t = -oc[a] / dc[a];
    t = std::max(t, 0.0);
    if (t < t_side) {
      t_side = t;
      side_axis = a;
    }
  }
  // Escape through the empty ambient above the top surface or the backing below the bottom.
  double t_escape = kInf;
  if (medium == 0 && d.z > 0.0) t_escape = std::max(0.0, (top_z_ - o.z) / d.z);
  if (medium == surfaces_.back().lower && medium > 0 && d.z < 0.0) {
    t_escape = std::max(0.0, (bottom_z_ - o.z) / d.z);
  }
  const double t_limit = std::min(t_side, t_escape);

  Event ev;
  if (t_limit > 0.0) {
    QueryContext ctx;
    rtcInitIntersectContext(&ctx.base);
    ctx.base.filter = &Filter;
    ctx.surfaces = &surfaces_;
    ctx.surface_of_geometry = &embree_->surface_of_geometry;
    ctx.origin = o;
    ctx.dir = d;
    ctx.medium = medium;
    RTCRayHit rh;
    rh.ray.org_x = static_cast<float>(o.x);
    rh.ray.org_y = static_cast<float>(o.y);
    rh.ray.org_z = static_cast<float>(o.z);
    rh.ray.dir_x = static_cast<float>(d.x);
    rh.ray.dir_y = static_cast<float>(d.y);
    rh.ray.dir_z = static_cast<float>(d.z);
    rh.ray.tnear = 0.0f;
    // Generous in float; the double comparison below decides.
    rh.ray.tfar = t_limit == kInf ? std::numeric_limits<float>::infinity()
                                  : static_cast<float>(t_limit * (1.0 + 1e-5) + 1e-3);
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(embree_->scene.get(), &ctx.base, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID &&
        rh.hit.geomID < embree_->surface_of_geometry.size()) {
      const int s = embree_->surface_of_geometry[rh.hit.geomID];
      const double t = ExactDistance(surfaces_[s], o, d);  // refine in double
      if (t <= t_limit) {
        ev.kind = Event::Kind::kSurface;
        ev.surface = s;
        ev.distance = t;
        ev.point = o + t * d;
        ev.point.z = surfaces_[s].z_um;  // exactly on the plane: the next query starts there
        ev.point.x = std::clamp(ev.point.x, 0.0, w);
        ev.point.y = std::clamp(ev.point.y, 0.0, w);
        return ev;
      }
    }
  }
  if (t_escape <= t_side) {
    ev.kind = Event::Kind::kEscape;
    ev.distance = t_escape;
    ev.point = o + t_escape * d;
    return ev;
  }
  if (t_side == kInf) return ev;  // kMiss
  ev.kind = Event::Kind::kSide;
  ev.distance = t_side;
  Vec3 p = o + t_side * d;
  double pc[2] = {p.x, p.y};
  double shift[2] = {0.0, 0.0};
  for (int a = 0; a < 2; ++a) {
    // The wall that stopped the ray, or (at a corner) the other one it reached too.
    const bool at_hi = dc[a] > 0.0 && (a == side_axis || pc[a] >= w);
    const bool at_lo = dc[a] < 0.0 && (a == side_axis || pc[a] <= 0.0);
    if (at_hi) {
      pc[a] = 0.0;
      shift[a] = w;
    } else if (at_lo) {
      pc[a] = w;
      shift[a] = -w;
    } else {
      pc[a] = std::clamp(pc[a], 0.0, w);
    }
  }
  ev.point = {pc[0], pc[1], p.z};
  ev.lattice_shift = {shift[0], shift[1], 0.0};
  return ev;
}

}  // namespace gonio::worker
