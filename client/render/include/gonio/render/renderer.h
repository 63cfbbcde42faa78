// Spectral path tracing (paper 3.5): every path carries one value per wavelength bin of the
// scene's databases; at a surface the BRDF/BTDF comes from the database by reciprocity (eq. 11)
// and the next direction is drawn from its cells in proportion to their flux ratios; light
// sampling of the area lights and the environment is combined with it by multiple importance
// sampling (Veach and Guibas 1995, power heuristic). Deterministic for a seed whatever the
// thread count: every pixel has its own random stream.
#ifndef GONIO_RENDER_RENDERER_H_
#define GONIO_RENDER_RENDERER_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/render/scene.h"

namespace gonio::render {

enum class Strategy {
  kMis,        // light sampling and BSDF sampling, power heuristic
  kLightOnly,  // emission reached only by light sampling (direct light of a convex scene)
  kBsdfOnly,   // emission reached only by BSDF-sampled rays
};

struct RenderOptions {
  int width = 320, height = 240;
  int spp = 16;  // paths per pixel
  uint64_t seed = 1;
  Strategy strategy = Strategy::kMis;
  int max_depth = 8;  // surface interactions per path; Russian roulette from the fourth
  int threads = 0;    // 0: all cores (TBB)
  // Called from worker threads (serialised by the renderer) as rows finish; may be empty.
  std::function<void(int rows_done, int rows_total)> progress;
};

struct RenderedImage {
  int width = 0, height = 0;
  // Per pixel, rows top to bottom: CIE XYZ (D65 white has Y = 1) and linear sRGB.
  std::vector<double> xyz;
  std::vector<float> rgb;
  // Per pixel: the variance of the pixel's mean Y (sample variance / spp), for noise tests.
  std::vector<double> y_variance;
  uint64_t paths = 0;     // path samples traced
  uint64_t segments = 0;  // closest-hit rays cast (camera and bounce rays)
  uint64_t shadow_rays = 0;
  double seconds = 0;
};

// Renders `scene` (validated first: INVALID_ARGUMENT as Scene::Validate, or for a zero size
// or spp).
absl::StatusOr<RenderedImage> Render(const Scene& scene, const RenderOptions& options);

// The camera ray through image position (x, y) in pixels (0, 0 the top-left corner), unit
// direction, for tests that compare pixels against closed forms.
void CameraRay(const Camera& camera, int width, int height, double x, double y, Vec3* origin,
               Vec3* direction);

// For the speed benchmark: seconds taken by `count` closest-hit queries (rtcIntersect1) of
// jittered camera rays into `scene` on one thread, and how many of them hit.
struct IntersectTiming {
  double seconds = 0;
  uint64_t hits = 0;
};
absl::StatusOr<IntersectTiming> TimeCameraIntersections(const Scene& scene, int width, int height,
                                                        uint64_t count);

}  // namespace gonio::render

#endif  // GONIO_RENDER_RENDERER_H_
