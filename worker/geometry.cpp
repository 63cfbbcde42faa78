// The one file that sees Embree. Everything else uses SampleGeometry (geometry.h).
//
// Precision: Embree intersects in float, where a 2 mm tile resolves ~1e-4 um -- far too coarse
// for a 50 nm film or for telling which side of a facet a ray starts on. So Embree only proposes
// candidates: the one Embree chooses, and every candidate whose fate float cannot tell safely
// (FloatDecides), is re-intersected in double against its exact primitive (plane,
// Moller-Trumbore triangle, sphere, platelet box) from the ray's double origin, and accepted only
// if the surface bounds the ray's medium and the ray arrives from that medium's side. The float
// ray starts a little behind the true origin (backup_), so a hit just ahead of the origin is
// never lost to float rounding; the double test discards what lies behind. Next asks the rough
// height fields apart from the rest of the scene, and only where a segment reaches them.
#include "geometry.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "fields.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"

namespace gonio::worker {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr uint64_t kContextMagic = 0x676f6e696f717279ULL;  // "gonioqry"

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

// What an Embree geometry id stands for.
struct GeomInfo {
  enum class Kind { kNone, kFlat, kRough, kSpheres, kPlatelets };
  Kind kind = Kind::kNone;
  int index = 0;       // surface index (kFlat, kRough) or first sphere / platelet
  int grid_cells = 0;  // kRough: cells per side of the Embree grid (n + 2, one overhang each way)
  // kRough and kSpheres (FloatDecides): the media either side (a sphere's outside is upper, and
  // no ray meets it from its inside through Embree), and the |cosine| between ray and float
  // normal above which float accepts an arrival from `upper`'s side or (kSpheres) rejects a back
  // hit; above 1: never.
  int upper = -1, lower = -1;
  double accept_cosine = 2.0, reject_cosine = 2.0;
};

// The scene's description the Embree callbacks read (they cannot see SampleGeometry's privates).
struct SceneData {
  const std::vector<Surface>* surfaces = nullptr;
  const std::vector<SphereSurface>* spheres = nullptr;
  const std::vector<PlateletBody>* platelets = nullptr;
  std::vector<GeomInfo> geoms;  // by Embree geometry id
};

// A candidate refined in double.
struct Refined {
  unsigned geom = RTC_INVALID_GEOMETRY_ID, prim = RTC_INVALID_GEOMETRY_ID;
  double t = kInf;
  Vec3 normal;
  int index = -1;  // surface, sphere or platelet
  int axis = 0, side = 0;
};

// The intersection context extended with the query (Embree passes our context pointer through
// unchanged, so the cast back is the documented way to carry user data).
struct QueryContext {
  RTCIntersectContext base;
  uint64_t magic = kContextMagic;
  bool raw = false;     // CastRaw: accept everything, as plain Embree would
  bool strict = false;  // refine every candidate (FloatDecides off): Next's second attempt
  const SceneData* scene = nullptr;
  Vec3 origin, dir;  // in double: the true origin (the float ray starts `backup` behind it)
  double backup = 0.0;
  int medium = 0;
  int left_sphere = -1;  // Next's argument
  // The last candidate accepted (Embree's closest so far), refined; geom is
  // RTC_INVALID_GEOMETRY_ID when float decided it and Next refines it afterwards.
  Refined best;
};

unsigned MediumBit(int medium) { return medium < 0 ? 0u : 1u << (medium & 31); }

// The medium test every surface applies: it must bound the ray's medium, and the ray must arrive
// from that medium's side (normal points into `upper`).
bool Crosses(int upper, int lower, const Vec3& normal, const Vec3& d, int medium) {
  const double dn = Dot(d, normal);
  if (medium == upper) return dn < 0.0;
  if (medium == lower) return dn > 0.0;
  return false;
}

// The exact triangles of one grid cell. `met` tells whether the ray meets either triangle at all
// (whatever its side and distance), so a rejection can be told from a float misplacement.
bool RefineRoughCell(const Surface& s, int i, int j, const QueryContext& q, double tolerance,
                     Refined* r, bool* met) {
  bool found = false;
  Vec3 v[4];
  s.rough->Corners(i, j, s.z_um, v);
  for (int half = 0; half < 2; ++half) {
    const Vec3 &a = v[half], &b = v[half == 0 ? 1 : 3], &c = v[2];
    double t, b1, b2;
    if (!RayTriangle(q.origin, q.dir, a, b, c, tolerance, &t, &b1, &b2)) continue;
    *met = true;
    if (!(t > 1e-12) || t >= r->t) continue;
    const Vec3 n = Normalize(Cross(b - a, c - a));
    if (!Crosses(s.upper, s.lower, n, q.dir, q.medium)) continue;
    r->t = t;
    r->normal = n;
    found = true;
  }
  return found;
}

// Refines a triangle, grid or sphere candidate; false rejects it.
bool Refine(const QueryContext& q, unsigned geom, unsigned prim, float u, float v, Refined* r) {
  const SceneData& sd = *q.scene;
  if (geom >= sd.geoms.size()) return false;
  const GeomInfo& g = sd.geoms[geom];
  r->geom = geom;
  r->prim = prim;
  r->t = kInf;
  switch (g.kind) {
    case GeomInfo::Kind::kFlat: {
      const Surface& s = (*sd.surfaces)[g.index];
      const Vec3 n(0.0, 0.0, 1.0);
      if (q.dir.z == 0.0 || !Crosses(s.upper, s.lower, n, q.dir, q.medium)) return false;
      const double t = (s.z_um - q.origin.z) / q.dir.z;
      if (!(t > 0.0)) return false;  // a ray starting on the plane does not hit it again
      r->t = t;
      r->normal = n;
      r->index = g.index;
      return true;
    }
    case GeomInfo::Kind::kRough: {
      const Surface& s = (*sd.surfaces)[g.index];
      if (s.upper != q.medium && s.lower != q.medium) return false;
      const int cells = g.grid_cells;
      const int i = std::clamp(static_cast<int>(std::floor(u * cells)), 0, cells - 1) - 1;
      const int j = std::clamp(static_cast<int>(std::floor(v * cells)), 0, cells - 1) - 1;
      r->index = g.index;
      bool met = false;
      if (RefineRoughCell(s, i, j, q, 0.0, r, &met)) return true;
      if (met) return false;  // the exact triangle is there and rejected (wrong side, behind)
      // Float put the hit in the cell next to the exact one, or on a shared edge.
      bool found = false;
      for (int di = -1; di <= 1; ++di) {
        for (int dj = -1; dj <= 1; ++dj) {
          found |= RefineRoughCell(s, i + di, j + dj, q, 1e-9, r, &met);
        }
      }
      return found;
    }
    case GeomInfo::Kind::kSpheres: {
      const int index = g.index + static_cast<int>(prim);
      const SphereSurface& sp = (*sd.spheres)[index];
      if (q.medium != sp.outside) return false;
      double t1, t2;
      if (!SphereRoots(q.origin, q.dir, sp.shape.center, sp.shape.radius, &t1, &t2)) return false;
      if (!(t1 > 1e-12)) return false;  // from outside only the entry counts
      r->t = t1;
      r->normal = (q.origin + q.dir * t1 - sp.shape.center) * (1.0 / sp.shape.radius);
      r->index = index;
      return true;
    }
    default:
      return false;
  }
}

// Whether float alone decides a sphere or rough-surface candidate, and how (*accept). Most
// candidates of a query are Embree's closer-so-far hits that a closer one replaces later, and
// refining each in double cost the tracer ~13% of its time (worker_throughput_bench). Float
// decides a candidate only far from what it cannot tell: the surface the ray starts on (met
// again within float's error of the backup distance), grazing incidence (the side, and whether
// the exact sphere inside the padded float one is met at all, turn on rounding), and a back hit
// of a sphere whose exact entry might lie just ahead of the origin (BuildScene's thresholds).
// Everywhere else Refine's double test decides, as it does for every candidate of a strict
// query. Float only rejects what Refine would reject; a candidate it accepts is refined once
// Embree has chosen it (Next), by the same Refine, so the result is the strict filter's bit for
// bit -- or, should that refinement reject it, Next asks again, strictly.
bool FloatDecides(const QueryContext& q, const GeomInfo& g, const RTCFilterFunctionNArguments* a,
                  unsigned i, bool* accept) {
  *accept = false;
  if (g.kind != GeomInfo::Kind::kSpheres && g.kind != GeomInfo::Kind::kRough) return false;
  if (q.medium != g.upper && q.medium != g.lower) return true;  // Refine's first test, exactly
  const unsigned n = a->N;
  // The float normal, oriented like the exact one: outwards for a sphere (Embree's sphere Ng is
  // the hit point minus the centre), upwards for a height field (whose every facet faces up
  // whatever Embree's winding).
  Vec3 ng(RTCHitN_Ng_x(a->hit, n, i), RTCHitN_Ng_y(a->hit, n, i), RTCHitN_Ng_z(a->hit, n, i));
  if (g.kind == GeomInfo::Kind::kRough && ng.z < 0.0) ng = -ng;
  // The cosine is dot / len; the tests below are multiplied through by len (no division).
  const double len = Length(ng), dot = Dot(q.dir, ng), abs_dot = std::abs(dot);
  if (!(len > 0.0)) return false;
  // The ray arrives from upper's side against the normal, from lower's along it (Crosses).
  const bool from_its_side = q.medium == g.upper ? dot < 0.0 : dot > 0.0;
  if (abs_dot < (from_its_side ? g.accept_cosine : g.reject_cosine) * len) return false;
  // The distance from the true origin errs by about backup's float error over |cosine|: decided
  // only beyond twice backup (1 + 1 / |cosine|) from it, so the surface the ray starts on never is.
  const double t = static_cast<double>(RTCRayN_tfar(a->ray, n, i)) - q.backup;
  if (!(t * abs_dot > 2.0 * q.backup * (abs_dot + len))) return false;
  *accept = from_its_side;
  return true;
}

void Filter(const RTCFilterFunctionNArguments* args) {
  auto* q = reinterpret_cast<QueryContext*>(args->context);
  if (q->magic != kContextMagic || q->raw) return;
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const unsigned geom = RTCHitN_geomID(args->hit, args->N, i);
    if (geom >= q->scene->geoms.size()) {
      args->valid[i] = 0;
      continue;
    }
    const GeomInfo& g = q->scene->geoms[geom];
    if (g.kind == GeomInfo::Kind::kSpheres &&
        g.index + static_cast<int>(RTCHitN_primID(args->hit, args->N, i)) == q->left_sphere) {
      args->valid[i] = 0;  // exactly: a sphere left outwards is not met again
      continue;
    }
    bool accept = false;
    if (!q->strict && FloatDecides(*q, g, args, i, &accept)) {
      if (accept) {
        q->best.geom = RTC_INVALID_GEOMETRY_ID;  // refined by Next once Embree has chosen
        // Most likely it will be: start loading the sphere's double record meanwhile.
        if (g.kind == GeomInfo::Kind::kSpheres) {
          __builtin_prefetch(
              &(*q->scene->spheres)[g.index + RTCHitN_primID(args->hit, args->N, i)]);
        }
      } else {
        args->valid[i] = 0;
      }
      continue;
    }
    Refined r;
    if (!Refine(*q, geom, RTCHitN_primID(args->hit, args->N, i), RTCHitN_u(args->hit, args->N, i),
                RTCHitN_v(args->hit, args->N, i), &r)) {
      args->valid[i] = 0;
      continue;
    }
    q->best = r;
  }
}

