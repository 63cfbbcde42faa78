// Polarized rendering (issue 32 item 3, `gonio render --stokes` and `--polarizer`): paths carry
// Stokes vectors through the Mueller BRDFs of polarimetric databases. A smooth black dielectric
// (n 1.5, traced by the real tracer with Mueller records) under a small light: its highlight's
// degree of linear polarization is Fresnel's |Rs - Rp| / (Rs + Rp), its angle of polarization is
// the s direction (normal to the plane of incidence) as the camera sees it, and at Brewster's
// angle a polarizer turned parallel to the plane of incidence turns the highlight off; Malus:
// the image through a polarizer at angle a is (S0 + S1 cos 2a + S2 sin 2a) / 2 pixel by pixel;
// S0 of a Stokes render is the plain render bit for bit; a depolarizing floor leaves S1 = S2 =
// S3 = 0; the EXR's layers read back with an independent reader (tests/render/exr_read.py).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../storage/traced.h"
#include "gonio/render/image.h"
#include "gonio/render/renderer.h"
#include "gonio/render/scenes.h"
#include "render_test_util.h"

namespace gonio::render {
namespace {

constexpr double kIndex = 1.5;
const double kBrewsterDeg = Degrees(std::atan(kIndex));  // 56.31

proto::Material BlackDielectric() {
  proto::Material m;
  m.set_name("black-dielectric-1.5");
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(kIndex);
  return m;
}

// A polarimetric database of the smooth dielectric at the given incident thetas.
std::shared_ptr<const Bsdf> Dielectric(const std::vector<double>& thetas) {
  proto::SamplingPlan plan = testing::MakePlan(thetas, 16, 4);
  plan.set_polarimetric(true);
  storage::BrdfDatabase db = testing::TraceJob(BlackDielectric(), plan);
  std::shared_ptr<const Bsdf> m = testing::DatabaseMaterial(db.sphere);
  EXPECT_TRUE(m->polarizing());
  return m;
}

struct Fresnel {
  double rs, rp;  // intensity reflectances
};
Fresnel FresnelOf(double theta_deg) {
  const double ci = std::cos(Radians(theta_deg)), st = std::sin(Radians(theta_deg)) / kIndex;
  const double ct = std::sqrt(1 - st * st);
  const double rs = (ci - kIndex * ct) / (ci + kIndex * ct);
  const double rp = (kIndex * ci - ct) / (kIndex * ci + ct);
  return {rs * rs, rp * rp};
}

// A large plane of `material` at z = 0 seen from `view_deg` off the normal (in the y-z plane,
// from -y) by a narrow camera 20 units away, rolled by `roll_deg` about its axis so the plane
// of incidence is not upright in the picture; a small square light at the mirror direction.
Scene PlaneUnderSmallLight(std::shared_ptr<const Bsdf> material, double view_deg, double roll_deg,
                           const std::vector<proto::WavelengthBin>& bins) {
  Scene s;
  s.bins = bins;
  s.materials = {std::move(material)};
  Object plane;
  plane.kind = Object::Kind::kMesh;
  plane.mesh = QuadMesh({-20, -20, 0}, {40, 0, 0}, {0, 40, 0});
  s.objects = {plane};
  const double t = Radians(view_deg);
  const Vec3 eye = Vec3(0, -std::sin(t), std::cos(t)) * 20.0;
  const Vec3 forward = Normalize(-eye);
  const Vec3 right0 = Normalize(Cross(forward, Vec3(0, 0, 1)));
  const Vec3 up0 = Cross(right0, forward);
  const double r = Radians(roll_deg);
  s.camera = {eye, {0, 0, 0}, up0 * std::cos(r) + right0 * std::sin(r), 8};
  // The light: 0.6 across at 20 units (1.7 degrees), facing the origin.
  const Vec3 towards_light(0, std::sin(t), std::cos(t));
  const Vec3 u = Vec3(0, std::cos(t), -std::sin(t)) * 0.6, v = Vec3(0.6, 0, 0);
  EXPECT_GT(Dot(Cross(u, v), -towards_light), 0.99 * 0.36);
  s.lights = {
      {towards_light * 20.0 - u * 0.5 - v * 0.5, u, v, std::vector<double>(bins.size(), 200)}};
  return s;
}

// The geometric angle of polarization of s-polarized light at pixel (x, y): the direction
// normal to the plane of incidence (holding the plane's normal and the pixel's ray), in the
// camera's frame x = image right, y = image up (projected normal to the ray), in degrees.
double SAngleDeg(const Camera& cam, int w, int h, int x, int y) {
  Vec3 o, d;
  CameraRay(cam, w, h, x + 0.5, y + 0.5, &o, &d);
  const Vec3 forward = Normalize(cam.target - cam.eye);
  const Vec3 right = Normalize(Cross(forward, cam.up));
  const Vec3 xc = Normalize(right - d * Dot(d, right)), yc = Cross(-d, xc);
  const Vec3 s = Normalize(Cross(Vec3(0, 0, 1), d));
  return Degrees(std::atan2(Dot(s, yc), Dot(s, xc)));
}

// a - b as angles of polarization (modulo 180), in (-90, 90].
double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 180.0);
  if (d > 90) d -= 180;
  if (d <= -90) d += 180;
  return d;
}

