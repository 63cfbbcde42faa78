// Spectral path tracing (paper 3.5): every path carries one value per wavelength bin of the
// scene's databases; at a surface the BRDF/BTDF comes from the database by reciprocity (eq. 11)
// and the next direction is drawn from its cells in proportion to their flux ratios; light
// sampling of the area lights and the environment is combined with it by multiple importance
// sampling (Veach and Guibas 1995, power heuristic). Deterministic for a seed whatever the
// thread count: every pixel has its own random stream.
#ifndef GONIO_RENDER_RENDERER_H_
#define GONIO_RENDER_RENDERER_H_

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/render/scene.h"

namespace gonio::render {

enum class Strategy {
  kMis,        // light sampling and BSDF sampling, power heuristic
  kLightOnly,  // emission reached only by light sampling (direct light of a convex scene)
  kBsdfOnly,   // emission reached only by BSDF-sampled rays
};

// What a noise-targeted render reports after each pass (RenderOptions::pass_report).
struct PassReport {
  int pass = 0;             // 1 for the first pass
  double mean_spp = 0;      // paths per pixel so far, averaged over the image
  double noise = 0;         // NoiseEstimate after this pass
  double seconds = 0;       // since the render started
  double seconds_left = 0;  // estimated time to reach the target (0 once reached or stopped)
};

struct RenderOptions {
  int width = 320, height = 240;
  int spp = 16;  // paths per pixel (with noise_target: the first pass's)
  uint64_t seed = 1;
  Strategy strategy = Strategy::kMis;
  int max_depth = 8;  // surface interactions per path; Russian roulette from the fourth
  int threads = 0;    // 0: all cores (TBB)
  // Called from worker threads (serialised by the renderer) as rows finish; may be empty.
  // With noise_target it is called again for every pass.
  std::function<void(int rows_done, int rows_total)> progress;
  // A quality target instead of a sample count (issue 30): when > 0, render in passes until
  // NoiseEstimate is at most noise_target, each pass giving paths only to the lit pixels whose
  // own standard error still counts (n_p proportional to sigma_p^(2/3), which minimises the
  // paths spent for a given sum of standard errors). Stops early at max_spp per pixel or after
  // max_seconds (0: no limit); RenderedImage::reached_target says which.
  double noise_target = 0;
  int max_spp = 8192;
  double max_seconds = 0;
  // The Y at which the picture clips to white (PNG at exposure e: 2^-e); 0 for none (an EXR).
  // The noise a picture shows is measured on Y clipped there: a highlight that is white
  // whatever its noise needs no more paths.
  double display_white = 1.0;
  // Called from the calling thread after each pass of a noise-targeted render; may be empty.
  std::function<void(const PassReport&)> pass_report;
  // Polarization (issue 32). With `stokes`, paths carry a Stokes vector per bin: lights emit
  // unpolarized light; at each vertex the material's Mueller BSDF (Bsdf::Mueller: a database with
  // Mueller records, else an ideal depolarizer) maps it in frames that follow the path, and at
  // the camera it is taken in the camera's frame, x = image right, y = image up (each projected
  // normal to the pixel's ray), light travelling towards the eye: S1 > 0 is light polarized
  // horizontally in the picture, S2 > 0 along the diagonal from bottom left to top right.
  // RenderedImage::stokes_xyz/stokes_rgb hold the four images; xyz/rgb hold S0.
  bool stokes = false;
  // An ideal linear polarizer in front of the camera, its transmission axis at this angle
  // (degrees, from image right towards image up); NaN for none. With it xyz/rgb (and the Stokes
  // images) are the light behind the polarizer: (S0 + S1 cos 2a + S2 sin 2a) / 2 in S0. Implies
  // polarized paths (as `stokes`).
  double polarizer_deg = std::numeric_limits<double>::quiet_NaN();
  bool polarized() const { return stokes || !std::isnan(polarizer_deg); }
};

struct RenderedImage {
  int width = 0, height = 0;
  // Per pixel, rows top to bottom: CIE XYZ (D65 white has Y = 1) and linear sRGB.
  std::vector<double> xyz;
  std::vector<float> rgb;
  // Per pixel: the variance of the pixel's mean Y (sample variance / spp), for noise tests.
  std::vector<double> y_variance;
  // With RenderOptions::stokes: per pixel S0, S1, S2, S3, each as CIE XYZ (12 doubles) and as
  // linear sRGB (12 floats); empty otherwise.
  std::vector<double> stokes_xyz;
  std::vector<float> stokes_rgb;
  // Per pixel: the index into Scene::objects that the ray through the pixel's centre hits
  // first, -1 for none (environment) or a light; and the paths the pixel received.
  std::vector<int> object;
  std::vector<uint32_t> spp;
  double noise = 0;  // NoiseEstimate of the result
  int passes = 1;
  bool reached_target = false;  // noise <= noise_target (with a target)
  uint64_t paths = 0;           // path samples traced
  uint64_t segments = 0;        // closest-hit rays cast (camera and bounce rays)
  uint64_t shadow_rays = 0;
  double seconds = 0;
};

// Renders `scene` (validated first: INVALID_ARGUMENT as Scene::Validate, or for a zero size
// or spp).
absl::StatusOr<RenderedImage> Render(const Scene& scene, const RenderOptions& options);

// The pixels the image quality measures count: Y above kLitFraction of the mean of the
// image's positive Y (a dark surround and an unlit background do not dilute the measure).
inline constexpr double kLitFraction = 0.05;
std::vector<bool> LitPixels(const std::vector<double>& y);

// Speckle (issue 30): mean |Y - (3x3 median of Y)| / mean Y over the lit pixels away from the
// border, of the picture's Y (clipped at `white`, as the PNG shows it; 0: not clipped). Image
// structure contributes too (edges, highlights): a clean render of the gallery's figures measures
// about 0.01-0.02. `y` holds width x height values, rows top to bottom.
double Speckle(const std::vector<double>& y, int width, int height);
// The same of a rendering's Y.
double Speckle(const RenderedImage& image, double white = 1.0);
// Monte Carlo noise alone: mean over the lit pixels that see an object (all lit pixels when
// `object` is empty or none does) of the standard error of the pixel's Y (sqrt(y_variance))
// divided by their mean Y, Y clipped at `white` (0: not clipped); a pixel
// more than two standard errors above `white` counts with no error.
double NoiseEstimate(const RenderedImage& image, double white = 1.0);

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