// Platelets are Embree user geometry: the box test itself runs in double (inclusions.h).
void PlateletBounds(const RTCBoundsFunctionArguments* args) {
  const auto* sd = static_cast<const SceneData*>(args->geometryUserPtr);
  // One user geometry holds every platelet: primitive i is platelet i.
  const PlateletInclusion& p = (*sd->platelets)[args->primID].shape;
  Vec3 lo(kInf, kInf, kInf), hi(-kInf, -kInf, -kInf);
  for (int c = 0; c < 8; ++c) {
    const Vec3 l((c & 1) ? p.half_width : -p.half_width, (c & 2) ? p.half_width : -p.half_width,
                 (c & 4) ? p.z[3] : p.z[0]);
    const Vec3 w = p.center + ToWorld(p, l);
    lo = {std::min(lo.x, w.x), std::min(lo.y, w.y), std::min(lo.z, w.z)};
    hi = {std::max(hi.x, w.x), std::max(hi.y, w.y), std::max(hi.z, w.z)};
  }
  const double pad =
      1e-3 + 1e-6 * (std::abs(p.center.x) + std::abs(p.center.y) + std::abs(p.center.z));
  RTCBounds* b = args->bounds_o;
  b->lower_x = static_cast<float>(lo.x - pad);
  b->lower_y = static_cast<float>(lo.y - pad);
  b->lower_z = static_cast<float>(lo.z - pad);
  b->upper_x = static_cast<float>(hi.x + pad);
  b->upper_y = static_cast<float>(hi.y + pad);
  b->upper_z = static_cast<float>(hi.z + pad);
}

