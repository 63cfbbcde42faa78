#include "gonio/render/scenes.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace gonio::render {
namespace {

// Two unit vectors completing `axis` (unit) to an orthonormal basis.
void Basis(const Vec3& axis, Vec3* a1, Vec3* a2) {
  const Vec3 helper = std::abs(axis.z) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
  *a1 = Normalize(Cross(helper, axis));
  *a2 = Cross(axis, *a1);
}

std::vector<double> Flat(const std::vector<proto::WavelengthBin>& bins, double v) {
  return std::vector<double>(bins.size(), v);
}

Object MeshObject(Mesh mesh, int material) {
  Object o;
  o.kind = Object::Kind::kMesh;
  o.mesh = std::move(mesh);
  o.material = material;
  return o;
}

Object SphereObject(const Vec3& centre, double radius, int material) {
  Object o;
  o.kind = Object::Kind::kSphere;
  o.centre = centre;
  o.radius = radius;
  o.material = material;
  return o;
}

// The grey floor of the scenes: reflectance 0.4 in every bin.
constexpr double kGround = 0.4;

}  // namespace

Mesh TorusMesh(const Vec3& centre, const Vec3& axis_in, double major, double minor, int nu,
               int nv) {
  Mesh m;
  const Vec3 axis = Normalize(axis_in);
  Vec3 a1, a2;
  Basis(axis, &a1, &a2);
  for (int i = 0; i < nu; ++i) {
    const double u = 2 * kPi * i / nu;
    const Vec3 radial = a1 * std::cos(u) + a2 * std::sin(u);
    for (int j = 0; j < nv; ++j) {
      const double v = 2 * kPi * j / nv;
      const Vec3 n = radial * std::cos(v) + axis * std::sin(v);
      m.positions.push_back(centre + radial * major + n * minor);
      m.normals.push_back(n);
    }
  }
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const uint32_t a = i * nv + j, b = i * nv + (j + 1) % nv, c = ((i + 1) % nu) * nv + j,
                     d = ((i + 1) % nu) * nv + (j + 1) % nv;
      m.triangles.push_back({a, c, d});
      m.triangles.push_back({a, d, b});
    }
  }
  return m;
}

Mesh QuadMesh(const Vec3& corner, const Vec3& u, const Vec3& v) {
  Mesh m;
  const Vec3 n = Normalize(Cross(u, v));
  m.positions = {corner, corner + u, corner + u + v, corner + v};
  m.normals = {n, n, n, n};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

Mesh LensMesh(const Vec3& centre, const Vec3& axis_in, double radius, double curvature, int rings,
              int segments) {
  Mesh m;
  const Vec3 axis = Normalize(axis_in);
  Vec3 a1, a2;
  Basis(axis, &a1, &a2);
  const Vec3 sphere_centre = centre - axis * curvature;
  m.positions.push_back(centre);
  m.normals.push_back(axis);
  for (int k = 1; k <= rings; ++k) {
    const double r = radius * k / rings;
    const double sag = curvature - std::sqrt(std::max(0.0, curvature * curvature - r * r));
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * kPi * s / segments;
      const Vec3 p = centre + (a1 * std::cos(phi) + a2 * std::sin(phi)) * r - axis * sag;
      m.positions.push_back(p);
      m.normals.push_back(Normalize(p - sphere_centre));
    }
  }
  for (int s = 0; s < segments; ++s) {
    m.triangles.push_back({0, uint32_t(1 + s), uint32_t(1 + (s + 1) % segments)});
  }
  for (int k = 1; k < rings; ++k) {
    const uint32_t in = 1 + (k - 1) * segments, out = 1 + k * segments;
    for (int s = 0; s < segments; ++s) {
      const uint32_t s1 = (s + 1) % segments;
      m.triangles.push_back({in + s, out + s, out + s1});
      m.triangles.push_back({in + s, out + s1, in + s1});
    }
  }
  return m;
}

std::vector<RectLight> WindowLight(const Vec3& centre, const Vec3& towards, double width,
                                   double height, double bar, const std::vector<double>& radiance) {
  const Vec3 f = Normalize(towards - centre);
  Vec3 up(0, 0, 1);
  if (std::abs(Dot(up, f)) > 0.99) up = Vec3(0, 1, 0);
  const Vec3 w = Normalize(up - f * Dot(up, f));  // in-plane up
  const Vec3 r = Cross(w, f);                     // in-plane right: Cross(r, w) = f
  const double pw = (width - bar) / 2, ph = (height - bar) / 2;
  std::vector<RectLight> panes;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      RectLight l;
      l.corner = centre + r * (-width / 2 + i * (pw + bar)) + w * (-height / 2 + j * (ph + bar));
      l.u = r * pw;
      l.v = w * ph;
      l.radiance = radiance;
      panes.push_back(l);
    }
  }
  return panes;
}

