// The path tracer of renderer.h.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "accel.h"
#include "colour.h"
#include "gonio/render/renderer.h"

namespace gonio::render {
namespace {

using internal::Accel;
using internal::Hit;

// SplitMix64 (Steele, Lea and Flood 2014): a pixel's stream is seeded by a hash of (seed, pixel),
// so each pixel's samples do not depend on which thread renders it.
class Rng {
 public:
  Rng(uint64_t seed, uint64_t stream) : state_(Mix(Mix(seed) ^ (stream * 0x9E3779B97F4A7C15ull))) {}
  double Uniform() { return double(Next() >> 11) * 0x1.0p-53; }

 private:
  static uint64_t Mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t Next() { return Mix(state_ += 0x9E3779B97F4A7C15ull); }
  uint64_t state_;
};

// An orthonormal shading frame: n is +z, t follows the object's tangent hint (phi = 0).
struct Frame {
  Vec3 t, b, n;
  Frame(const Vec3& normal, const Vec3& hint) : n(normal) {
    Vec3 tt = hint - n * Dot(n, hint);
    if (Length(tt) < 1e-6) {
      // Duff et al. 2017, "Building an orthonormal basis, revisited".
      const double s = std::copysign(1.0, n.z);
      const double a = -1.0 / (s + n.z), bb = n.x * n.y * a;
      tt = Vec3(1 + s * n.x * n.x * a, s * bb, -s * n.x);
    }
    t = Normalize(tt);
    b = Cross(n, t);
  }
  Vec3 ToLocal(const Vec3& v) const { return {Dot(v, t), Dot(v, b), Dot(v, n)}; }
  Vec3 ToWorld(const Vec3& v) const { return t * v.x + b * v.y + n * v.z; }
};

// A unit vector normal to w (local frame): the s axis of storage/mueller.h, z cross w, or x along
// the normal.
Vec3 SAxis(const Vec3& w) {
  const Vec3 s(-w.y, w.x, 0);
  const double l = Length(s);
  return l > 1e-9 ? s * (1.0 / l) : Vec3(1, 0, 0);
}

// The Mueller matrix of an ideal linear polarizer, transmission axis at `angle` (rad) from x
// towards y: (1/2) [1 c s 0; c c^2 cs 0; s cs s^2 0; 0 0 0 0], c = cos 2a, s = sin 2a.
std::array<double, 16> LinearPolarizer(double angle) {
  const double c = std::cos(2 * angle), s = std::sin(2 * angle);
  return {0.5,     0.5 * c,     0.5 * s,     0, 0.5 * c, 0.5 * c * c, 0.5 * c * s, 0,
          0.5 * s, 0.5 * c * s, 0.5 * s * s, 0, 0,       0,           0,           0};
}

double PowerHeuristic(double a, double b) {
  const double a2 = a * a, b2 = b * b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

// Light selection: the environment with probability 1/2 when there are area lights too, the
// area lights in proportion to area times mean radiance.
struct LightTable {
  double p_env = 0;
  std::vector<double> p_light, cdf, area;

  explicit LightTable(const Scene& s) {
    const bool env = s.environment.kind != Environment::Kind::kNone;
    double total = 0;
    for (const RectLight& l : s.lights) {
      area.push_back(Length(Cross(l.u, l.v)));
      p_light.push_back(area.back() * std::max(0.0, Mean(l.radiance)));
      total += p_light.back();
    }
    const double p_area = total > 0 ? (env ? 0.5 : 1.0) : 0.0;
    p_env = env ? 1.0 - p_area : 0.0;
    double c = 0;
    for (double& p : p_light) {
      p = total > 0 ? p_area * p / total : 0.0;
      c += p;
      cdf.push_back(c);
    }
  }
};

struct Tracer {
  const Scene& scene;
  const Accel& accel;
  const RenderOptions& opt;
  LightTable lights;
  int bins;
  double eps;

  // Density in solid angle of the environment's light sampling at a vertex of `bsdf`, for a
  // direction whose local cosine is `cos` (including the chance of picking the environment).
  double EnvPdf(const Bsdf& bsdf, double cos) const {
    if (lights.p_env == 0) return 0;
    if (bsdf.transmits()) return lights.p_env * 0.5 * std::abs(cos) / kPi;
    return cos > 0 ? lights.p_env * cos / kPi : 0.0;
  }

  // One path; adds its radiance per bin into L. Counts rays. Polarized (RenderOptions::stokes):
  // also adds the Stokes vector the camera records per bin into Ls[4 b + i]; `x_seg` is the
  // camera frame's x axis (normal to d) and `camera` the Mueller matrix in front of the camera
  // (a polarizer, or the identity).
  void Trace(Vec3 o, Vec3 d, Rng& rng, double* L, uint64_t* segments, uint64_t* shadows,
             double* Ls = nullptr, Vec3 x_seg = {}, const double* camera = nullptr) const {
    std::vector<double> beta(bins, 1.0), f(bins), le(bins);
    // Polarized paths: P maps, per bin, the Stokes vector of light arriving at the ray's origin
    // along -d, in the frame of x axis x_seg (world, normal to d), to what the camera records.
    // Each vertex takes its exit frame from the segment towards the camera and gives the next
    // segment its incident frame (Bsdf::Mueller in those frames), so no other rotation is
    // needed. P00 is beta bit for bit while at most one vertex of a path polarizes (every
    // other product then meets exact zeros), so S0 is the plain render there.
    std::vector<double> P, m;
    if (Ls) {
      P.resize(16 * size_t(bins));
      m.resize(16 * size_t(bins));
      for (int b = 0; b < bins; ++b) std::copy(camera, camera + 16, &P[16 * size_t(b)]);
    }
    double pdf_prev = 0;      // 0: the previous vertex was the camera (no MIS)
    double env_pdf_prev = 0;  // the environment's light-sampling density of the last direction
    for (int depth = 0; depth <= opt.max_depth; ++depth) {
      Hit h;
      ++*segments;
      const bool camera_ray = pdf_prev == 0;
      auto weight_bsdf_hit = [&](double pdf_light) {
        if (camera_ray) return 1.0;
        if (opt.strategy == Strategy::kLightOnly) return 0.0;
        if (opt.strategy == Strategy::kBsdfOnly) return 1.0;
        return PowerHeuristic(pdf_prev, pdf_light);
      };
      if (!accel.Intersect(o, d, eps, INFINITY, &h)) {
        if (scene.environment.kind == Environment::Kind::kNone) break;
        EnvironmentRadiance(scene.environment, scene.bins, d, le.data());
        const double w = weight_bsdf_hit(env_pdf_prev);
        for (int b = 0; b < bins; ++b) L[b] += beta[b] * le[b] * w;
        if (Ls) {
          for (int b = 0; b < bins; ++b) {
            for (int i = 0; i < 4; ++i) Ls[4 * b + i] += P[16 * size_t(b) + 4 * i] * le[b] * w;
          }
        }
        break;
      }
      if (h.light >= 0) {
        const RectLight& l = scene.lights[h.light];
        const double cos_l = -Dot(d, h.normal);
        if (cos_l > 0) {
          const double pdf_l = lights.p_light[h.light] * h.t * h.t / (lights.area[h.light] * cos_l);
          const double w = weight_bsdf_hit(pdf_l);
          for (int b = 0; b < bins; ++b) L[b] += beta[b] * l.radiance[b] * w;
          if (Ls) {
            for (int b = 0; b < bins; ++b) {
              for (int i = 0; i < 4; ++i) {
                Ls[4 * b + i] += P[16 * size_t(b) + 4 * i] * l.radiance[b] * w;
              }
            }
          }
        }
        break;
      }
      if (depth == opt.max_depth) break;
      const Object& obj = scene.objects[h.object];
      const Bsdf& bsdf = *scene.materials[obj.material];
      Vec3 n = h.normal, ng = h.geometric;
      if (Dot(d, ng) > 0) n = -n, ng = -ng;  // two-sided: the side the path arrives from
      const Frame frame(n, obj.tangent_hint);
      Vec3 wo = frame.ToLocal(-d);
      if (wo.z <= 1e-6) {
        // A shading normal turned away from the view (interpolated normals): use the geometric.
        wo.z = 1e-6;
        wo = Normalize(wo);
      }
      const double scale =
          1 + std::max({std::abs(h.point.x), std::abs(h.point.y), std::abs(h.point.z)});
      const double offset = eps * scale;
      // The exit frame towards the camera: the segment's x axis, normal to wo.
      Vec3 x_o;
      const bool polarizing = Ls && bsdf.polarizing();
      if (polarizing) {
        x_o = frame.ToLocal(x_seg);
        x_o = x_o - wo * Dot(x_o, wo);
        x_o = Length(x_o) > 1e-9 ? Normalize(x_o) : SAxis(wo);
      }

      // Light sampling.
      if (opt.strategy != Strategy::kBsdfOnly) {
        Vec3 wi;
        double pdf_l = 0, dist = INFINITY;
        const double u = rng.Uniform(), u1 = rng.Uniform(), u2 = rng.Uniform();
        const double* radiance = nullptr;
        if (u < lights.p_env) {
          // The environment is sampled cosine-weighted about the normal (both hemispheres, by
          // halves, when the material transmits): for a Lambertian under a uniform sky that is
          // the integrand's own shape.
          double v1 = u1, side = 1;
          if (bsdf.transmits()) {
            side = v1 < 0.5 ? 1 : -1;
            v1 = v1 < 0.5 ? 2 * v1 : 2 * v1 - 1;
          }
          const double r = std::sqrt(v1), phi = 2 * kPi * u2;
          const Vec3 local(r * std::cos(phi), r * std::sin(phi),
                           side * std::sqrt(std::max(0.0, 1 - v1)));
          wi = frame.ToWorld(local);
          pdf_l = EnvPdf(bsdf, local.z);
          EnvironmentRadiance(scene.environment, scene.bins, wi, le.data());
          radiance = le.data();
        } else if (!lights.cdf.empty()) {
          const size_t i = std::min<size_t>(
              std::lower_bound(lights.cdf.begin(), lights.cdf.end(), u) - lights.cdf.begin(),
              lights.cdf.size() - 1);
          const RectLight& l = scene.lights[i];
          const Vec3 p = l.corner + l.u * u1 + l.v * u2;
          Vec3 to = p - h.point;
          dist = Length(to);
          wi = to / dist;
          const double cos_l = -Dot(wi, Normalize(Cross(l.u, l.v)));
          if (cos_l > 0 && lights.p_light[i] > 0) {
            pdf_l = lights.p_light[i] * dist * dist / (lights.area[i] * cos_l);
            radiance = l.radiance.data();
          }
        }
        if (radiance && pdf_l > 0) {
          const Vec3 wl = frame.ToLocal(wi);
          if (std::abs(wl.z) > 1e-9) {
            bsdf.Evaluate(wo, wl, f.data());
            bool any = false;
            for (int b = 0; b < bins; ++b) any |= f[b] > 0;
            if (any) {
              ++*shadows;
              const Vec3 so = h.point + ng * (Dot(wi, ng) > 0 ? offset : -offset);
              const double tmax = std::isfinite(dist) ? dist * (1 - 1e-6) - offset : INFINITY;
              if (!accel.Occluded(so, wi, 0, tmax)) {
                const double w = opt.strategy == Strategy::kLightOnly
                                     ? 1.0
                                     : PowerHeuristic(pdf_l, bsdf.Pdf(wo, wl));
                const double c = std::abs(wl.z) * w / pdf_l;
                for (int b = 0; b < bins; ++b) L[b] += beta[b] * f[b] * radiance[b] * c;
                if (Ls) {
                  // Unpolarized light: the first column of M (any incident frame).
                  if (polarizing) bsdf.Mueller(wo, wl, x_o, SAxis(wl), f.data(), m.data());
                  for (int b = 0; b < bins; ++b) {
                    const double* pb = &P[16 * size_t(b)];
                    const double* mb = &m[16 * size_t(b)];
                    for (int i = 0; i < 4; ++i) {
                      const double s = polarizing
                                           ? pb[4 * i] * mb[0] + pb[4 * i + 1] * mb[4] +
                                                 pb[4 * i + 2] * mb[8] + pb[4 * i + 3] * mb[12]
                                           : pb[4 * i] * f[b];
                      Ls[4 * b + i] += s * radiance[b] * c;
                    }
                  }
                }
              }
            }
          }
        }
      }

      // BSDF sampling: the next direction from the cells' flux ratios (3.5).
      const double u0 = rng.Uniform(), u1 = rng.Uniform(), u2 = rng.Uniform();
      std::optional<BsdfSample> s = bsdf.Sample(wo, u0, u1, u2, f.data());
      if (!s || !(s->pdf > 0)) break;
      const double c = std::abs(s->wi.z) / s->pdf;
      double peak = 0;
      for (int b = 0; b < bins; ++b) {
        beta[b] *= f[b] * c;
        peak = std::max(peak, beta[b]);
      }
      if (Ls) {
        // P <- P (M c): the next segment's frame is the vertex's incident frame, x = s of wi.
        const Vec3 x_i = SAxis(s->wi);
        if (polarizing) bsdf.Mueller(wo, s->wi, x_o, x_i, f.data(), m.data());
        double row[16];
        for (int b = 0; b < bins; ++b) {
          double* pb = &P[16 * size_t(b)];
          if (!polarizing) {
            const double fc = f[b] * c;
            for (int i = 0; i < 4; ++i) {
              pb[4 * i] *= fc;
              pb[4 * i + 1] = pb[4 * i + 2] = pb[4 * i + 3] = 0;
            }
            continue;
          }
          double mc[16];
          const double* mb = &m[16 * size_t(b)];
          for (int k = 0; k < 16; ++k) mc[k] = mb[k] * c;
          for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) {
              row[4 * i + j] = pb[4 * i] * mc[j] + pb[4 * i + 1] * mc[4 + j] +
                               pb[4 * i + 2] * mc[8 + j] + pb[4 * i + 3] * mc[12 + j];
            }
          }
          std::copy(row, row + 16, pb);
        }
        x_seg = frame.ToWorld(x_i);
      }
      if (!(peak > 0)) break;
      if (depth >= 3) {
        const double q = std::min(0.95, peak);
        if (rng.Uniform() >= q) break;
        for (double& x : beta) x /= q;
        for (double& x : P) x /= q;
      }
      d = Normalize(frame.ToWorld(s->wi));
      o = h.point + ng * (Dot(d, ng) > 0 ? offset : -offset);
      pdf_prev = s->pdf;
      env_pdf_prev = EnvPdf(bsdf, s->wi.z);
    }
  }
};

}  // namespace

