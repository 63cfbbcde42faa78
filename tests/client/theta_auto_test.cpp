// `gonio run --theta auto` (issue 31 item 3, Must show "Adaptive incident angles"): on
// rough-interface-3, whose lobe changes fastest towards grazing, the angles chosen by halving
// intervals where the interpolation error exceeds the target are fewer than a uniform 5-degree
// grid's, and the BRDF the query interpolates between them at 35, 65 and 75 degrees is within 5%
// of direct traces there: the hemisphere integral per bin, and the lobe at its peak and around
// it (storage/interpolation_error.h).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/storage/database.h"
#include "gonio/storage/interpolation_error.h"
#include "gonio/storage/query.h"

namespace gonio {
namespace {

using testing::Gonio;
using ::testing::HasSubstr;
using testing::ParseJson;
using testing::TempDir;

std::shared_ptr<const storage::BrdfQuery> Query(const std::string& path) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  EXPECT_TRUE(db.ok()) << db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  EXPECT_TRUE(q.ok()) << q.status();
  return *q;
}

TEST(ThetaAuto, FewerAnglesThanAUniformGridAndInterpolatesWithinFivePercent) {
  TempDir dir;
  const testing::CommandResult run = Gonio(
      {"run", "rough-interface-3", "--theta", "auto", "--target-error", "0.03", "-o", "auto.db"},
      dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  EXPECT_THAT(run.err, HasSubstr("theta auto pass 1"));

  const testing::CommandResult info = Gonio({"info", "auto.db", "--json"}, dir.path());
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  const testing::Json j = ParseJson(info.out);
  const testing::Json& a = j["theta_auto"];
  const int angles = int(a["angles"].number);
  std::printf("theta auto chose %d angles:", angles);
  for (const testing::Json& s : j["incident"].array) std::printf(" %g", s["theta_deg"].number);
  std::printf("\n");
  EXPECT_EQ(angles, int(j["incident"].array.size()));
  EXPECT_LT(angles, 18);  // 0, 5, ..., 85
  // Why each is there: every midpoint's measured error and outcome, consistent with the target.
  ASSERT_EQ(a["choices"].array.size(), size_t(angles));
  int refined = 0;
  for (const testing::Json& c : a["choices"].array) {
    if (c["pass"].number == 0) continue;
    const double e = c["error"].number;
    EXPECT_NEAR(e, std::max(c["albedo_error"].number, c["lobe_error"].number), 1e-12);
    const std::string outcome = c["outcome"].string;
    EXPECT_EQ(outcome == "converged", e <= 0.03) << c["theta_deg"].number << " " << outcome;
    EXPECT_EQ(outcome == "added", e > 0.03 && e <= 0.12) << c["theta_deg"].number << " " << outcome;
    EXPECT_EQ(outcome == "refine" || outcome == "limit", e > 0.12) << c["theta_deg"].number;
    refined += outcome == "refine";
    EXPECT_NEAR(c["theta_deg"].number, 0.5 * (c["lo_deg"].number + c["hi_deg"].number), 1e-12);
  }
  EXPECT_GT(refined, 0);  // it did add angles where the BRDF needs them
  const testing::CommandResult text = Gonio({"info", "auto.db"}, dir.path());
  EXPECT_THAT(text.out, HasSubstr("theta auto"));

  // Direct traces at angles the auto run never traced (its midpoints are dyadic from 0-30-60-85).
  const testing::CommandResult direct =
      Gonio({"run", "rough-interface-3", "--theta", "35,65,75", "--target-error", "0.03", "--seed",
             "7", "-o", "direct.db"},
            dir.path());
  ASSERT_EQ(direct.exit_code, 0) << direct.Describe();
  const auto interpolated = Query(dir.File("auto.db"));
  const auto traced = Query(dir.File("direct.db"));
  for (double theta : {35.0, 65.0, 75.0}) {
    proto::Direction in;
    in.set_theta_deg(theta);
    absl::StatusOr<storage::InterpolationError> err =
        storage::MeasureInterpolationError(*interpolated, *traced, in);
    ASSERT_TRUE(err.ok()) << err.status();
    std::printf("theta %g: albedo error %.4f, lobe RMS %.4f over %zu points:", theta, err->albedo,
                err->lobe, err->points.size());
    for (const storage::LobePoint& p : err->points) {
      std::printf(" (%g,%g) %.4f", p.out.theta_deg(), p.out.phi_deg(), p.relative());
    }
    std::printf("\n");
    EXPECT_LE(err->albedo, 0.05) << theta;
    EXPECT_GE(err->points.size(), 4u) << theta;
    for (const storage::LobePoint& p : err->points) {
      EXPECT_LE(std::abs(p.relative()), 0.05)
          << "theta " << theta << " out " << p.out.theta_deg() << "," << p.out.phi_deg();
    }
  }
}

TEST(ThetaAuto, RefusesWithoutATargetAndOnSubmit) {
  TempDir dir;
  const testing::CommandResult r =
      Gonio({"run", "rough-interface-3", "--theta", "auto", "-o", "x.db"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--target-error"));
  const testing::CommandResult s =
      Gonio({"run", "rough-interface-3", "--theta", "auto", "--target-error", "0.03",
             "--theta-max-angles", "2", "-o", "x.db"},
            dir.path());
  EXPECT_EQ(s.exit_code, 2) << s.Describe();
  EXPECT_THAT(s.err, HasSubstr("plan.theta_auto.max_angles"));
  const testing::CommandResult m = Gonio(
      {"run", "rough-interface-3", "--theta", "0,30", "--theta-min-spacing", "1", "-o", "x.db"},
      dir.path());
  EXPECT_EQ(m.exit_code, 2) << m.Describe();
  EXPECT_THAT(m.err, HasSubstr("only with --theta auto"));
}

}  // namespace
}  // namespace gonio