double StokesY(const RenderedImage& img, size_t p, int i) {
  return img.stokes_xyz[12 * p + 3 * i + 1];
}

// The highlight: pixels whose S0 luminance is above half the brightest.
std::vector<size_t> Highlight(const RenderedImage& img) {
  double peak = 0;
  for (size_t p = 0; p < img.spp.size(); ++p) peak = std::max(peak, img.xyz[3 * p + 1]);
  std::vector<size_t> px;
  for (size_t p = 0; p < img.spp.size(); ++p) {
    if (img.xyz[3 * p + 1] > 0.5 * peak) px.push_back(p);
  }
  return px;
}

struct PlaneCase {
  double view_deg;
  RenderedImage stokes;
  Scene scene;
  RenderOptions opt;
};

PlaneCase RenderPlane(double view_deg, double roll_deg) {
  std::shared_ptr<const Bsdf> m = Dielectric({view_deg});
  const auto* db = dynamic_cast<const DatabaseBsdf*>(m.get());
  PlaneCase c{view_deg, {}, PlaneUnderSmallLight(m, view_deg, roll_deg, BinsOf(db->query())), {}};
  c.opt.width = 48, c.opt.height = 36, c.opt.spp = 8, c.opt.seed = 3, c.opt.stokes = true;
  absl::StatusOr<RenderedImage> img = Render(c.scene, c.opt);
  EXPECT_TRUE(img.ok()) << img.status();
  if (img.ok()) c.stokes = *std::move(img);
  return c;
}

// Writes a picture of the light through the polarizer into $GONIO_TEST_PNG_DIR (to look at).
void MaybeWritePng(const RenderedImage& img, const std::string& name) {
  const char* dir = std::getenv("GONIO_TEST_PNG_DIR");
  if (!dir || !*dir) return;
  const absl::Status s =
      WriteImage(std::string(dir) + "/" + name, {img.width, img.height, img.rgb});
  EXPECT_TRUE(s.ok()) << s;
}

