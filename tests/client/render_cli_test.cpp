// `gonio render` and `gonio gallery` through the real binaries: bad input gets a clear error and
// a non-zero exit; `--job ID` over gRPC on loopback renders the same bytes as the downloaded
// file; the tiny gallery writes every picture its index.html lists, and each decodes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_process.h"
#include "gonio/render/image.h"
#include "gonio/render/renderer.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

// An ideal white Lambertian: no layers over a LAMBERTIAN backing of reflectance 1 (fast to trace).
constexpr char kWhite[] = R"(name: "white-lambertian"
backing { kind: LAMBERTIAN reflectance { wavelength_nm: [550] value: [1.0] } }
)";

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class RenderCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    const std::string m = dir_->Write("white.textproto", kWhite);
    for (auto [name, theta] :
         {std::pair<const char*, const char*>{"white.db", "0,30,60"}, {"oblique.db", "30,45"}}) {
      const testing::CommandResult r = testing::Gonio(
          {"run", m, "--theta", theta, "--rays", "2000", "--wavelengths", "8", "-o", name},
          dir_->path());
      ASSERT_EQ(r.exit_code, 0) << r.Describe();
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* RenderCli::dir_ = nullptr;

TEST_F(RenderCli, RendersEachImageFormat) {
  for (const char* out : {"a.png", "a.exr", "a.pfm"}) {
    const testing::CommandResult r = testing::Gonio(
        {"render", "white.db", "--scene", "sphere", "--size", "8x6", "--spp", "1", "-q", "-o", out},
        dir_->path());
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    EXPECT_THAT(r.out, HasSubstr(std::string("wrote ") + out));
    EXPECT_GT(std::filesystem::file_size(dir_->File(out)), 0u);
  }
  absl::StatusOr<render::Png8> png = render::ReadPng(dir_->File("a.png"));
  ASSERT_TRUE(png.ok()) << png.status();
  EXPECT_EQ(png->width, 8);
  EXPECT_EQ(png->height, 6);
  absl::StatusOr<render::RgbImage> pfm = render::ReadPfm(dir_->File("a.pfm"));
  ASSERT_TRUE(pfm.ok()) << pfm.status();
  EXPECT_EQ(pfm->width, 8);
  EXPECT_EQ(ReadAll(dir_->File("a.exr")).substr(0, 4), std::string("\x76\x2f\x31\x01", 4));
}

TEST_F(RenderCli, UnknownSceneIsAClearError) {
  const testing::CommandResult r =
      testing::Gonio({"render", "white.db", "--scene", "cube", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err,
              HasSubstr("--scene: unknown scene 'cube' (known: sphere, torus, teapot, plane)"));
  EXPECT_FALSE(std::filesystem::exists(dir_->File("x.png")));
}

TEST_F(RenderCli, DatabaseWithoutNeededIncidentDirectionsSaysWhichAreMissing) {
  const testing::CommandResult r =
      testing::Gonio({"render", "oblique.db", "--size", "8x6", "-o", "x.png"}, dir_->path());
  EXPECT_NE(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("missing theta 0 (the view straight at an object) and theta 45 to "
                               "60 (oblique views)"));
  EXPECT_THAT(r.err, HasSubstr("the database samples theta 30, 45"));
}

TEST_F(RenderCli, ZeroSizeAndBadOutputAreClearErrors) {
  testing::CommandResult r =
      testing::Gonio({"render", "white.db", "--size", "0x10", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--size: 0x10 must be at least 1x1"));
  r = testing::Gonio({"render", "white.db", "--size", "big", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--size: 'big' is not WIDTHxHEIGHT"));
  r = testing::Gonio({"render", "white.db", "-o", "x.jpg"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("must end in .png, .exr or .pfm"));
  r = testing::Gonio({"render", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("give a database file DB or --job ID"));
  r = testing::Gonio({"render", "white.db", "--spp", "0", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--spp: must be at least 1"));
}

// `--stokes` (issue 32) writes the Stokes layers into an EXR and refuses other formats, naming
// the flag; `--polarizer` writes the picture through it in any format; a database without Mueller
// records renders as a depolarizer, and the command says so.
TEST_F(RenderCli, StokesWritesExrLayersAndPolarizerAPicture) {
  testing::CommandResult r = testing::Gonio(
      {"render", "white.db", "--size", "8x6", "--spp", "1", "-q", "--stokes", "-o", "s.exr"},
      dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("has no Mueller records (run it with --polarimetric)"));
  const std::string exr = ReadAll(dir_->File("s.exr"));
  for (const char* layer : {"S0.R", "S1.G", "S2.B", "S3.R"}) {
    EXPECT_NE(exr.find(std::string(layer) + '\0'), std::string::npos) << layer;
  }
  r = testing::Gonio({"render", "white.db", "--size", "8x6", "--spp", "1", "-q", "--polarizer",
                      "45", "-o", "p.png"},
                     dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  absl::StatusOr<render::Png8> png = render::ReadPng(dir_->File("p.png"));
  ASSERT_TRUE(png.ok()) << png.status();
  r = testing::Gonio({"render", "white.db", "--stokes", "-o", "s.png"}, dir_->path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--stokes: the four Stokes images are EXR layers: -o must end in "
                               ".exr"));
  EXPECT_FALSE(std::filesystem::exists(dir_->File("s.png")));
}

// Over gRPC: a coordinator and a worker on loopback; `render --job` fetches the finished job's
// database (checksum verified, cached by its SHA-256) and renders the same bytes as rendering
// the file `gonio download` wrote, with the same seed.
TEST_F(RenderCli, JobOverGrpcRendersTheSameBytesAsTheDownloadedFile) {
  testing::TempDir dir;
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  const std::string m = dir.Write("white.textproto", kWhite);
  const std::vector<std::string> remote = {"--coordinator", coordinator.address};
  auto with_remote = [&](std::vector<std::string> args) {
    args.insert(args.end(), remote.begin(), remote.end());
    return args;
  };
  testing::CommandResult submit =
      testing::Gonio(with_remote({"submit", m, "--theta", "0,30,60", "--rays", "2000",
                                  "--wavelengths", "8", "--json"}),
                     dir.path());
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  const std::string job = testing::ParseJson(submit.out)["job_id"].string;

  // No worker yet: the job is queued, and rendering it is a clear error.
  testing::CommandResult early = testing::Gonio(
      with_remote({"render", "--job", job, "--cache-dir", "cache", "-o", "early.png"}), dir.path());
  EXPECT_NE(early.exit_code, 0) << early.Describe();
  EXPECT_THAT(early.err, HasSubstr("job " + job + " is QUEUED"));
  EXPECT_THAT(early.err, HasSubstr("only a SUCCEEDED job has a database to render"));

  testing::BackgroundProcess worker({testing::BinaryPath("gonio-worker"), "--coordinator",
                                     coordinator.address, "--threads", "1", "--name", "w1"},
                                    dir.path(), dir.File("w1"));
  const testing::CommandResult watch = testing::Gonio(with_remote({"watch", job}), dir.path());
  ASSERT_EQ(watch.exit_code, 0) << watch.Describe();

  const std::vector<std::string> flags = {"--scene", "sphere", "--size", "12x9", "--spp",
                                          "2",       "--seed", "5",      "-q"};
  std::vector<std::string> by_job = {"render", "--job", job,      "--cache-dir",
                                     "cache",  "-o",    "job.png"};
  by_job.insert(by_job.end(), flags.begin(), flags.end());
  testing::CommandResult r = testing::Gonio(with_remote(by_job), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();

  r = testing::Gonio(with_remote({"download", job, "-o", "down.db"}), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  std::vector<std::string> by_file = {"render", "down.db", "-o", "file.png"};
  by_file.insert(by_file.end(), flags.begin(), flags.end());
  r = testing::Gonio(by_file, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const std::string a = ReadAll(dir.File("job.png")), b = ReadAll(dir.File("file.png"));
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "render --job and render of the downloaded file differ";

  // The cache holds the database under its SHA-256; a second render reuses it.
  const std::regex sha(R"(sha256 ([0-9a-f]{64}))");
  std::smatch match;
  const testing::CommandResult dl =
      testing::Gonio(with_remote({"download", job, "-o", "again.db"}), dir.path());
  ASSERT_TRUE(std::regex_search(dl.out, match, sha)) << dl.out;
  EXPECT_TRUE(std::filesystem::exists(dir.File("cache/" + match[1].str() + ".db")));
  by_job[6] = "job2.png";
  r = testing::Gonio(with_remote(by_job), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_TRUE(ReadAll(dir.File("job2.png")) == a);
}

// `render --noise`: passes until the target, saying so.
TEST_F(RenderCli, NoiseTargetRendersInPassesAndSaysItReachedIt) {
  const testing::CommandResult r =
      testing::Gonio({"render", "white.db", "--size", "24x18", "--spp", "2", "--noise", "0.05",
                      "--env", "sky", "-o", "n.png"},
                     dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("(target reached)"));
  EXPECT_THAT(r.err, HasSubstr("render: pass 1: 2.0 paths per pixel"));
  EXPECT_THAT(r.err, HasSubstr("estimated"));  // the time left, after the first pass
  const testing::CommandResult bad =
      testing::Gonio({"render", "white.db", "--noise", "2", "-o", "x.png"}, dir_->path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("--noise: must be a fraction between 0 and 1"));
}

// Linear Y of an 8-bit sRGB PNG (IEC 61966-2-1 decoding, BT.709 luminance weights).
std::vector<double> PngLuminance(const render::Png8& png) {
  auto lin = [](uint8_t v) {
    const double c = v / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  std::vector<double> y(size_t(png.width) * png.height);
  for (size_t p = 0; p < y.size(); ++p) {
    y[p] = 0.2126 * lin(png.rgb[3 * p]) + 0.7152 * lin(png.rgb[3 * p + 1]) +
           0.0722 * lin(png.rgb[3 * p + 2]);
  }
  return y;
}

struct GalleryRun {
  std::string html;
  testing::Json figures;
  double seconds = 0;
};

// A gallery run through the CLI: every picture index.html lists exists and decodes as a PNG,
// the captions name the materials and the plan, and figures.json lists the figures in order
// with each panel's material and plan (and CIELAB for a rendered one).
GalleryRun CheckGallery(const testing::TempDir& dir, const std::vector<std::string>& flags,
                        int expected_pictures) {
  GalleryRun run;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> args = {"gallery", "-o", "g", "-q"};
  args.insert(args.end(), flags.begin(), flags.end());
  const testing::CommandResult r = testing::Gonio(args, dir.path(), 900);
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  if (r.exit_code != 0) return run;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("gallery %s: %.1f s wall\n", flags[0].c_str(), run.seconds);
  run.html = ReadAll(dir.File("g/index.html"));
  const std::regex img(R"re(<img src="([^"]+)")re");
  int count = 0;
  for (auto it = std::sregex_iterator(run.html.begin(), run.html.end(), img);
       it != std::sregex_iterator(); ++it) {
    const std::string file = dir.File("g/" + (*it)[1].str());
    EXPECT_TRUE(std::filesystem::exists(file)) << file;
    absl::StatusOr<render::Png8> png = render::ReadPng(file);
    EXPECT_TRUE(png.ok()) << png.status();
    if (png.ok()) {
      EXPECT_GT(png->width, 0);
    }
    ++count;
  }
  EXPECT_EQ(count, expected_pictures) << run.html;
  run.figures = testing::ParseJson(ReadAll(dir.File("g/figures.json")));
  return run;
}

const testing::Json* FindFigure(const testing::Json& figures, const std::string& id) {
  for (const testing::Json& f : figures["figures"].array) {
    if (f["id"].string == id) return &f;
  }
  return nullptr;
}

std::vector<double> PanelChromas(const testing::Json& figure) {
  std::vector<double> c;
  for (const testing::Json& p : figure["panels"].array) {
    const std::vector<double> lab = p["lab"].Numbers();
    c.push_back(std::hypot(lab[1], lab[2]));
  }
  return c;
}

// The smallest gallery that still makes every figure: figures.json in the paper's order, panels
// in the paper's order, CIELAB for the rendered figures and none for Figure 10's plot.
TEST(Gallery, TinyGalleryWritesEveryListedPictureAndFiguresJson) {
  testing::TempDir dir;
  const GalleryRun run = CheckGallery(dir, {"--tiny"}, 9);
  ASSERT_FALSE(run.html.empty());
  for (const char* caption :
       {"Figure 6", "Figure 9", "Figure 13", "paint-rough-1.5", "rays per direction",
        "Coated systems", "pearl-3coat", "Materials: thin-film-218.5", "Figure 11's"}) {
    EXPECT_THAT(run.html, HasSubstr(caption));
  }
  std::vector<std::string> ids;
  for (const testing::Json& f : run.figures["figures"].array) ids.push_back(f["id"].string);
  EXPECT_EQ(ids, (std::vector<std::string>{"6", "7", "8", "9", "10", "11", "12", "13", "coated"}));
  // Figure 11 is gonio section's drawing of Figure 12's paint: a picture, no CIELAB.
  const testing::Json* fig11 = FindFigure(run.figures, "11");
  ASSERT_NE(fig11, nullptr);
  EXPECT_EQ((*fig11)["png"].string, "fig11.png");
  ASSERT_EQ((*fig11)["panels"].array.size(), 1u);
  EXPECT_EQ((*fig11)["panels"].array[0]["material"].string, "iridescent-blue");
  EXPECT_FALSE((*fig11)["panels"].array[0].Has("lab"));
  EXPECT_TRUE(std::filesystem::exists(dir.File("g/fig11.png")));
  const testing::Json* fig6 = FindFigure(run.figures, "6");
  ASSERT_NE(fig6, nullptr);
  EXPECT_EQ((*fig6)["figure"].number, 6);
  EXPECT_EQ((*fig6)["png"].string, "fig6.png");
  std::vector<std::string> materials;
  for (const testing::Json& p : (*fig6)["panels"].array) {
    materials.push_back(p["material"].string);
    EXPECT_EQ(p["lab"].Numbers().size(), 3u);
    EXPECT_GT(p["plan"]["rays"].number, 0);
  }
  EXPECT_EQ(materials, (std::vector<std::string>{"paint-rough-0", "paint-rough-1.5",
                                                 "paint-rough-3", "paint-rough-6"}));
  const testing::Json* fig10 = FindFigure(run.figures, "10");
  ASSERT_NE(fig10, nullptr);
  ASSERT_EQ((*fig10)["panels"].array.size(), 2u);
  EXPECT_EQ((*fig10)["panels"].array[1]["material"].string, "thin-film-586.5");
  EXPECT_FALSE((*fig10)["panels"].array[0].Has("lab"));  // a plot
  EXPECT_EQ((*FindFigure(run.figures, "coated"))["figure"].type, testing::Json::kNull);
}

// --only and --size pick figures and size; an unknown figure is a clear error.
TEST(Gallery, OnlyAndSizePickFiguresAndSize) {
  testing::TempDir dir;
  const GalleryRun run = CheckGallery(dir, {"--tiny", "--only", "6,9", "--size", "64x48"}, 2);
  ASSERT_FALSE(run.html.empty());
  ASSERT_EQ(run.figures["figures"].array.size(), 2u);
  EXPECT_EQ(run.figures["figures"].array[1]["id"].string, "9");
  absl::StatusOr<render::Png8> png = render::ReadPng(dir.File("g/fig9.png"));
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(png->width, 64);
  EXPECT_EQ(png->height, 48);
  const testing::CommandResult bad =
      testing::Gonio({"gallery", "-o", "h", "--tiny", "--only", "6,5"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("--only: unknown figure '5'"));
}

// Issue 30, first day: the gallery says what it computes and shows each preset's progress bar
// (it was minutes of silence), and Figure 11 draws without tracing anything.
TEST(Gallery, ShowsProgressWhileItComputesPresets) {
  testing::TempDir dir;
  const testing::CommandResult r = testing::Gonio(
      {"gallery", "-o", "g", "--tiny", "--only", "10,11", "--size", "64x48"}, dir.path(), 600);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("gallery: computing thin-film-310.5"));
  EXPECT_THAT(r.err, HasSubstr("gallery: computing thin-film-586.5"));
  // The job's progress line, as `gonio run` prints it without a terminal.
  EXPECT_THAT(r.err, ::testing::ContainsRegex(R"(SUCCEEDED \[#+\] +[0-9]+/[0-9]+ tasks 100%)"));
  EXPECT_TRUE(std::filesystem::exists(dir.File("g/fig11.png")));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("computing iridescent-blue")));
}

// The user's `gonio gallery --quick` as it ships, on two threads (the suite's one long test):
// at most 5 minutes of two cores; every rendered picture at least 320x240 with speckle at most 4%,
// measured from the PNG itself; Figure 7's chroma falls strictly with particle size; Figure 6's
// roughest torus is less saturated than the smooth one, or the caption says by how much the physics
// differs and gives the numbers figures.json holds.
TEST(Gallery, QuickGalleryMeetsItsQualityTargets) {
  testing::TempDir dir;
  rusage before{}, after{};
  getrusage(RUSAGE_CHILDREN, &before);
  const GalleryRun run = CheckGallery(dir, {"--quick", "--threads", "2"}, 8);
  getrusage(RUSAGE_CHILDREN, &after);
  ASSERT_FALSE(run.html.empty());
  auto cpu = [](const rusage& r) {
    return double(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
           1e-6 * double(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
  };
  const double cpu_seconds = cpu(after) - cpu(before);
  std::printf("quick gallery: %.0f s wall, %.0f s of CPU (two cores for 5 minutes: 600 s)\n",
              run.seconds, cpu_seconds);
  // Five minutes on two cores, measured as CPU time so that a shared machine's other load does
  // not count; the wall time on an idle two-core machine is about half of it.
  EXPECT_LE(cpu_seconds, 600);
  for (const testing::Json& f : run.figures["figures"].array) {
    if (!f.Has("speckle")) continue;  // a plot
    absl::StatusOr<render::Png8> png = render::ReadPng(dir.File("g/" + f["png"].string));
    ASSERT_TRUE(png.ok()) << png.status();
    const double speckle = render::Speckle(PngLuminance(*png), png->width, png->height);
    std::printf(
        "%s: %dx%d, speckle %.4f (PNG) %.4f (linear), noise %.4f, %.1f paths per pixel, "
        "%.1f s\n",
        f["png"].string.c_str(), png->width, png->height, speckle, f["speckle"].number,
        f["noise"].number, f["mean_spp"].number, f["seconds"].number);
    EXPECT_GE(png->width, 320);
    EXPECT_GE(png->height, 240);
    EXPECT_LE(speckle, 0.04) << f["png"].string;
    EXPECT_LE(f["speckle"].number, 0.04) << f["png"].string;
  }
  for (const char* id : {"6", "7", "8", "9", "10", "11", "12", "13"}) {
    EXPECT_NE(FindFigure(run.figures, id), nullptr) << "figure " << id;
  }
  const std::vector<double> c7 = PanelChromas(*FindFigure(run.figures, "7"));
  const std::vector<double> c6 = PanelChromas(*FindFigure(run.figures, "6"));
  std::printf("Fig. 7 C*ab: %.2f %.2f %.2f %.2f; Fig. 6 C*ab: %.2f %.2f %.2f %.2f\n", c7[0], c7[1],
              c7[2], c7[3], c6[0], c6[1], c6[2], c6[3]);
  ASSERT_EQ(c7.size(), 4u);
  for (int k = 0; k + 1 < 4; ++k) EXPECT_GT(c7[k], c7[k + 1]) << "Fig. 7 panel " << k;
  ASSERT_EQ(c6.size(), 4u);
  const std::string caption6 = (*FindFigure(run.figures, "6"))["caption"].string;
  char numbers[64];
  std::snprintf(numbers, sizeof numbers, "%.1f, %.1f, %.1f, %.1f", c6[0], c6[1], c6[2], c6[3]);
  EXPECT_THAT(caption6, HasSubstr(numbers));
  if (c6[3] < c6[0]) {
    std::snprintf(numbers, sizeof numbers, "%.1f C*ab units", c6[0] - c6[3]);
    EXPECT_THAT(caption6, HasSubstr(std::string("the roughest torus is ") + numbers));
  } else {
    std::snprintf(numbers, sizeof numbers, "%.1f C*ab units more", c6[3] - c6[0]);
    EXPECT_THAT(caption6, HasSubstr(numbers));
  }
}

}  // namespace
}  // namespace gonio
