// `gonio export` through the real binary: the help text and bad requests (clear message naming
// the problem, non-zero exit).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "test_util.h"

namespace gonio {
namespace {

using testing::Gonio;
using ::testing::HasSubstr;
using testing::TempDir;

TEST(ExportCli, HelpSaysWhatEachFormatKeepsAndLoses) {
  TempDir dir;
  const testing::CommandResult r = Gonio({"export", "--help"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("reflection only, front side"));
  EXPECT_THAT(r.out, HasSubstr("145 x 145 patch averages"));
  EXPECT_THAT(r.out, HasSubstr("Isotropic when the database has one phi"));
  EXPECT_THAT(r.out, HasSubstr("everything at the sampled directions"));
}

TEST(ExportCli, BadRequestsFailWithTheReason) {
  TempDir dir;
  ASSERT_EQ(Gonio({"run", "glass-pane", "--theta", "0", "--rays", "200", "--wavelengths", "2",
                   "--quiet", "-o", "one.db"},
                  dir.path())
                .exit_code,
            0);
  ASSERT_EQ(Gonio({"run", "glass-pane", "--theta", "0,40", "--rays", "200", "--wavelengths", "2",
                   "--quiet", "-o", "two.db"},
                  dir.path())
                .exit_code,
            0);

  testing::CommandResult r = Gonio({"export", "two.db", "--format", "obj", "-o", "x"}, dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("unknown format 'obj'")) << r.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir.File("x")));

  r = Gonio({"export", "two.db", "--format", "rgl", "--side", "transmission", "-o", "t.bsdf"},
            dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("holds reflection only")) << r.Describe();
  EXPECT_FALSE(std::filesystem::exists(dir.File("t.bsdf")));

  for (const char* f : {"rgl", "merl", "klems"}) {
    r = Gonio({"export", "one.db", "--format", f, "-o", "o.out"}, dir.path());
    EXPECT_NE(r.exit_code, 0) << f;
    EXPECT_THAT(r.err, HasSubstr("needs at least 2 sampled incident thetas")) << r.Describe();
    EXPECT_THAT(r.err, HasSubstr("the database has 1")) << r.Describe();
  }
  // CSV is written from one direction.
  r = Gonio({"export", "one.db", "--format", "csv", "-o", "one.csv"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_TRUE(std::filesystem::exists(dir.File("one.csv")));
  // A database that is not there.
  r = Gonio({"export", "missing.db", "--format", "csv", "-o", "m.csv"}, dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("missing.db")) << r.Describe();
}

}  // namespace
}  // namespace gonio