void NormaliseLights(std::vector<RectLight>* lights, const Vec3& point) {
  // Irradiance of a small pane facing the point: L A cos_l / d^2 (the surface facing it).
  double e = 0;
  for (const RectLight& l : *lights) {
    const Vec3 c = l.corner + (l.u + l.v) * 0.5;
    const Vec3 n = Normalize(Cross(l.u, l.v));
    const Vec3 to = point - c;
    const double d2 = Dot(to, to);
    e += Length(Cross(l.u, l.v)) * std::max(0.0, Dot(n, to) / std::sqrt(d2)) / d2;
  }
  if (!(e > 0)) return;
  for (RectLight& l : *lights) {
    for (double& x : l.radiance) x *= kPi / e;
  }
}

absl::Status CheckIncidentCoverage(const storage::BrdfQuery& query, const std::string& what) {
  std::vector<double> thetas;
  for (const proto::IncidentSample& s : query.sphere().incident()) {
    if (std::find(thetas.begin(), thetas.end(), s.incident().theta_deg()) == thetas.end()) {
      thetas.push_back(s.incident().theta_deg());
    }
  }
  std::sort(thetas.begin(), thetas.end());
  std::vector<std::string> missing;
  if (query.min_theta_deg() > 1e-6) {
    missing.push_back(absl::StrCat("theta 0 (the view straight at an object)"));
  }
  if (query.max_theta_deg() < kNeededMaxTheta - 1e-6) {
    missing.push_back(
        absl::StrCat("theta ", query.max_theta_deg(), " to ", kNeededMaxTheta, " (oblique views)"));
  }
  if (missing.empty()) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat(
      what, ": the scene needs incident directions from theta 0 to ", kNeededMaxTheta,
      " degrees; missing ", absl::StrJoin(missing, " and "), "; the database samples theta ",
      absl::StrJoin(thetas, ", "), " (compute it with e.g. --theta 0,20,40,60,80)"));
}

const std::vector<std::string>& StandardSceneNames() {
  static const std::vector<std::string> names = {"sphere", "torus", "teapot", "plane"};
  return names;
}