// The highlight's DoLP and AoP against Fresnel and the geometry, at Brewster's angle (fully s)
// and at 70 degrees (DoLP 0.7516); the camera rolled by 30 degrees, so the s direction is not
// image right: a renderer that left the Stokes vector in the surface's s/p frame would report
// AoP 0 there.
TEST(StokesRender, HighlightDolpIsFresnelsAndAopIsTheSDirection) {
  for (double view : {kBrewsterDeg, 70.0}) {
    SCOPED_TRACE(view);
    const PlaneCase c = RenderPlane(view, 30);
    const RenderedImage& img = c.stokes;
    ASSERT_EQ(img.stokes_xyz.size(), 12 * img.spp.size());
    const std::vector<size_t> hl = Highlight(img);
    ASSERT_GE(hl.size(), 4u);
    const Fresnel fr = FresnelOf(view);
    const double dolp_expected = (fr.rs - fr.rp) / (fr.rs + fr.rp);
    double worst_dolp = 0, worst_aop = 0, s3 = 0, s0 = 0;
    for (size_t p : hl) {
      const double S0 = StokesY(img, p, 0), S1 = StokesY(img, p, 1), S2 = StokesY(img, p, 2);
      const double dolp = std::hypot(S1, S2) / S0;
      const double aop = 0.5 * Degrees(std::atan2(S2, S1));
      const double s_angle =
          SAngleDeg(c.scene.camera, img.width, img.height, int(p % img.width), int(p / img.width));
      worst_dolp = std::max(worst_dolp, std::abs(dolp - dolp_expected));
      worst_aop = std::max(worst_aop, std::abs(AngleDiffDeg(aop, s_angle)));
      s3 += std::abs(StokesY(img, p, 3)), s0 += S0;
    }
    std::printf(
        "theta %.2f: %zu highlight pixels, DoLP expected %.6f, worst |error| %.2e; "
        "worst AoP error %.3f deg; sum|S3|/sum S0 %.2e\n",
        view, hl.size(), dolp_expected, worst_dolp, worst_aop, s3 / s0);
    // Every path that reaches the highlight carries the mirror record's normalised matrix (its
    // DoLP Fresnel's within 1e-15 here), so the pixels carry no Monte Carlo noise in DoLP: what
    // is left is the spread of the s direction over a pixel's paths (about 0.1 degree), whose
    // Stokes vectors add to a slightly smaller DoLP, 1 - cos 2(0.1 deg): 3e-6 at Brewster, 7e-7
    // at 70 degrees. In the surface's own frame (no rotation to the camera's) it would be 0.
    EXPECT_LT(worst_dolp, 2e-5);
    // The s direction turns across the highlight (the camera's 8-degree view): each pixel's own is
    // checked at its centre, its paths spread over the pixel (0.16 degrees of it).
    EXPECT_LT(worst_aop, 0.3);
    // A dielectric's reflection has no retardance (rs, rp real): no circular part.
    EXPECT_LT(s3 / s0, 1e-9);
  }
}

// A polarizer parallel to the plane of incidence (perpendicular to the s direction) passes the
// p part alone: at Brewster nothing. Its intensity over the highlight against the crossed
// orientation (along s) is Rp / Rs, 0 at the sampled atan(1.5) = 56.31 degrees; the bound allows
// the polarizer's misalignment over the highlight (each pixel's s direction differs from the centre
// one by up to two degrees: sin^2 of it, 1.1e-3 here) computed pixel by pixel; within 1e-4 (the
// pixels' jittered paths see their own s directions, 3e-5 of it).
TEST(StokesRender, PolarizerParallelToThePlaneOfIncidenceTurnsTheBrewsterHighlightOff) {
  const PlaneCase c = RenderPlane(kBrewsterDeg, 30);
  const std::vector<size_t> hl = Highlight(c.stokes);
  ASSERT_GE(hl.size(), 4u);
  const int w = c.stokes.width, h = c.stokes.height;
  const double s_centre = SAngleDeg(c.scene.camera, w, h, w / 2, h / 2);
  double intensity[2] = {0, 0}, bound_num = 0, bound_den = 0;
  for (int k = 0; k < 2; ++k) {
    RenderOptions o = c.opt;
    o.stokes = false;
    o.polarizer_deg = s_centre + (k == 0 ? 90 : 0);  // parallel to the plane; crossed (along s)
    absl::StatusOr<RenderedImage> img = Render(c.scene, o);
    ASSERT_TRUE(img.ok()) << img.status();
    MaybeWritePng(*img, k == 0 ? "brewster-polarizer-parallel.png" : "brewster-polarizer-s.png");
    for (size_t p : hl) intensity[k] += img->xyz[3 * p + 1];
  }
  const Fresnel fr = FresnelOf(kBrewsterDeg);
  const double dolp = (fr.rs - fr.rp) / (fr.rs + fr.rp);
  for (size_t p : hl) {
    const double d = Radians(SAngleDeg(c.scene.camera, w, h, int(p % w), int(p / w)) - s_centre);
    const double S0 = c.stokes.xyz[3 * p + 1];
    bound_num += S0 * (1 - dolp * std::cos(2 * d)) / 2;
    bound_den += S0 * (1 + dolp * std::cos(2 * d)) / 2;
  }
  const double ratio = intensity[0] / intensity[1], expected = bound_num / bound_den;
  std::printf(
      "Brewster highlight through a polarizer: parallel/crossed %.3e (closed form with "
      "the pixels' misalignment %.3e; Rp/Rs %.1e)\n",
      ratio, expected, fr.rp / fr.rs);
  EXPECT_GT(intensity[1], 0.3 * bound_den / (1 + dolp)) << "the crossed polarizer passes s light";
  EXPECT_NEAR(ratio, expected, 1e-4);
  EXPECT_LT(ratio, 2e-3);
}

