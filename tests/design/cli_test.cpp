// `gonio design` through the real binary: the optical thickness of thin-film-310.5 recovered from
// its own database (issue 29's Must show), and bad input refused before anything runs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "test_util.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

TEST(DesignCli, RecoversAThinFilmsOpticalThickness) {
  testing::TempDir dir;
  const testing::CommandResult target =
      testing::Gonio({"run", "thin-film-310.5", "--theta", "0,15,45,75", "--rays", "50", "--quiet",
                      "-o", "target.db"},
                     dir.path());
  ASSERT_EQ(target.exit_code, 0) << target.Describe();
  const testing::CommandResult r = testing::Gonio(
      {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=250:400",
       "--target-db", "target.db", "--json", "--threads", "2"},
      dir.path(), 170);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  const double t = j["values"]["layers[0].optical_thickness_nm"].number;
  std::printf("recovered %.3f nm in %g evaluations, residual %.3g (confirmation %.3g)\n", t,
              j["evaluations"].number, j["residual"].number, j["confirmation_residual"].number);
  EXPECT_NEAR(t, 310.5, 3.0);
  EXPECT_LT(j["residual"].number, 0.02);  // 0.0036 at 310.46 nm
  EXPECT_GT(j["evaluations"].number, 9);
}

TEST(DesignCli, BadInputIsAClearError) {
  testing::TempDir dir;
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thicknes_nm=250:400",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=400:250",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=-5:400",
            "--target-db", "t.db"},
           {"design", "thin-film-310.5", "--vary", "layers[0].optical_thickness_nm=250:400",
            "--target-db", "absent.db"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_EQ(r.out, "");
  }
  const testing::CommandResult near =
      testing::Gonio({"design", "thin-film-310.5", "--vary",
                      "layers[0].optical_thicknes_nm=250:400", "--target-db", "t.db"},
                     dir.path());
  EXPECT_THAT(near.err, HasSubstr("nearest: layers[0].optical_thickness_nm"));
  const testing::CommandResult empty =
      testing::Gonio({"design", "thin-film-310.5", "--vary",
                      "layers[0].optical_thickness_nm=400:250", "--target-db", "t.db"},
                     dir.path());
  EXPECT_THAT(empty.err, HasSubstr("empty range"));
}

}  // namespace
}  // namespace gonio
