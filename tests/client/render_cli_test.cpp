// `gonio render` and `gonio gallery` through the real binaries: bad input gets a clear error and
// a non-zero exit; `--job ID` over gRPC on loopback renders the same bytes as the downloaded
// file; the tiny gallery writes every picture its index.html lists, and each decodes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gonio/render/image.h"
#include "test_util.h"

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

// A gallery run through the CLI: every picture index.html lists exists and decodes as a PNG,
// and the captions name the materials and the plan.
void CheckGallery(const std::string& size_flag) {
  testing::TempDir dir;
  const auto start = std::chrono::steady_clock::now();
  const testing::CommandResult r =
      testing::Gonio({"gallery", "-o", "g", size_flag, "-q"}, dir.path(), 900);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  std::printf("gallery %s: %.1f s wall\n", size_flag.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  const std::string html = ReadAll(dir.File("g/index.html"));
  const std::regex img(R"re(<img src="([^"]+)")re");
  int count = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), img); it != std::sregex_iterator();
       ++it) {
    const std::string file = dir.File("g/" + (*it)[1].str());
    ASSERT_TRUE(std::filesystem::exists(file)) << file;
    absl::StatusOr<render::Png8> png = render::ReadPng(file);
    ASSERT_TRUE(png.ok()) << png.status();
    EXPECT_GT(png->width, 0);
    ++count;
  }
  EXPECT_EQ(count, 8) << html;  // Figures 6, 7, 8, 9, 10, 12 and 13, and the coated systems
  for (const char* caption :
       {"Figure 6", "Figure 9", "Figure 13", "paint-rough-1.5", "rays per direction",
        "Coated systems", "pearl-3coat", "Materials: thin-film-218.5"}) {
    EXPECT_THAT(html, HasSubstr(caption));
  }
}

// The smallest gallery that still makes every figure.
TEST(Gallery, TinyGalleryWritesEveryListedPictureAndTheyDecode) { CheckGallery("--tiny"); }

// The user's `gonio gallery --quick` as it ships (about 50 s on 2 idle cores).
TEST(Gallery, QuickGalleryWritesEveryListedPictureAndTheyDecode) { CheckGallery("--quick"); }

}  // namespace
}  // namespace gonio