void PlateletIntersect(const RTCIntersectFunctionNArguments* args) {
  auto* q = reinterpret_cast<QueryContext*>(args->context);
  const auto* sd = static_cast<const SceneData*>(args->geometryUserPtr);
  if (q->magic != kContextMagic) return;
  const int index = static_cast<int>(args->primID);
  const PlateletBody& body = (*sd->platelets)[index];
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    Vec3 o = q->origin, d = q->dir;
    double offset = q->backup;
    if (q->raw) {
      o = {RTCRayN_org_x(ray, args->N, i), RTCRayN_org_y(ray, args->N, i),
           RTCRayN_org_z(ray, args->N, i)};
      d = Normalize(Vec3(RTCRayN_dir_x(ray, args->N, i), RTCRayN_dir_y(ray, args->N, i),
                         RTCRayN_dir_z(ray, args->N, i)));
      offset = 0.0;
    } else if (q->medium != body.matrix) {
      continue;
    }
    double t;
    int axis, side;
    if (!PlateletEntry(body.shape, o, d, &t, &axis, &side)) continue;
    const float te = static_cast<float>(t + offset);
    if (te <= RTCRayN_tnear(ray, args->N, i) || te >= RTCRayN_tfar(ray, args->N, i)) continue;
    RTCRayN_tfar(ray, args->N, i) = te;
    const Vec3 n = axis == 0 ? body.shape.u : axis == 1 ? body.shape.v : body.shape.n;
    RTCHitN_Ng_x(hit, args->N, i) = static_cast<float>(n.x * side);
    RTCHitN_Ng_y(hit, args->N, i) = static_cast<float>(n.y * side);
    RTCHitN_Ng_z(hit, args->N, i) = static_cast<float>(n.z * side);
    RTCHitN_u(hit, args->N, i) = 0.0f;
    RTCHitN_v(hit, args->N, i) = 0.0f;
    RTCHitN_primID(hit, args->N, i) = args->primID;
    RTCHitN_geomID(hit, args->N, i) = args->geomID;
    RTCHitN_instID(hit, args->N, i, 0) = args->context->instID[0];
    if (!q->raw) {
      q->best.geom = args->geomID;
      q->best.prim = args->primID;
      q->best.t = t;
      q->best.index = index;
      q->best.axis = axis;
      q->best.side = side;
    }
  }
}

}  // namespace

struct SampleGeometry::Embree {
  // Declared first so it outlives the device whose callback points at it.
  std::unique_ptr<ErrorSink> errors = std::make_unique<ErrorSink>();
  SceneData data;
  Device device;
  // The geometries in two parts: the rough height fields, and the body -- everything else. Next
  // asks the body first, then the rough fields only if the segment up to the body's hit reaches
  // their height range (Next says why). Null when the material has no rough field, or nothing
  // else: then `whole` is the one scene.
  Scene body, rough;
  unsigned body_mask = 0, rough_mask = 0;  // OR of the parts' geometry masks
  // Every geometry in one scene, by the same ids (so the filter's lookup holds in every scene):
  // for strict queries and CastRaw. Built on first use when the parts exist (Whole), since no
  // worker needs it and it would double the BVHs' memory and build time.
  std::vector<GeometryHandle> geometries;  // by id
  Scene whole;
  std::once_flag whole_once;