// Malus: through an ideal polarizer at angle a the camera sees (S0 + S1 cos 2a + S2 sin 2a) / 2,
// pixel by pixel (the same seed gives the same paths), on the 70-degree plane where the light is
// partly polarized, and on a sphere under the window (every angle of incidence and every
// direction of s at once).
TEST(StokesRender, ImageThroughAPolarizerIsMalusOfTheStokesImages) {
  const PlaneCase c = RenderPlane(70, 30);
  std::shared_ptr<const Bsdf> sphere_m = Dielectric({0, 20, 40, 60, 80});
  const auto* db = dynamic_cast<const DatabaseBsdf*>(sphere_m.get());
  absl::StatusOr<Scene> sphere =
      BuildStandardScene({"sphere", "window", "none"}, sphere_m, BinsOf(db->query()));
  ASSERT_TRUE(sphere.ok()) << sphere.status();
  RenderOptions so = c.opt;
  so.width = 40, so.height = 30, so.spp = 4;
  absl::StatusOr<RenderedImage> sphere_stokes = Render(*sphere, so);
  ASSERT_TRUE(sphere_stokes.ok()) << sphere_stokes.status();
  struct Case {
    const Scene* scene;
    const RenderedImage* stokes;
    RenderOptions opt;
    const char* name;
  };
  for (const Case& k :
       {Case{&c.scene, &c.stokes, c.opt, "plane"}, Case{&*sphere, &*sphere_stokes, so, "sphere"}}) {
    double peak = 0, worst = 0;
    for (size_t p = 0; p < k.stokes->spp.size(); ++p) {
      peak = std::max(peak, k.stokes->xyz[3 * p + 1]);
    }
    for (double a : {0.0, 30.0, 45.0, 100.0, 150.0}) {
      RenderOptions o = k.opt;
      o.stokes = false;
      o.polarizer_deg = a;
      absl::StatusOr<RenderedImage> img = Render(*k.scene, o);
      ASSERT_TRUE(img.ok()) << img.status();
      if (std::string(k.name) == "sphere")
        MaybeWritePng(*img, "sphere-polarizer-" + std::to_string(int(a)) + ".png");
      const double c2 = std::cos(2 * Radians(a)), s2 = std::sin(2 * Radians(a));
      for (size_t p = 0; p < img->spp.size(); ++p) {
        for (int ch = 0; ch < 3; ++ch) {
          const double* st = &k.stokes->stokes_xyz[12 * p];
          const double malus = 0.5 * (st[ch] + c2 * st[3 + ch] + s2 * st[6 + ch]);
          worst = std::max(worst, std::abs(img->xyz[3 * p + ch] - malus));
        }
      }
    }
    std::printf("%s: Malus worst |I(a) - (S0 + S1 cos 2a + S2 sin 2a)/2| = %.2e of peak Y %.3g\n",
                k.name, worst, peak);
    EXPECT_LT(worst, 1e-12 * peak) << k.name;
  }
}

