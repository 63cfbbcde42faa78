// Determinism: a task's capture tree is a pure function of (material, plan, task index); the
// thread count must not change a byte (rays are traced in fixed chunks, combined in ray order).
// Checked on a paint with both of the section 4 random structures: a Gaussian rough top and
// pigment spheres, over several chunks of rays.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "gonio/storage/database.h"
#include "paint_util.h"

namespace gonio::paints {
namespace {

proto::CaptureTree Stripped(proto::CaptureTree t) {
  t.clear_trace_seconds();  // wall time, the one field allowed to differ
  return t;
}

TEST(Determinism, OneAndTwoThreadsGiveByteIdenticalTrees) {
  absl::StatusOr<proto::Material> m = Preset("paint-rough-3");
  ASSERT_TRUE(m.ok()) << m.status();
  const proto::SamplingPlan plan = OnePlan(30.0, 2500, 20);  // three chunks of 1024 rays
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> one = Trace(*m, plan, 1, 3);
  ASSERT_TRUE(one.ok()) << one.status();
  absl::StatusOr<proto::CaptureTree> two = Trace(*m, plan, 2, 3);
  ASSERT_TRUE(two.ok()) << two.status();
  std::printf("paint-rough-3: 2 x %llu rays in %.1f s, %d records, %llu segments\n",
              static_cast<unsigned long long>(plan.rays()), SecondsSince(start),
              one->records_size(), static_cast<unsigned long long>(one->segments()));
  ASSERT_GT(one->records_size(), 0);
  const std::string a = Stripped(*one).SerializeAsString();
  const std::string b = Stripped(*two).SerializeAsString();
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b) << "capture trees differ between 1 and 2 threads";
  // A different task index is a different random stream: the trees must differ.
  absl::StatusOr<proto::CaptureTree> other = Trace(*m, plan, 2, 4);
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_NE(Stripped(*other).SerializeAsString(), a);
}

// Issue 28: "a material without the new fields traces bit for bit as today". The capture trees
// of small tasks of presets that use none of the fields of issue 28 (constant indices only), by
// SHA-256 of their serialization, are those the tracer gave at bdb8225, before any of issue 28
// was built (the same test source was built and run there). A change that moves a legacy trace,
// even by one bit, fails here; one that means to must say why and update the table. The trees do
// not depend on the ray kernels Embree picks: with isa=sse4.2 forced here they hash the same.
// Issue 31 moved two on purpose: its default tree splits where a pigment parts the bins
// (plan.spectral_splits, worker/ray_tree.h kSpectralSplits), which the 80 um spheres of
// paint-rough-3 and clearcoat-paint do. With plan.spectral_splits 0 (the tree before issue 31)
// every preset still traces as at bdb8225; by default those two trace as `issue31` says.
TEST(Determinism, LegacyMaterialsTraceBitForBitAsBeforeRealOpticalConstants) {
  struct Case {
    const char* preset;
    double theta;
    uint64_t rays;
    const char* sha256;
    const char* issue31 = nullptr;  // the default tree's since issue 31, where it differs
  };
  const Case cases[] = {
      {"thin-film-310.5", 30, 200,
       "0121e5c9e78e21f4112b0bc81d65947900d7d0067af4b5afe0de7da661051e2b"},
      {"paint-rough-3", 30, 300, "89d04681bc2cfd5e10c05e461b2e2a3a5ab320adb101b4d334582ff70b1b9ba5",
       "6d04da0e628e81709693851692d1b63a90a388a12ad4c1c31aeda6ec21cdba17"},
      {"pearl", 0, 200, "fcdeb574f26b9709987021ec5a39111d7d15535cd4d56355bcd697290f3a7867"},
      {"rough-interface-3", 45, 500,
       "1d58e6a419b0a7817107abcc97fa5ac3dc6020b62731844a16189e1e45479a77"},
      {"sunglasses", 0, 300, "546388641a85c248941a92393b6967f8d7f9996b0e914223e4b525b9b54c755c"},
      {"clearcoat-paint", 30, 200,
       "a388db656733282636ed05b76c5bb038008021bc0898b0e5ea12045eed45f685",
       "9be572eaca5caf355668b2a07713ef155ec1cc921ea3005b63575d932bac6e16"},
      {"paint-particle-10", 60, 200,
       "2219ed0aab734bfa1f97a03893e88ad931e20025d2e2feb643512b3115e51dbf"},
      {"glass-pane", 60, 200, "979185b9b3326ba57e49b3bfbf94b35247d560352495ff615fdf59fc28a1b1bb"},
  };
  const std::string path =
      (std::filesystem::temp_directory_path() / ("gonio_legacy_bits_" + std::to_string(::getpid())))
          .string();
  for (const Case& c : cases) {
    absl::StatusOr<proto::Material> m = Preset(c.preset);
    ASSERT_TRUE(m.ok()) << c.preset << ": " << m.status();
    for (const bool before_issue31 : {true, false}) {
      proto::SamplingPlan plan = OnePlan(c.theta, c.rays, 20);
      if (before_issue31) plan.set_spectral_splits(0);
      absl::StatusOr<proto::CaptureTree> t = Trace(*m, plan, 2, 1);
      ASSERT_TRUE(t.ok()) << c.preset << ": " << t.status();
      {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out << Stripped(*t).SerializeAsString();
      }
      absl::StatusOr<std::string> sha = storage::FileSha256(path);
      ASSERT_TRUE(sha.ok()) << sha.status();
      std::printf("%-18s theta %2.0f, %4llu rays, %s: %d records, sha256 %s\n", c.preset, c.theta,
                  static_cast<unsigned long long>(c.rays),
                  before_issue31 ? "spectral_splits 0" : "default          ", t->records_size(),
                  sha->c_str());
      const char* want = !before_issue31 && c.issue31 ? c.issue31 : c.sha256;
      EXPECT_EQ(*sha, want) << c.preset << (before_issue31 ? " (spectral_splits 0)" : "");
    }
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gonio::paints