  static Scene NewScene(RTCDevice device) {
    Scene scene(rtcNewScene(device));
    if (scene) {
      rtcSetSceneFlags(scene.get(),
                       static_cast<RTCSceneFlags>(RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION |
                                                  RTC_SCENE_FLAG_ROBUST));
    }
    return scene;
  }
  RTCScene Whole() {
    std::call_once(whole_once, [this] {
      if (whole) return;
      whole = NewScene(device.get());
      if (!whole) return;  // the error callback has recorded why
      for (size_t id = 0; id < geometries.size(); ++id) {
        if (geometries[id]) {
          rtcAttachGeometryByID(whole.get(), geometries[id].get(), static_cast<unsigned>(id));
        }
      }
      rtcCommitScene(whole.get());
    });
    return whole.get();
  }
};

namespace {

// The closest candidate of `scene` the filter accepts, refined in double (its geom and prim
// Embree's), among distances up to `t_to` from the true origin (generous in float; the caller
// compares in double); false if none. Float decides what it can (FloatDecides) unless `strict`;
// should the refinement of the candidate Embree chose then reject it, the query runs again with
// every candidate refined.
bool Closest(RTCScene scene, const SceneData& data, const Vec3& o, const Vec3& d, int medium,
             int left_sphere, double backup, bool strict, double t_to, Refined* out) {
  for (int attempt = strict ? 1 : 0; attempt < 2; ++attempt) {
    QueryContext ctx;
    rtcInitIntersectContext(&ctx.base);
    ctx.strict = attempt == 1;
    ctx.base.filter = &Filter;
    ctx.scene = &data;
    ctx.origin = o;
    ctx.dir = d;
    ctx.medium = medium;
    ctx.left_sphere = left_sphere;
    ctx.backup = backup;
    RTCRayHit rh;
    rh.ray.org_x = static_cast<float>(o.x - backup * d.x);
    rh.ray.org_y = static_cast<float>(o.y - backup * d.y);
    rh.ray.org_z = static_cast<float>(o.z - backup * d.z);
    rh.ray.dir_x = static_cast<float>(d.x);
    rh.ray.dir_y = static_cast<float>(d.y);
    rh.ray.dir_z = static_cast<float>(d.z);
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = t_to == kInf ? std::numeric_limits<float>::infinity()
                               : static_cast<float>((t_to + backup) * (1.0 + 1e-5) + 1e-3);
    rh.ray.time = 0.0f;
    rh.ray.mask = MediumBit(medium);
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ctx.base, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    Refined r = ctx.best;
    const bool stale = r.geom != rh.hit.geomID || r.prim != rh.hit.primID;
    if (stale && !Refine(ctx, rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, &r)) {
      if (!ctx.strict) continue;
      return false;
    }
    *out = r;
    return true;
  }
  return false;
}

}  // namespace

SampleGeometry::~SampleGeometry() = default;

absl::Status SampleGeometry::status() const { return embree_->errors->status(); }

