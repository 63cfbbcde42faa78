// Integration: `gonio eval --job ID` asks the coordinator (BrdfService.Evaluate) and prints the
// same spectrum as `gonio eval` on the downloaded file; a direction outside the sampled range or
// an unknown job is an input error naming it (exit 2), and the coordinator keeps serving.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// A coordinator and one worker on loopback, and `gonio ARGS --coordinator ADDRESS`.
struct Farm {
  testing::TempDir dir;
  testing::Coordinator coordinator = testing::StartCoordinator(dir.File("data"), dir.path());
  testing::BackgroundProcess worker{{testing::BinaryPath("gonio-worker"), "--coordinator",
                                     coordinator.address, "--threads", "1", "--name", "w"},
                                    dir.path(),
                                    dir.File("w")};
  testing::CommandResult Remote(std::vector<std::string> args) {
    args.insert(args.end(), {"--coordinator", coordinator.address});
    return testing::Gonio(args, dir.path(), 120);
  }
};

TEST(RemoteEval, EvalByJobMatchesTheDownloadedFileAndRefusesBadInput) {
  Farm farm;
  testing::TempDir& dir = farm.dir;
  testing::Coordinator& coordinator = farm.coordinator;
  auto remote = [&](std::vector<std::string> args) { return farm.Remote(std::move(args)); };
  const testing::CommandResult submit = remote({"submit", "thin-film-310.5", "--theta", "0,30",
                                                "--rays", "400", "--wavelengths", "4", "--json"});
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  const std::string job = testing::ParseJson(submit.out)["job_id"].string;
  const testing::CommandResult watch = remote({"watch", job});
  ASSERT_EQ(watch.exit_code, 0) << watch.Describe();
  const testing::CommandResult download = remote({"download", job, "-o", "d.db"});
  ASSERT_EQ(download.exit_code, 0) << download.Describe();

  // At a sampled direction and between two; reflected and transmitted.
  for (const auto& [in, out] : std::vector<std::pair<std::string, std::string>>{
           {"30,0", "30,180"}, {"15,0", "15,180"}, {"12,0", "40,100"}, {"20,0", "160,0"}}) {
    SCOPED_TRACE(in + " -> " + out);
    const testing::CommandResult r =
        remote({"eval", "--job", job, "--in", in, "--out", out, "--json"});
    const testing::CommandResult l =
        testing::Gonio({"eval", "d.db", "--in", in, "--out", out, "--json"}, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    ASSERT_EQ(l.exit_code, 0) << l.Describe();
    const testing::Json rj = testing::ParseJson(r.out), lj = testing::ParseJson(l.out);
    EXPECT_EQ(rj["wavelengths_nm"].Numbers(), lj["wavelengths_nm"].Numbers());
    const std::vector<double> rv = rj["value"].Numbers(), lv = lj["value"].Numbers();
    ASSERT_EQ(rv.size(), 4u);
    ASSERT_EQ(lv.size(), 4u);
    // The service goes through storage::BrdfQuery (unit vectors), the local eval through the
    // sphere's angles: the same numbers up to the rounding of a degree round trip.
    for (size_t b = 0; b < rv.size(); ++b) {
      EXPECT_NEAR(rv[b], lv[b], 1e-12 * std::abs(lv[b]) + 1e-300) << "bin " << b;
    }
  }

  const testing::CommandResult high =
      remote({"eval", "--job", job, "--in", "50,0", "--out", "10,180"});
  EXPECT_EQ(high.exit_code, 2) << high.Describe();
  EXPECT_THAT(high.err, StartsWith("gonio: job " + job + ": incoming[0].theta_deg: "))
      << high.Describe();
  EXPECT_THAT(high.err, HasSubstr("outside the sampled range")) << high.Describe();

  const testing::CommandResult unknown =
      remote({"eval", "--job", "no-such-job", "--in", "10,0", "--out", "10,180"});
  {
    // A plain job has no Mueller matrices (issue 32): refused, naming --polarimetric.
    const testing::CommandResult m =
        remote({"eval", "--job", job, "--in", "30,0", "--out", "30,180", "--mueller"});
    EXPECT_NE(m.exit_code, 0);
    EXPECT_THAT(m.err, HasSubstr("--polarimetric")) << m.Describe();
  }
  EXPECT_EQ(unknown.exit_code, 2) << unknown.Describe();
  EXPECT_THAT(unknown.err, HasSubstr("no-such-job")) << unknown.Describe();

  const testing::CommandResult neither =
      testing::Gonio({"eval", "--in", "10,0", "--out", "10,180"}, dir.path());
  EXPECT_EQ(neither.exit_code, 2) << neither.Describe();
  EXPECT_THAT(neither.err, HasSubstr("either a database file DB or --job ID"))
      << neither.Describe();

  // Still serving.
  const testing::CommandResult again =
      remote({"eval", "--job", job, "--in", "30,0", "--out", "30,180", "--json"});
  EXPECT_EQ(again.exit_code, 0) << again.Describe();
  EXPECT_TRUE(coordinator.process->running());
}

// gRPC Evaluate's Mueller option (issue 32): `gonio eval --job ID --mueller --json` prints what
// the local `gonio eval DB --mueller --json` of the downloaded database prints, byte for byte.
TEST(RemoteEval, MuellerByJobIsTheLocalMuellerBitForBit) {
  Farm farm;
  testing::TempDir& dir = farm.dir;
  auto remote = [&](std::vector<std::string> args) { return farm.Remote(std::move(args)); };
  const testing::CommandResult submit =
      remote({"submit", "rough-interface-6", "--theta", "0,30", "--rays", "2000", "--wavelengths",
              "4", "--polarimetric", "--json"});
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe();
  const std::string job = testing::ParseJson(submit.out)["job_id"].string;
  ASSERT_EQ(remote({"watch", job}).exit_code, 0);
  ASSERT_EQ(remote({"download", job, "-o", "p.db"}).exit_code, 0);
  for (const auto& [in, out] : std::vector<std::pair<std::string, std::string>>{
           {"30,0", "30,180"}, {"12,0", "40,100"}, {"25,40", "55,250"}}) {
    SCOPED_TRACE(in + " -> " + out);
    const testing::CommandResult r =
        remote({"eval", "--job", job, "--in", in, "--out", out, "--mueller", "--json"});
    const testing::CommandResult l = testing::Gonio(
        {"eval", "p.db", "--in", in, "--out", out, "--mueller", "--json"}, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
    ASSERT_EQ(l.exit_code, 0) << l.Describe();
    EXPECT_EQ(r.out, l.out);
    const testing::Json j = testing::ParseJson(r.out);
    ASSERT_EQ(j["mueller"].array.size(), 4u);
    // Not the power's trivial matrix: the rough dielectric polarizes.
    EXPECT_GT(std::abs(j["mueller"].array[0].array[0].Numbers()[1]),
              0.01 * j["mueller"].array[0].array[0].Numbers()[0]);
  }
}

}  // namespace
}  // namespace gonio
