// `gonio measure` through the real binary: JSON keys, and bad input is a clear error, non-zero.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cli_process.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

class MeasureCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("glass.textproto",
               "name: \"glass\"\nambient_index: 1.0\nbacking { kind: BLACK index: 1.567 }\n");
    const testing::CommandResult run =
        testing::Gonio({"run", "glass.textproto", "--theta", "20,45,60,85", "--rays", "100",
                        "--quiet", "-o", "glass.db"},
                       dir_.path());
    ASSERT_EQ(run.exit_code, 0) << run.Describe();
  }
  testing::TempDir dir_;
};

TEST_F(MeasureCli, JsonHasTheIssuesKeys) {
  const testing::CommandResult r =
      testing::Gonio({"measure", "glass.db", "--json", "--samples", "1024"}, dir_.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = testing::ParseJson(r.out);
  EXPECT_NEAR(j["gloss"]["20"].number, 100, 0.5);
  EXPECT_NEAR(j["gloss"]["60"].number, 100, 0.5);
  EXPECT_NEAR(j["gloss"]["85"].number, 100, 0.5);
  EXPECT_LT(std::abs(j["haze"]["e430_20"].number), 0.01);  // a mirror: no halo
  EXPECT_NEAR(j["haze"]["d4039"].number, j["gloss"]["60"].number - j["gloss"]["20"].number, 1e-9);
  EXPECT_EQ(j["multiangle"]["incidence_deg"].number, 45);
  EXPECT_EQ(j["multiangle"]["aspecular_deg"].Numbers(),
            (std::vector<double>{-15, 15, 25, 45, 75, 110}));
  EXPECT_EQ(j["multiangle"]["lab"].array.size(), 6u);
  EXPECT_EQ(j["multiangle"]["illuminant"].string, "D65");
  EXPECT_EQ(j["multiangle"]["observer"].string, "10");
  EXPECT_EQ(j["flop_index"].type, testing::Json::kNumber);
}

TEST_F(MeasureCli, CompareOfADatabaseWithItselfIsZero) {
  const testing::CommandResult r = testing::Gonio(
      {"measure", "glass.db", "--compare", "glass.db", "--json", "--samples", "256"}, dir_.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_EQ(testing::ParseJson(r.out)["compare"]["max_delta_e2000"].number, 0.0);
}

TEST_F(MeasureCli, MissingAnglesAreNamed) {
  const testing::CommandResult run = testing::Gonio(
      {"run", "glass.textproto", "--theta", "0,30", "--rays", "100", "--quiet", "-o", "n.db"},
      dir_.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  const testing::CommandResult r = testing::Gonio({"measure", "n.db"}, dir_.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("lacks 20, 45, 60, 85"));
  EXPECT_THAT(r.err, HasSubstr("--theta 20,45,60,85"));
  EXPECT_EQ(r.out, "");
  // --only gloss needs only its angles.
  const testing::CommandResult g =
      testing::Gonio({"measure", "n.db", "--only", "gloss"}, dir_.path());
  EXPECT_THAT(g.err, HasSubstr("lacks 20, 60, 85"));
}

TEST_F(MeasureCli, BadFlagsAreRefused) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"measure", "glass.db", "--observer", "5"},
        std::vector<std::string>{"measure", "glass.db", "--only", "haze,gloss"},
        std::vector<std::string>{"measure"}, std::vector<std::string>{"measure", "absent.db"}}) {
    const testing::CommandResult r = testing::Gonio(args, dir_.path());
    EXPECT_NE(r.exit_code, 0) << r.Describe();
    EXPECT_EQ(r.out, "") << r.Describe();
    EXPECT_NE(r.err, "") << r.Describe();
  }
}

}  // namespace
}  // namespace gonio