absl::StatusOr<std::unique_ptr<SampleGeometry>> SampleGeometry::Build(
    const proto::Material& material) {
  std::unique_ptr<SampleGeometry> g(new SampleGeometry());
  const int layers = material.layers_size();
  const bool lambertian = material.backing().kind() == proto::Backing::LAMBERTIAN;
  g->tile_width_ = proto::TileWidthUm(material);
  g->periodic_ = material.sides() == proto::Material::TILE;
  const double w = g->tile_width_;

  // Media: ambient, layers, backing half-space, sphere interiors.
  g->media_.push_back({proto::AmbientIndex(material), nullptr, false});
  for (int k = 0; k < layers; ++k) {
    const proto::Layer& l = material.layers(k);
    g->media_.push_back(
        {proto::LayerIndex(l), l.absorption().value_size() > 0 ? &l.absorption() : nullptr, false});
  }
  if (!lambertian) {
    g->backing_medium_ = static_cast<int>(g->media_.size());
    g->media_.push_back({proto::BackingIndex(material), nullptr,
                         material.backing().kind() == proto::Backing::BLACK});
  }

  // Layer boundaries, rough where the layer's top says so.
  double z = 0.0;
  for (int k = 0; k <= layers; ++k) {
    Surface s;
    s.z_um = z;
    s.upper = k;
    s.lower = (k == layers && lambertian) ? -1 : k + 1;
    s.kind = (k == layers && lambertian) ? Surface::Kind::kLambertian : Surface::Kind::kFresnel;
    if (k < layers && material.layers(k).top().has_gaussian() &&
        material.layers(k).top().gaussian().rms_height_um() > 0.0) {
      const proto::GaussianRough& gr = material.layers(k).top().gaussian();
      const uint64_t seed = gr.seed() != 0 ? gr.seed() : MixSeed(0x9e3779b97f4a7c15ULL, k);
      g->fields_.push_back(std::make_unique<HeightField>(
          HeightField::Gaussian(gr.rms_height_um(), gr.correlation_length_um(), w, seed)));
      s.rough = g->fields_.back().get();
    }
    g->surfaces_.push_back(s);
    if (k < layers) z -= proto::LayerThicknessUm(material.layers(k));
  }
  const Surface& top = g->surfaces_.front();
  g->top_z_ = top.z_um + (top.rough ? top.rough->max() : 0.0);
  g->bottom_z_ = g->surfaces_.back().z_um;
  g->backup_ = 1e-3 + 1e-6 * (w + std::abs(g->bottom_z_));

  for (int k = 0; k < layers; ++k) {
    const Surface &a = g->surfaces_[k], &b = g->surfaces_[k + 1];
    LayerBounds bounds{a.z_um, b.z_um, a.rough, b.rough};
    const double top_min = a.z_um + (a.rough ? a.rough->min() : 0.0);
    const double bottom_max = b.z_um + (b.rough ? b.rough->max() : 0.0);
    const proto::Layer& layer = material.layers(k);
    const std::string f = absl::StrCat("layers[", k, "]");
    if (top_min - bottom_max <= kInclusionGapUm) {
      return absl::InvalidArgumentError(absl::StrCat(
          f, layer.has_optical_thickness_nm() ? ".optical_thickness_nm" : ".thickness_um",
          ": the layer (", proto::LayerThicknessUm(layer),
          " um) is thinner than the height range of its rough interfaces (", a.z_um - top_min,
          " um below its top, ", bottom_max - b.z_um, " um above its bottom)"));
    }
    std::vector<SphereInclusion> spheres;
    if (layer.has_spheres()) {
      absl::StatusOr<std::vector<SphereInclusion>> placed =
          PlaceSpheres(layer.spheres(), bounds, w, g->periodic_, f + ".spheres");
      if (!placed.ok()) return placed.status();
      spheres = *std::move(placed);
      const int inside = static_cast<int>(g->media_.size());
      const proto::Spectrum& alpha = layer.spheres().absorption();
      g->media_.push_back(
          {proto::SpheresIndex(layer.spheres()), alpha.value_size() > 0 ? &alpha : nullptr, false});
      for (const SphereInclusion& s : spheres) {
        const Vec3 r(s.radius, s.radius, s.radius);
        const std::vector<Vec3> offsets =
            g->periodic_ ? PeriodicOffsets(s.center - r, s.center + r, w) : std::vector<Vec3>{{}};
        for (const Vec3& off : offsets) {
          g->spheres_.push_back({{s.center + off, s.radius}, k + 1, inside});
        }
      }
    }
    if (layer.has_platelets()) {
      const proto::Platelets& spec = layer.platelets();
      absl::StatusOr<std::vector<PlateletInclusion>> placed =
          PlacePlatelets(spec, bounds, w, g->periodic_, spheres, f + ".platelets");
      if (!placed.ok()) return placed.status();
      const PlateletIndices indices{proto::LayerIndex(layer), proto::CoatingIndex(spec),
                                    proto::MicaIndex(spec)};
      for (const PlateletInclusion& p : *placed) {
        const double reach = std::sqrt(2.0) * p.half_width + p.z[3];
        const Vec3 r(reach, reach, reach);
        const std::vector<Vec3> offsets =
            g->periodic_ ? PeriodicOffsets(p.center - r, p.center + r, w) : std::vector<Vec3>{{}};
        for (const Vec3& off : offsets) {
          PlateletBody body{p, k + 1, indices};
          body.shape.center += off;
          g->platelets_.push_back(body);
        }
      }
    }
    if (layer.has_flakes()) {
      // Placed as platelets of no coating and one thickness (inclusions.h), so they keep clear
      // of everything as the mica platelets do.
      const proto::Flakes& fl = layer.flakes();
      proto::Platelets spec;
      spec.set_width_um(fl.width_um());
      spec.set_coating_index(1.0);
      spec.set_mica_min_thickness_nm(fl.thickness_um() * 1000.0);
      spec.set_mica_max_thickness_nm(fl.thickness_um() * 1000.0);
      spec.set_tilt_sigma_deg(fl.tilt_sigma_deg());
      if (fl.has_count()) spec.set_count(fl.count());
      if (fl.has_volume_fraction()) spec.set_volume_fraction(fl.volume_fraction());
      spec.set_seed(fl.seed());
      absl::StatusOr<std::vector<PlateletInclusion>> placed =
          PlacePlatelets(spec, bounds, w, g->periodic_, spheres, f + ".flakes");
      if (!placed.ok()) return placed.status();
      const int metal = static_cast<int>(g->media_.size());
      g->media_.push_back(
          {proto::EvaluateIndex(fl.refractive_index(), proto::kReferenceWavelengthNm).n, nullptr,
           false});
      const PlateletIndices indices{proto::LayerIndex(layer), 1.0, 1.0};
      for (const PlateletInclusion& p : *placed) {
        const double reach = std::sqrt(2.0) * p.half_width + p.z[3];
        const Vec3 r(reach, reach, reach);
        const std::vector<Vec3> offsets =
            g->periodic_ ? PeriodicOffsets(p.center - r, p.center + r, w) : std::vector<Vec3>{{}};
        for (const Vec3& off : offsets) {
          PlateletBody body{p, k + 1, indices, metal};
          body.shape.center += off;
          g->platelets_.push_back(body);
        }
      }
    }
  }
  if (absl::Status s = g->BuildScene(); !s.ok()) return s;
  return g;
}