// S0 of a Stokes render is the plain render bit for bit on a scene where at most one vertex of
// a path polarizes (a convex polarimetric sphere over a Lambertian floor under a window): the
// Stokes products meet exact zeros everywhere else. The floor, an ideal depolarizer, shows
// S1 = S2 = S3 = 0 exactly, also where it reflects the sphere's polarized light; the sphere shows
// polarization.
TEST(StokesRender, S0IsThePlainRenderAndTheDepolarizingFloorIsUnpolarized) {
  std::shared_ptr<const Bsdf> m = Dielectric({0, 20, 40, 60, 80});
  const auto* db = dynamic_cast<const DatabaseBsdf*>(m.get());
  absl::StatusOr<Scene> scene =
      BuildStandardScene({"sphere", "window", "none"}, m, BinsOf(db->query()));
  ASSERT_TRUE(scene.ok()) << scene.status();
  RenderOptions o;
  o.width = 40, o.height = 30, o.spp = 6, o.seed = 11;
  absl::StatusOr<RenderedImage> plain = Render(*scene, o);
  ASSERT_TRUE(plain.ok()) << plain.status();
  o.stokes = true;
  absl::StatusOr<RenderedImage> stokes = Render(*scene, o);
  ASSERT_TRUE(stokes.ok()) << stokes.status();
  EXPECT_TRUE(plain->stokes_xyz.empty());
  size_t differ = 0, floor_polarized = 0, floor_pixels = 0;
  double sphere_lin = 0, sphere_s0 = 0;
  for (size_t p = 0; p < plain->spp.size(); ++p) {
    for (int ch = 0; ch < 3; ++ch) {
      differ += plain->xyz[3 * p + ch] != stokes->xyz[3 * p + ch];
      differ += plain->rgb[3 * p + ch] != stokes->rgb[3 * p + ch];
      differ += stokes->stokes_xyz[12 * p + ch] != stokes->xyz[3 * p + ch];
    }
    differ += plain->y_variance[p] != stokes->y_variance[p];
    // The floor, away from the sphere's outline (a pixel's jittered paths may hit the sphere).
    const int x = int(p % o.width), y = int(p / o.width);
    bool floor_only = x > 0 && y > 0 && x + 1 < o.width && y + 1 < o.height;
    for (int dy = -1; dy <= 1 && floor_only; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        floor_only = floor_only && stokes->object[size_t(y + dy) * o.width + x + dx] == 1;
      }
    }
    if (floor_only) {
      ++floor_pixels;
      for (int k = 3; k < 12; ++k) floor_polarized += stokes->stokes_xyz[12 * p + k] != 0;
    } else if (stokes->object[p] == 0) {
      sphere_lin += std::hypot(StokesY(*stokes, p, 1), StokesY(*stokes, p, 2));
      sphere_s0 += StokesY(*stokes, p, 0);
    }
  }
  std::printf(
      "S0 vs plain: %zu differing values; floor %zu pixels, %zu nonzero S1..S3; sphere "
      "DoLP of the summed Stokes %.3f\n",
      differ, floor_pixels, floor_polarized, sphere_lin / sphere_s0);
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(floor_pixels, 100u);
  EXPECT_EQ(floor_polarized, 0u);
  EXPECT_GT(sphere_lin / sphere_s0, 0.05) << "the sphere's reflection is polarized";
}

// The renderer's Mueller BRDF is the light's own path. It asks the query from the view (in =
// wo, as for power) and turns the matrix round by reciprocity, Q M^T Q; that must equal asking
// the query for the light's path directly, EvaluateMueller(in = wi, out = wo), in the same
// frames. On a rough dielectric at pairs out of the plane of incidence the two sides' s
// directions turn differently, so the plain matrix without the transpose differs by far more: it
// flips the sign of every element that the frames' rotations mix in (m02, m12, m20, m21 ...).
// The frames are turned by arbitrary angles (the query rotates them). What is left is the
// database's own non-reciprocity at these pairs between cells (up to 0.18 here; e.g. the
// diattenuation |(m01, m02)| / m00 is 0.39 one way and 0.35 the other at 20 and 40 degrees, 120
// apart, with 20000 or 100000 rays alike), which the tolerance allows; every element above 0.1
// must have the sign of the light's path.
TEST(StokesRender, MaterialMuellerIsTheLightsPathByReciprocity) {
  proto::SamplingPlan plan = testing::MakePlan({20, 40}, 20000, 2);
  plan.set_polarimetric(true);
  storage::BrdfDatabase db = testing::TraceJob(testing::Preset("rough-interface-3"), plan);
  std::shared_ptr<const Bsdf> m = testing::DatabaseMaterial(db.sphere);
  const auto* dbm = dynamic_cast<const DatabaseBsdf*>(m.get());
  ASSERT_TRUE(m->polarizing());
  const storage::BrdfQuery& q = dbm->query();
  auto turned = [](const Vec3& w, double deg) {
    const Vec3 s = Normalize(Cross(Vec3(0, 0, 1), w)), p = Cross(w, s);
    return s * std::cos(Radians(deg)) + p * std::sin(Radians(deg));
  };
  double worst = 0, worst_plain = 0;
  int signs = 0, signs_plain = 0, compared = 0;
  struct Pair {
    double to, po, ti, pi;
  };
  for (const Pair& pr :
       {Pair{20, 0, 40, 120}, Pair{40, 0, 20, 230}, Pair{20, 0, 40, 250}, Pair{40, 0, 20, 140}}) {
    const Vec3 wo = DirectionFromAngles(pr.to, pr.po), wi = DirectionFromAngles(pr.ti, pr.pi);
    const Vec3 x_o = turned(wo, 25), x_i = turned(wi, -40);
    std::vector<double> f(q.bins()), mr(16 * q.bins()), md(16 * q.bins()), mp(16 * q.bins());
    m->Evaluate(wo, wi, f.data());
    m->Mueller(wo, wi, x_o, x_i, f.data(), mr.data());
    ASSERT_TRUE(q.EvaluateMueller(wi, wo, x_i, x_o, md.data()).ok());
    ASSERT_TRUE(q.EvaluateMueller(wo, wi, x_o, x_i, mp.data()).ok());  // not turned round
    for (int b = 0; b < q.bins(); ++b) {
      ASSERT_GT(mr[16 * b], 0);
      for (int k = 1; k < 16; ++k) {
        const double r = mr[16 * b + k] / mr[16 * b], d = md[16 * b + k] / md[16 * b];
        worst = std::max(worst, std::abs(r - d));
        const double p = mp[16 * b + k] / mp[16 * b];
        worst_plain = std::max(worst_plain, std::abs(p - d));
        if (std::abs(d) > 0.1) {
          ++compared;
          signs += (r > 0) != (d > 0);
          signs_plain += (p > 0) != (d > 0);
        }
      }
    }
  }
  std::printf(
      "normalised Mueller, renderer's (Q M^T Q) vs the light's path: worst %.4f, %d of %d "
      "signs differ; without the transpose %.4f, %d signs differ\n",
      worst, signs, compared, worst_plain, signs_plain);
  EXPECT_LT(worst, 0.25);
  EXPECT_EQ(signs, 0);
  EXPECT_GT(compared, 40);
}