void CameraRay(const Camera& camera, int width, int height, double x, double y, Vec3* origin,
               Vec3* direction) {
  const Vec3 forward = Normalize(camera.target - camera.eye);
  const Vec3 right = Normalize(Cross(forward, camera.up));
  const Vec3 up = Cross(right, forward);
  const double half_h = std::tan(Radians(camera.fov_deg) / 2);
  const double half_w = half_h * double(width) / double(height);
  const double sx = (2 * x / width - 1) * half_w, sy = (1 - 2 * y / height) * half_h;
  *origin = camera.eye;
  *direction = Normalize(forward + right * sx + up * sy);
}

std::vector<bool> LitPixels(const std::vector<double>& y) {
  double sum = 0;
  size_t positive = 0;
  for (double v : y) {
    if (v > 0) sum += v, ++positive;
  }
  const double floor = positive > 0 ? kLitFraction * sum / double(positive) : 0.0;
  std::vector<bool> lit(y.size());
  for (size_t p = 0; p < y.size(); ++p) lit[p] = positive > 0 && y[p] > floor;
  return lit;
}

double Speckle(const std::vector<double>& y, int width, int height) {
  const std::vector<bool> lit = LitPixels(y);
  double dev = 0, sum = 0;
  size_t count = 0;
  double window[9];
  for (int r = 1; r + 1 < height; ++r) {
    for (int c = 1; c + 1 < width; ++c) {
      const size_t p = size_t(r) * width + c;
      if (!lit[p]) continue;
      int k = 0;
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) window[k++] = y[size_t(r + dr) * width + c + dc];
      }
      std::nth_element(window, window + 4, window + 9);
      dev += std::abs(y[p] - window[4]);
      sum += y[p];
      ++count;
    }
  }
  return sum > 0 ? dev / sum : 0.0;
}