absl::Status SampleGeometry::BuildScene() {
  embree_ = std::make_unique<Embree>();
  Embree& e = *embree_;
  e.data.surfaces = &surfaces_;
  e.data.spheres = &spheres_;
  e.data.platelets = &platelets_;
  e.device = Device(rtcNewDevice("verbose=0"));
  if (!e.device) {
    return absl::InternalError(absl::StrCat("embree: cannot create device (error ",
                                            static_cast<int>(rtcGetDeviceError(nullptr)), ")"));
  }
  rtcSetDeviceErrorFunction(e.device.get(), &ErrorSink::Callback, e.errors.get());
  if (!rtcGetDeviceProperty(e.device.get(), RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED)) {
    return absl::FailedPreconditionError("embree: built without filter function support");
  }
  // The parts Next queries (SampleGeometry::Embree), when the material has both; else the
  // whole scene at once.
  const bool any_rough = std::any_of(surfaces_.begin(), surfaces_.end(),
                                     [](const Surface& s) { return s.rough != nullptr; });
  const bool any_body = !spheres_.empty() || !platelets_.empty() ||
                        std::any_of(surfaces_.begin(), surfaces_.end(),
                                    [](const Surface& s) { return s.rough == nullptr; });
  std::vector<Scene*> scenes = {&e.whole};
  if (any_rough && any_body) scenes = {&e.body, &e.rough};
  for (Scene* scene : scenes) {
    *scene = Embree::NewScene(e.device.get());
    if (!*scene) {
      return e.errors->status().ok() ? absl::InternalError("embree: no scene") : e.errors->status();
    }
  }
  auto attach = [&](GeometryHandle geom, GeomInfo info, unsigned mask) -> bool {
    rtcSetGeometryMask(geom.get(), mask);
    rtcCommitGeometry(geom.get());
    const unsigned id = static_cast<unsigned>(e.geometries.size());
    if (e.body) {
      const bool rough = info.kind == GeomInfo::Kind::kRough;
      rtcAttachGeometryByID(rough ? e.rough.get() : e.body.get(), geom.get(), id);
      (rough ? e.rough_mask : e.body_mask) |= mask;
    } else {
      rtcAttachGeometryByID(e.whole.get(), geom.get(), id);
    }
    if (!e.errors->status().ok()) return false;
    e.geometries.push_back(std::move(geom));
    e.data.geoms.push_back(info);
    return true;
  };

  const double w = tile_width_, m = 0.01 * w;
  for (size_t i = 0; i < surfaces_.size(); ++i) {
    const Surface& s = surfaces_[i];
    const unsigned mask = MediumBit(s.upper) | MediumBit(s.lower);
    if (!s.rough) {
      // Two triangles, overhanging the tile by a margin so a hit right at a side wall is never
      // missed in float; whether it counts is decided in double against the wall.
      GeometryHandle geom(rtcNewGeometry(e.device.get(), RTC_GEOMETRY_TYPE_TRIANGLE));
      if (!geom) break;
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
          geom.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
      auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          geom.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 2));
      if (!v || !idx) break;
      const float zf = static_cast<float>(s.z_um);
      const float lo = static_cast<float>(-m), hi = static_cast<float>(w + m);
      const float verts[12] = {lo, lo, zf, hi, lo, zf, hi, hi, zf, lo, hi, zf};
      std::copy(verts, verts + 12, v);
      const unsigned tris[6] = {0, 1, 2, 0, 2, 3};
      std::copy(tris, tris + 6, idx);
      if (!attach(std::move(geom), {GeomInfo::Kind::kFlat, static_cast<int>(i), 0}, mask)) break;
      continue;
    }
    // A rough field as an Embree grid (a fifth of the memory of a triangle mesh, and the same
    // triangulation as HeightField's), one overhang cell beyond each side wall.
    const HeightField& f = *s.rough;
    const int n = f.n(), side = n + 3;
    GeometryHandle geom(rtcNewGeometry(e.device.get(), RTC_GEOMETRY_TYPE_GRID));
    if (!geom) break;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom.get(), RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                          static_cast<size_t>(side) * side));
    auto* grid = static_cast<RTCGrid*>(rtcSetNewGeometryBuffer(
        geom.get(), RTC_BUFFER_TYPE_GRID, 0, RTC_FORMAT_GRID, sizeof(RTCGrid), 1));
    if (!v || !grid) break;
    for (int b = 0; b < side; ++b) {
      for (int a = 0; a < side; ++a) {
        float* p = v + 3 * (static_cast<size_t>(b) * side + a);
        p[0] = static_cast<float>((a - 1) * f.spacing());
        p[1] = static_cast<float>((b - 1) * f.spacing());
        p[2] = static_cast<float>(s.z_um + f.at(a - 1, b - 1));
      }
    }
    grid->startVertexID = 0;
    grid->stride = static_cast<unsigned>(side);
    grid->width = static_cast<unsigned short>(side);
    grid->height = static_cast<unsigned short>(side);
    GeomInfo info{GeomInfo::Kind::kRough, static_cast<int>(i), side - 1, s.upper, s.lower};
    // The float facet's normal errs by ~a float ulp of the tile (1e-4 um at 2 mm) over a grid
    // spacing (~2 um): 5e-5 rad, 200 times less than this. Float never rejects a facet
    // (FloatDecides): near a cell's edge the exact hit may lie in the next cell, facing otherwise.
    info.accept_cosine = 1e-2;
    if (!attach(std::move(geom), info, mask)) break;
  }

  // Spheres: one native Embree point geometry per layer, radii padded a little so float never
  // misses what double would hit.
  for (size_t first = 0; first < spheres_.size();) {
    size_t last = first;
    while (last < spheres_.size() && spheres_[last].outside == spheres_[first].outside) ++last;
    GeometryHandle geom(rtcNewGeometry(e.device.get(), RTC_GEOMETRY_TYPE_SPHERE_POINT));
    if (!geom) break;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), last - first));
    if (!v) break;
    for (size_t i = first; i < last; ++i) {
      const SphereInclusion& s = spheres_[i].shape;
      float* p = v + 4 * (i - first);
      p[0] = static_cast<float>(s.center.x);
      p[1] = static_cast<float>(s.center.y);
      p[2] = static_cast<float>(s.center.z);
      p[3] = static_cast<float>(s.radius * (1.0 + 1e-6) + 1e-3);
    }
    // FloatDecides's thresholds. The float sphere is the exact one padded by pad = r 1e-6 + 1e-3
    // (and float's rounding, ~1e-7 r): a ray meeting it at |cosine| c passes the centre at
    // r_pad sqrt(1 - c^2), inside the exact sphere (less 2e-3 um for rounding) for c above
    // accept; the smallest sphere decides. A back hit means the padded entry lies behind the
    // float origin; the exact entry is then at most pad / c - backup ahead of the true origin,
    // behind it for c above reject = 2 pad / backup; the largest sphere decides.
    double r_min = kInf, r_max = 0.0;
    for (size_t i = first; i < last; ++i) {
      r_min = std::min(r_min, spheres_[i].shape.radius);
      r_max = std::max(r_max, spheres_[i].shape.radius);
    }
    GeomInfo info{GeomInfo::Kind::kSpheres, static_cast<int>(first), 0, spheres_[first].outside};
    const double pad_min = r_min * 2e-6 + 1e-3, inner = r_min - 2e-3;
    if (inner > 0.0) {
      const double ratio = inner / (r_min + pad_min);
      info.accept_cosine = std::sqrt(std::max(0.0, 1.0 - ratio * ratio)) + 1e-2;
    }
    info.reject_cosine = 2.0 * (r_max * 2e-6 + 1e-3) / backup_;
    if (!attach(std::move(geom), info, MediumBit(spheres_[first].outside))) break;
    first = last;
  }

  if (!platelets_.empty()) {
    GeometryHandle geom(rtcNewGeometry(e.device.get(), RTC_GEOMETRY_TYPE_USER));
    if (geom) {
      rtcSetGeometryUserPrimitiveCount(geom.get(), static_cast<unsigned>(platelets_.size()));
      rtcSetGeometryUserData(geom.get(), &e.data);
      rtcSetGeometryBoundsFunction(geom.get(), &PlateletBounds, &e.data);
      rtcSetGeometryIntersectFunction(geom.get(), &PlateletIntersect);
      unsigned mask = 0;
      for (const PlateletBody& p : platelets_) mask |= MediumBit(p.matrix);
      attach(std::move(geom), {GeomInfo::Kind::kPlatelets, 0, 0}, mask);
    }
  }
  for (const Scene* scene : {&e.whole, &e.body, &e.rough}) {
    if (*scene) rtcCommitScene(scene->get());
  }
  return e.errors->status();
}