absl::Status CheckSceneOptions(const SceneOptions& o) {
  const auto& names = StandardSceneNames();
  if (std::find(names.begin(), names.end(), o.scene) == names.end()) {
    return absl::InvalidArgumentError(absl::StrCat("--scene: unknown scene '", o.scene,
                                                   "' (known: ", absl::StrJoin(names, ", "), ")"));
  }
  if (o.light != "window" && o.light != "none") {
    return absl::InvalidArgumentError(
        absl::StrCat("--light: unknown light '", o.light, "' (known: window, none)"));
  }
  if (o.env != "none" && o.env != "white" && o.env != "sky") {
    return absl::InvalidArgumentError(
        absl::StrCat("--env: unknown environment '", o.env, "' (known: none, white, sky)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Scene> BuildStandardScene(const SceneOptions& o,
                                         std::shared_ptr<const Bsdf> material,
                                         const std::vector<proto::WavelengthBin>& bins) {
  if (absl::Status st = CheckSceneOptions(o); !st.ok()) return st;
  Scene s;
  s.bins = bins;
  s.materials.push_back(std::move(material));
  Vec3 target(0, 0, 1);
  if (o.scene == "sphere") {
    s.objects.push_back(SphereObject({0, 0, 1}, 1, 0));
    s.camera = {{0, -6, 2.4}, target, {0, 0, 1}, 26};
  } else if (o.scene == "torus") {
    target = Vec3(0, 0, 1.05);
    s.objects.push_back(MeshObject(TorusMesh(target, {0, -1, 1.3}, 0.9, 0.4, 96, 48), 0));
    s.camera = {{0, -6, 2.4}, target, {0, 0, 1}, 30};
  } else if (o.scene == "teapot") {
    target = Vec3(0.1, 0, 0.75);
    s.objects.push_back(MeshObject(TeapotMesh({0, 0, 0}, 0.5, 12), 0));
    s.camera = {{0.4, -6, 2.6}, target, {0, 0, 1}, 30};
  } else {  // plane: a swatch of the material seen obliquely, its own floor
    target = Vec3(0, 0, 0);
    s.objects.push_back(MeshObject(QuadMesh({-2, -2, 0}, {4, 0, 0}, {0, 4, 0}), 0));
    s.camera = {{0, -4.5, 3.2}, {0, 0.3, 0}, {0, 0, 1}, 40};
  }
  const bool furnace = o.env == "white";
  if (!furnace && o.scene != "plane") {
    s.materials.push_back(std::make_shared<LambertianBsdf>(Flat(bins, kGround)));
    s.objects.push_back(
        MeshObject(QuadMesh({-12, -12, 0}, {24, 0, 0}, {0, 24, 0}), int(s.materials.size()) - 1));
  }
  if (o.light == "window") {
    s.lights = WindowLight({-2.6, -3.2, 5.2}, target, 2.2, 2.2, 0.16, Flat(bins, 1.0));
    NormaliseLights(&s.lights, target);
  }
  if (o.env == "white") s.environment = {Environment::Kind::kUniform, 1.0};
  if (o.env == "sky") s.environment = {Environment::Kind::kSky, 0.35};
  return s;
}

Scene Figure6Layout(const std::vector<std::shared_ptr<const Bsdf>>& materials,
                    const std::vector<proto::WavelengthBin>& bins) {
  Scene s;
  s.bins = bins;
  s.materials = materials;
  // The paper's Figure 6 (section 4): four tori, apart so that none shadows or reflects
  // another, lit by one four-paned window in a dark room. The window is the only light: a
  // smooth top shows the body colour with a sharp image of the window, a rough one spreads the
  // window's white light over the body colour (issue 30: a grey surround and overlapping tori
  // hid that).
  const Vec3 centre(0, 0, 1.4);
  for (int k = 0; k < int(materials.size()) && k < 4; ++k) {
    const double x = (k % 2 == 0) ? -1.3 : 1.3, z = (k < 2) ? 2.45 : 0.35;
    s.objects.push_back(MeshObject(TorusMesh({x, 0, z}, {0, -1, 1.1}, 0.72, 0.3, 96, 48), k));
  }
  s.camera = {{0, -8.5, 1.4}, centre, {0, 0, 1}, 30};
  // The window far away (behind and above the camera, 9 units wide at 22 units) so that every
  // torus sees it from nearly the same direction and at the same size: the four differ by their
  // material, not by where they stand.
  s.lights = WindowLight({-7.5, -19.5, 9.2}, centre, 9.0, 9.0, 0.6, Flat(bins, 1.0));
  NormaliseLights(&s.lights, centre);
  return s;
}

Scene Figure9Layout(const std::vector<std::shared_ptr<const Bsdf>>& materials,
                    const std::vector<proto::WavelengthBin>& bins) {
  Scene s;
  s.bins = bins;
  s.materials = materials;
  const Vec3 centre(0, 0, 1.0);
  for (int k = 0; k < int(materials.size()) && k < 8; ++k) {
    const double x = -1.65 + 1.1 * (k % 4), z = (k < 4) ? 1.55 : 0.45;
    s.objects.push_back(SphereObject({x, 0, z}, 0.48, k));
  }
  s.camera = {{0, -9, 1.0}, centre, {0, 0, 1}, 20};
  s.lights = WindowLight({-2.5, -7, 3.5}, centre, 2.4, 2.4, 0.18, Flat(bins, 1.0));
  std::vector<RectLight> second =
      WindowLight({2.8, -6.5, 1.2}, centre, 2.0, 2.0, 0.15, Flat(bins, 1.0));
  s.lights.insert(s.lights.end(), second.begin(), second.end());
  NormaliseLights(&s.lights, centre);
  // A grey studio around them, so the film colour shows across each sphere and its shift from
  // the centre (normal view) to the rim (oblique) with it; the windows are the highlights.
  s.environment = {Environment::Kind::kUniform, 0.3};
  return s;
}

Scene TeapotLayout(std::shared_ptr<const Bsdf> material,
                   const std::vector<proto::WavelengthBin>& bins) {
  // A neutral studio (issue 30: the blue sky tinted the pot and the floor).
  absl::StatusOr<Scene> s =
      BuildStandardScene({"teapot", "window", "none"}, std::move(material), bins);
  s->environment = {Environment::Kind::kStudio, 0.6};
  return *std::move(s);  // the names are known
}

Scene PearlLayout(std::shared_ptr<const Bsdf> material,
                  const std::vector<proto::WavelengthBin>& bins) {
  // A neutral studio that shows luster: the overhead soft light as a broad sheen, the window as
  // the highlight, the grey floor neutral.
  absl::StatusOr<Scene> s =
      BuildStandardScene({"sphere", "window", "none"}, std::move(material), bins);
  s->environment = {Environment::Kind::kStudio, 0.8};
  return *std::move(s);
}

Scene SunglassesLayout(std::shared_ptr<const Bsdf> lens,
                       const std::vector<proto::WavelengthBin>& bins) {
  Scene s;
  s.bins = bins;
  s.materials = {std::move(lens)};
  for (double x : {-0.72, 0.72}) {
    Object o = MeshObject(LensMesh({x, 0, 1}, {0, -1, 0.15}, 0.6, 1.8, 12, 48), 0);
    s.objects.push_back(std::move(o));
  }
  s.camera = {{0.3, -4.2, 1.3}, {0, 0, 1}, {0, 0, 1}, 34};
  // A window behind and above the camera, so the coating's reflection shows on the lenses.
  s.lights = WindowLight({-1.5, -6, 3.5}, {0, 0, 1}, 2.4, 2.4, 0.18, Flat(bins, 1.0));
  NormaliseLights(&s.lights, {0, 0, 1});
  s.environment = {Environment::Kind::kPattern, 1.0};
  return s;
}

}  // namespace gonio::render