namespace {
// Y as the picture shows it: clipped at `white` (no clipping when 0).
std::vector<double> LuminanceOf(const RenderedImage& img, double white) {
  std::vector<double> y(size_t(img.width) * img.height);
  for (size_t p = 0; p < y.size(); ++p) {
    y[p] = white > 0 ? std::min(img.xyz[3 * p + 1], white) : img.xyz[3 * p + 1];
  }
  return y;
}
}  // namespace

double Speckle(const RenderedImage& img, double white) {
  return Speckle(LuminanceOf(img, white), img.width, img.height);
}

double NoiseEstimate(const RenderedImage& img, double white) {
  const std::vector<double> y = LuminanceOf(img, white);
  const std::vector<bool> lit = LitPixels(y);
  // Only the pixels that see an object: the environment and the lights seen directly are
  // exact, and counting them would let a small noisy object pass in a bright surround.
  bool objects = false;
  for (int o : img.object) objects |= o >= 0;
  double se = 0, sum = 0;
  for (size_t p = 0; p < y.size(); ++p) {
    if (!lit[p] || (objects && img.object[p] < 0)) continue;
    const double s = std::sqrt(img.y_variance[p]);
    // A pixel that is white in the picture whatever its noise shows none of it.
    if (!(white > 0 && img.xyz[3 * p + 1] - 2 * s >= white)) se += s;
    sum += y[p];
  }
  return sum > 0 ? se / sum : 0.0;
}

