// The scenes of `gonio render --scene` and the layouts of the paper's figures (Gondek, Meyer
// and Newman 1994, Figs. 6-13), built from meshes and window-shaped area lights. World units are
// arbitrary (objects about 1 across), z is up, the camera looks along +y.
#ifndef GONIO_RENDER_SCENES_H_
#define GONIO_RENDER_SCENES_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/render/scene.h"

namespace gonio::render {

// A torus around `axis` through `centre` (major radius R, tube radius r), exact normals.
Mesh TorusMesh(const Vec3& centre, const Vec3& axis, double major, double minor, int nu, int nv);
// The Utah teapot (Newell's 32 bicubic Bezier patches), each patch tessellated n x n, scaled by
// `scale` and placed with its base centre at `base`; normals from the patches' derivatives.
Mesh TeapotMesh(const Vec3& base, double scale, int n);
// A parallelogram corner + s u + t v, normal Cross(u, v).
Mesh QuadMesh(const Vec3& corner, const Vec3& u, const Vec3& v);
// A thin curved disc (a spherical cap of aperture radius `radius` and radius of curvature
// `curvature`, bulging towards `axis`), centred at `centre`: a sunglasses lens.
Mesh LensMesh(const Vec3& centre, const Vec3& axis, double radius, double curvature, int rings,
              int segments);

// A four-paned window (the paper's area light): 2 x 2 panes of total size width x height with
// bars of `bar` between them, centred at `centre`, shining towards `towards`, radiance `radiance`
// (per bin) in every pane.
std::vector<RectLight> WindowLight(const Vec3& centre, const Vec3& towards, double width,
                                   double height, double bar, const std::vector<double>& radiance);
// Scales the lights so that their irradiance at `point` on a surface facing each of them sums
// to pi: a white Lambertian facing them there renders at 1 (exposure-neutral defaults).
void NormaliseLights(std::vector<RectLight>* lights, const Vec3& point);

// `gonio render --scene NAME --light window|none --env none|white|sky`: NAME is sphere, torus,
// teapot or plane, the object made of `material`. A grey Lambertian ground plane lies under the
// object except with --env white (a uniform white environment and nothing else: a white
// furnace). INVALID_ARGUMENT naming the value for an unknown scene, light or environment.
struct SceneOptions {
  std::string scene = "sphere", light = "window", env = "none";
};
// OK when the names are known; INVALID_ARGUMENT naming the flag and the known values otherwise.
absl::Status CheckSceneOptions(const SceneOptions& options);
absl::StatusOr<Scene> BuildStandardScene(const SceneOptions& options,
                                         std::shared_ptr<const Bsdf> material,
                                         const std::vector<proto::WavelengthBin>& bins);
const std::vector<std::string>& StandardSceneNames();

// The incident thetas a standard scene needs a database to have sampled: 0 (the view straight
// at an object's centre) up to kNeededMaxTheta; views beyond the sampled maximum use its data
// (BrdfQuery::ClampIncident). FAILED_PRECONDITION saying which are missing and what was sampled.
inline constexpr double kNeededMaxTheta = 60.0;
absl::Status CheckIncidentCoverage(const storage::BrdfQuery& query, const std::string& what);

// The paper's layouts. Figures 6 and 7: 2 x 2 tori apart (materials in reading order) under one
// distant four-paned window in a dark room. Figure 9: 2 x 4 spheres under two windows. Figure
// 12: a teapot, Figure 13: a sphere (the pearl), each on a grey floor in a neutral studio
// (Environment::kStudio) with a window. Figure 8: a pair of lenses in front of a procedural
// patterned environment, so that their transmission shows what is behind them.
Scene Figure6Layout(const std::vector<std::shared_ptr<const Bsdf>>& materials,
                    const std::vector<proto::WavelengthBin>& bins);
Scene Figure9Layout(const std::vector<std::shared_ptr<const Bsdf>>& materials,
                    const std::vector<proto::WavelengthBin>& bins);
Scene TeapotLayout(std::shared_ptr<const Bsdf> material,
                   const std::vector<proto::WavelengthBin>& bins);
Scene PearlLayout(std::shared_ptr<const Bsdf> material,
                  const std::vector<proto::WavelengthBin>& bins);
Scene SunglassesLayout(std::shared_ptr<const Bsdf> lens,
                       const std::vector<proto::WavelengthBin>& bins);

}  // namespace gonio::render

#endif  // GONIO_RENDER_SCENES_H_