// The EXR of the four Stokes images, read back by a reader written from the file format's
// definition (not the OpenEXR library): layers S0..S3 with R, G, B each, plus R, G, B (= S0),
// the values those of the render.
TEST(StokesExr, LayersReadBackWithAnIndependentReader) {
  const PlaneCase c = RenderPlane(70, 30);
  const RenderedImage& img = c.stokes;
  const std::string dir = ::testing::TempDir();
  const std::string exr = dir + "/stokes_test.exr", raw = dir + "/stokes_test.raw",
                    json = dir + "/stokes_test.json";
  ASSERT_TRUE(WriteStokesExr(exr, img.width, img.height, img.stokes_rgb).ok());
  const std::string cmd = std::string("/usr/bin/python3 ") + GONIO_SOURCE_DIR +
                          "/tests/render/exr_read.py " + exr + " " + raw + " > " + json;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream jin(json);
  const std::string header((std::istreambuf_iterator<char>(jin)), std::istreambuf_iterator<char>());
  // OpenEXR keeps channels sorted by name.
  const std::vector<std::string> names = {"B",    "G",    "R",    "S0.B", "S0.G",
                                          "S0.R", "S1.B", "S1.G", "S1.R", "S2.B",
                                          "S2.G", "S2.R", "S3.B", "S3.G", "S3.R"};
  std::string listed = "\"channels\": [";
  for (size_t i = 0; i < names.size(); ++i) listed += (i ? ", \"" : "\"") + names[i] + "\"";
  listed += "]";
  EXPECT_NE(header.find(listed), std::string::npos) << header;
  EXPECT_NE(header.find("\"width\": 48, \"height\": 36"), std::string::npos) << header;
  const size_t pixels = size_t(img.width) * img.height;
  std::vector<float> planes(names.size() * pixels);
  std::ifstream rin(raw, std::ios::binary);
  rin.read(reinterpret_cast<char*>(planes.data()), std::streamsize(planes.size() * sizeof(float)));
  ASSERT_TRUE(rin) << "short raw file";
  size_t differ = 0;
  for (size_t k = 0; k < names.size(); ++k) {
    const int stokes = names[k][0] == 'S' ? names[k][1] - '0' : 0;
    const char ch = names[k].back();
    const int c = ch == 'R' ? 0 : ch == 'G' ? 1 : 2;
    for (size_t p = 0; p < pixels; ++p) {
      differ += planes[k * pixels + p] != img.stokes_rgb[12 * p + 3 * stokes + c];
    }
  }
  EXPECT_EQ(differ, 0u);
  std::filesystem::remove(exr), std::filesystem::remove(raw), std::filesystem::remove(json);
}

}  // namespace
}  // namespace gonio::render