absl::StatusOr<RenderedImage> Render(const Scene& scene, const RenderOptions& opt) {
  if (opt.width <= 0 || opt.height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("size: must be at least 1x1, got ", opt.width, "x", opt.height));
  }
  if (opt.spp <= 0) return absl::InvalidArgumentError(absl::StrCat("spp: must be at least 1"));
  if (opt.noise_target < 0 || !std::isfinite(opt.noise_target)) {
    return absl::InvalidArgumentError("noise target: must be a positive number (e.g. 0.02)");
  }
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  absl::StatusOr<std::vector<client::Xyz>> weights = client::XyzWeightsD65(scene.bins);
  if (!weights.ok()) return weights.status();
  absl::StatusOr<std::unique_ptr<Accel>> accel = Accel::Build(scene);
  if (!accel.ok()) return accel.status();

  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const int bins = int(scene.bins.size());
  Tracer tracer{scene, **accel, opt, LightTable(scene), bins, 1e-5};
  RenderedImage img;
  img.width = opt.width, img.height = opt.height;
  const size_t pixels = size_t(opt.width) * size_t(opt.height);
  img.xyz.assign(3 * pixels, 0.0);
  img.rgb.assign(3 * pixels, 0.0f);
  img.y_variance.assign(pixels, 0.0);
  img.object.assign(pixels, -1);
  img.spp.assign(pixels, 0);
  // Per pixel: its random stream (kept across passes, so the image depends on the seed and the
  // passes' sample counts, never on the threads), sums of XYZ, of Y^2, and the next pass's paths.
  std::vector<Rng> rngs;
  rngs.reserve(pixels);
  for (size_t p = 0; p < pixels; ++p) rngs.emplace_back(opt.seed, p);
  std::vector<double> y_sq(pixels, 0.0);
  std::vector<int> add(pixels, opt.spp);
  std::atomic<uint64_t> segments{0}, shadows{0};
  std::mutex progress_mu;
  const int threads = opt.threads > 0 ? opt.threads : tbb::this_task_arena::max_concurrency();
  tbb::task_arena arena(threads);

  // The object each pixel's centre sees, for per-object statistics (the gallery's CIELAB).
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, opt.height, 1), [&](const tbb::blocked_range<int>& rows) {
          for (int y = rows.begin(); y < rows.end(); ++y) {
            for (int x = 0; x < opt.width; ++x) {
              Vec3 o, d;
              CameraRay(scene.camera, opt.width, opt.height, x + 0.5, y + 0.5, &o, &d);
              Hit h;
              if ((*accel)->Intersect(o, d, 1e-5, INFINITY, &h) && h.light < 0) {
                img.object[size_t(y) * opt.width + x] = h.object;
              }
            }
          }
        });
  });

  std::vector<double> sums(3 * pixels, 0.0);
  uint64_t paths = 0;
  // Polarized paths: per pixel the sums of S0..S3 as XYZ; the camera frame's x is image right
  // (the pixel's ray's y is then image up); in front of the camera a polarizer or nothing.
  const bool polarized = opt.polarized();
  std::vector<double> stokes_sums(polarized ? 12 * pixels : 0, 0.0);
  const Vec3 cam_forward = Normalize(scene.camera.target - scene.camera.eye);
  const Vec3 cam_right = Normalize(Cross(cam_forward, scene.camera.up));
  std::array<double, 16> camera_mueller = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  if (!std::isnan(opt.polarizer_deg)) camera_mueller = LinearPolarizer(Radians(opt.polarizer_deg));
  if (opt.stokes) {
    img.stokes_xyz.assign(12 * pixels, 0.0);
    img.stokes_rgb.assign(12 * pixels, 0.0f);
  }
  for (int pass = 1;; ++pass) {
    std::atomic<int> rows_done{0};
    auto render_rows = [&](const tbb::blocked_range<int>& rows) {
      std::vector<double> L(bins), Ls(polarized ? 4 * size_t(bins) : 0);
      uint64_t seg = 0, sh = 0;
      for (int y = rows.begin(); y < rows.end(); ++y) {
        for (int x = 0; x < opt.width; ++x) {
          const size_t p = size_t(y) * opt.width + x;
          Rng& rng = rngs[p];
          for (int s = 0; s < add[p]; ++s) {
            std::fill(L.begin(), L.end(), 0.0);
            Vec3 o, d;
            CameraRay(scene.camera, opt.width, opt.height, x + rng.Uniform(), y + rng.Uniform(), &o,
                      &d);
            double X = 0, Y = 0, Z = 0;
            if (!polarized) {
              tracer.Trace(o, d, rng, L.data(), &seg, &sh);
              for (int b = 0; b < bins; ++b) {
                X += L[b] * (*weights)[b].x;
                Y += L[b] * (*weights)[b].y;
                Z += L[b] * (*weights)[b].z;
              }
            } else {
              std::fill(Ls.begin(), Ls.end(), 0.0);
              const Vec3 x_cam = Normalize(cam_right - d * Dot(d, cam_right));
              tracer.Trace(o, d, rng, L.data(), &seg, &sh, Ls.data(), x_cam, camera_mueller.data());
              for (int i = 0; i < 4; ++i) {
                double Xi = 0, Yi = 0, Zi = 0;
                for (int b = 0; b < bins; ++b) {
                  Xi += Ls[4 * b + i] * (*weights)[b].x;
                  Yi += Ls[4 * b + i] * (*weights)[b].y;
                  Zi += Ls[4 * b + i] * (*weights)[b].z;
                }
                double* st = &stokes_sums[12 * p + 3 * i];
                st[0] += Xi, st[1] += Yi, st[2] += Zi;
                if (i == 0) X = Xi, Y = Yi, Z = Zi;
              }
            }
            sums[3 * p] += X, sums[3 * p + 1] += Y, sums[3 * p + 2] += Z;
            y_sq[p] += Y * Y;
          }
          img.spp[p] += uint32_t(add[p]);
          const double n = img.spp[p];
          if (n == 0) continue;
          const client::Xyz xyz{sums[3 * p] / n, sums[3 * p + 1] / n, sums[3 * p + 2] / n};
          img.xyz[3 * p] = xyz.x, img.xyz[3 * p + 1] = xyz.y, img.xyz[3 * p + 2] = xyz.z;
          const client::Rgb rgb = client::XyzToLinearSrgb(xyz);
          img.rgb[3 * p] = float(rgb.r), img.rgb[3 * p + 1] = float(rgb.g);
          img.rgb[3 * p + 2] = float(rgb.b);
          const double mean = xyz.y;
          img.y_variance[p] =
              n > 1 ? std::max(0.0, (y_sq[p] - n * mean * mean) / (n - 1)) / n : 0.0;
          if (opt.stokes) {
            for (int i = 0; i < 4; ++i) {
              const double* st = &stokes_sums[12 * p + 3 * i];
              const client::Xyz si{st[0] / n, st[1] / n, st[2] / n};
              double* sx = &img.stokes_xyz[12 * p + 3 * i];
              sx[0] = si.x, sx[1] = si.y, sx[2] = si.z;
              const client::Rgb c = client::XyzToLinearSrgb(si);
              float* sr = &img.stokes_rgb[12 * p + 3 * i];
              sr[0] = float(c.r), sr[1] = float(c.g), sr[2] = float(c.b);
            }
          }
        }
        const int done = ++rows_done;
        if (opt.progress) {
          std::lock_guard<std::mutex> lock(progress_mu);
          opt.progress(done, opt.height);
        }
      }
      segments += seg;
      shadows += sh;
    };
    const double pass_start = elapsed();
    uint64_t pass_paths = 0;
    for (int a : add) pass_paths += uint64_t(a);
    arena.execute(
        [&] { tbb::parallel_for(tbb::blocked_range<int>(0, opt.height, 1), render_rows); });
    paths += pass_paths;
    img.passes = pass;
    img.noise = NoiseEstimate(img, opt.display_white);
    if (opt.noise_target == 0) break;
    img.reached_target = img.noise <= opt.noise_target;

    // The next pass. The lit pixels' sum of standard errors must come down to
    // S = target * (their sum of Y); n_p = c sigma_p^(2/3) with c = (sum sigma^(2/3) / S)^2
    // minimises the total paths for it (Lagrange), sigma_p the per-path standard deviation. A
    // pixel's sigma from few paths misses rare bright paths, so it is at least the mean of its
    // 3x3 neighbourhood's.
    const std::vector<double> yv = LuminanceOf(img, opt.display_white);
    std::vector<bool> lit = LitPixels(yv);
    bool objects = false;
    for (int o : img.object) objects |= o >= 0;
    if (objects) {
      for (size_t p = 0; p < pixels; ++p) lit[p] = lit[p] && img.object[p] >= 0;  // as the estimate
    }
    std::vector<double> sigma(pixels, 0.0);
    for (size_t p = 0; p < pixels; ++p) {
      sigma[p] = std::sqrt(img.y_variance[p] * img.spp[p]);
      const double w = opt.display_white;
      if (w > 0 && img.xyz[3 * p + 1] - 2 * std::sqrt(img.y_variance[p]) >= w) sigma[p] = 0;
    }
    double s23 = 0, y_lit = 0;
    std::vector<double> reg(pixels, 0.0);
    // A pixel next to a lit one is refined too: one whose first paths all came back dark (a
    // shadow lit by a little sky) would otherwise stay a black dot.
    std::vector<bool> refine(pixels, false);
    for (int y = 0; y < opt.height; ++y) {
      for (int x = 0; x < opt.width; ++x) {
        const size_t p = size_t(y) * opt.width + x;
        double nb = 0;
        int k = 0;
        bool near_lit = false;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int yy = y + dy, xx = x + dx;
            if (yy < 0 || xx < 0 || yy >= opt.height || xx >= opt.width) continue;
            const size_t q = size_t(yy) * opt.width + xx;
            nb += sigma[q], ++k;
            near_lit |= lit[q];
          }
        }
        if (!near_lit) continue;
        refine[p] = true;
        reg[p] = std::max(sigma[p], nb / k);
        s23 += std::cbrt(reg[p] * reg[p]);
        if (lit[p]) y_lit += yv[p];
      }
    }
    const double S = opt.noise_target * y_lit;
    const double c = S > 0 ? (s23 / S) * (s23 / S) : 0.0;
    uint64_t planned_left = 0;
    bool any = false;
    for (size_t p = 0; p < pixels; ++p) {
      add[p] = 0;
      if (!refine[p]) continue;
      const double want = std::min<double>(opt.max_spp, 1.1 * c * std::cbrt(reg[p] * reg[p]));
      if (want <= img.spp[p]) continue;
      planned_left += uint64_t(want - img.spp[p]);
      // At most four times what the pixel has, so sigma is re-estimated on the way.
      add[p] = int(std::min<double>(want - img.spp[p], 3.0 * img.spp[p]) + 0.999);
      any |= add[p] > 0;
    }
    const double per_path = pass_paths > 0 ? (elapsed() - pass_start) / double(pass_paths) : 0.0;
    const bool out_of_time = opt.max_seconds > 0 && elapsed() >= opt.max_seconds;
    const bool stop = img.reached_target || !any || out_of_time;
    if (opt.pass_report) {
      opt.pass_report({pass, double(paths) / double(pixels), img.noise, elapsed(),
                       stop ? 0.0 : per_path * double(planned_left)});
    }
    if (stop) break;
  }
  img.paths = paths;
  img.segments = segments;
  img.shadow_rays = shadows;
  img.seconds = elapsed();
  return img;
}

absl::StatusOr<IntersectTiming> TimeCameraIntersections(const Scene& scene, int width, int height,
                                                        uint64_t count) {
  absl::StatusOr<std::unique_ptr<Accel>> accel = Accel::Build(scene);
  if (!accel.ok()) return accel.status();
  Rng rng(1, 0);
  IntersectTiming t;
  const auto start = std::chrono::steady_clock::now();
  for (uint64_t i = 0; i < count; ++i) {
    Vec3 o, d;
    CameraRay(scene.camera, width, height, rng.Uniform() * width, rng.Uniform() * height, &o, &d);
    Hit h;
    t.hits += (*accel)->Intersect(o, d, 1e-5, INFINITY, &h);
  }
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return t;
}

}  // namespace gonio::render