void SampleGeometry::Wrap(Vec3* p, Vec3* shift) const {
  if (!periodic_) return;
  const double w = tile_width_;
  const double fx = std::floor(p->x / w), fy = std::floor(p->y / w);
  if (fx != 0.0) {
    p->x -= fx * w;
    shift->x += fx * w;
  }
  if (fy != 0.0) {
    p->y -= fy * w;
    shift->y += fy * w;
  }
  p->x = std::clamp(p->x, 0.0, w);
  p->y = std::clamp(p->y, 0.0, w);
}

Event SampleGeometry::Next(const Vec3& o, const Vec3& d, int medium, int instance,
                           int left_sphere) const {
  Event ev;
  const double w = tile_width_;
  if (instance >= 0) {
    // Inside a sphere only its own far side can come next (spheres never overlap), so no BVH
    // query: the exit root in double, on the image the ray entered (it may lie beyond the tile).
    // The point is not wrapped (see Event::point).
    const SphereSurface& sp = spheres_[instance];
    double t1, t2;
    if (!SphereRoots(o, d, sp.shape.center, sp.shape.radius, &t1, &t2) || !(t2 > 0.0)) return ev;
    ev.kind = Event::Kind::kSurface;
    ev.distance = t2;
    ev.point = o + d * t2;
    ev.normal = (ev.point - sp.shape.center) * (1.0 / sp.shape.radius);
    ev.upper = sp.outside;
    ev.lower = sp.inside;
    ev.lower_instance = instance;
    return ev;  // unwrapped: a reflected ray stays inside this image (the tracer wraps exits)
  }
  // Side walls, in double.
  double t_side = kInf;
  int side_axis = -1;
  const double oc[2] = {o.x, o.y}, dc[2] = {d.x, d.y};
  for (int a = 0; a < 2; ++a) {
    // The wall ahead, chosen without a branch: the sign of a scattered ray's direction is a coin
    // toss, and the mispredicted branches cost a third of this function's own time.
    const double wall = w * static_cast<double>(dc[a] > 0.0);
    double t = dc[a] != 0.0 ? (wall - oc[a]) / dc[a] : kInf;
    t = std::max(t, 0.0);
    if (t < t_side) {
      t_side = t;
      side_axis = a;
    }
  }
  // Escape through the empty ambient above the top surface or the backing below the bottom.
  double t_escape = kInf;
  if (medium == 0 && d.z > 0.0) t_escape = std::max(0.0, (top_z_ - o.z) / d.z);
  if (medium == backing_medium_ && medium > 0 && d.z < 0.0) {
    t_escape = std::max(0.0, (bottom_z_ - o.z) / d.z);
  }
  // A ray of an inner medium outside the sample (it slipped through a surface by rounding)
  // would wrap around the tile for ever: it cannot be traced.
  if ((medium != 0 && o.z > top_z_ + backup_ && d.z >= 0.0) ||
      (medium != backing_medium_ && o.z < bottom_z_ - backup_ && d.z <= 0.0)) {
    return ev;
  }
  const double t_limit = std::min(t_side, t_escape);

  // The closest surface, sphere or platelet within t_limit. Float decides most candidates
  // (FloatDecides, unless strict_queries_); the query runs again strictly should it misjudge.
  const Embree& e = *embree_;
  Refined hit;
  bool found = false;
  if (t_limit > 0.0 && (strict_queries_ || !e.body)) {
    found = Closest(embree_->Whole(), e.data, o, d, medium, strict_queries_ ? -1 : left_sphere,
                    backup_, strict_queries_, t_limit, &hit);
  } else if (t_limit > 0.0) {
    // In two parts, the body (spheres, platelets, flat boundaries) and then the rough fields
    // (issue 9: the height fields were ~45% of raw Embree's time on worker_throughput_bench's
    // segments). Most segments in a paint run from one sphere to the next, far below or above
    // the band of heights a rough field spans, where no facet can be met: the fields are asked
    // only when the segment up to the body's hit (exactly, in double) reaches such a band, and
    // then no farther than that hit. The exact facets lie within the field's height range (the
    // convex hull of its grid heights), and inclusions keep kInclusionGapUm from interfaces, so
    // the closer of the two answers is the one query's of the whole scene.
    const unsigned bit = MediumBit(medium);
    if (bit & e.body_mask) {
      found =
          Closest(e.body.get(), e.data, o, d, medium, left_sphere, backup_, false, t_limit, &hit);
    }
    const double t_end = found ? std::min(hit.t, t_limit) : t_limit;
    bool reaches = false;
    if (bit & e.rough_mask) {
      const double z_end = d.z == 0.0 ? o.z : o.z + d.z * t_end;  // t_end may be infinite
      const double z_lo = std::min(o.z, z_end) - backup_, z_hi = std::max(o.z, z_end) + backup_;
      for (const Surface& s : surfaces_) {
        reaches |= s.rough != nullptr && (s.upper == medium || s.lower == medium) &&
                   z_lo <= s.z_um + s.rough->max() && z_hi >= s.z_um + s.rough->min();
      }
    }
    Refined facet;
    if (reaches &&
        Closest(e.rough.get(), e.data, o, d, medium, -1, backup_, false, t_end, &facet) &&
        (!found || facet.t < hit.t)) {
      hit = facet;
      found = true;
    }
  }
  if (found && hit.t <= t_limit) {
    const GeomInfo::Kind kind = e.data.geoms[hit.geom].kind;
    const Refined& r = hit;
    ev.distance = r.t;
    ev.point = o + d * r.t;
    ev.point.x = std::clamp(ev.point.x, 0.0, w);
    ev.point.y = std::clamp(ev.point.y, 0.0, w);
    if (kind == GeomInfo::Kind::kPlatelets) {
      ev.kind = Event::Kind::kPlatelet;
      ev.platelet = r.index;
      ev.axis = r.axis;
      ev.side = r.side;
      ev.point = o + d * r.t;  // on the box; the platelet tracer snaps it to the face
      return ev;
    }
    ev.kind = Event::Kind::kSurface;
    ev.normal = r.normal;
    if (kind == GeomInfo::Kind::kSpheres) {
      const SphereSurface& sp = spheres_[r.index];
      ev.upper = sp.outside;
      ev.lower = sp.inside;
      ev.lower_instance = r.index;
      return ev;
    }
    const Surface& s = surfaces_[r.index];
    ev.surface = r.index;
    ev.upper = s.upper;
    ev.lower = s.lower;
    ev.lambertian = s.kind == Surface::Kind::kLambertian;
    ev.planar = s.rough == nullptr;
    if (ev.planar) ev.point.z = s.z_um;  // exactly on the plane: the next query starts there
    return ev;
  }
  if (t_escape <= t_side) {
    ev.kind = Event::Kind::kEscape;
    ev.distance = t_escape;
    ev.point = o + d * t_escape;
    return ev;
  }
  if (t_side == kInf) return ev;  // kMiss
  ev.kind = Event::Kind::kSide;
  ev.distance = t_side;
  Vec3 p = o + d * t_side;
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

uint64_t SampleGeometry::CastRaw(const std::vector<float>& rays) const {
  QueryContext ctx;
  rtcInitIntersectContext(&ctx.base);
  ctx.raw = true;
  ctx.scene = &embree_->data;
  const RTCScene whole = embree_->Whole();
  uint64_t hits = 0;
  for (size_t i = 0; i + 6 <= rays.size(); i += 6) {
    RTCRayHit rh;
    rh.ray.org_x = rays[i];
    rh.ray.org_y = rays[i + 1];
    rh.ray.org_z = rays[i + 2];
    rh.ray.dir_x = rays[i + 3];
    rh.ray.dir_y = rays[i + 4];
    rh.ray.dir_z = rays[i + 5];
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(whole, &ctx.base, &rh);
    hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  }
  return hits;
}

}  // namespace gonio::worker
