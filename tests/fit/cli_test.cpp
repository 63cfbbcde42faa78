// `gonio fit` through the real binary: bad input is a clear error with a non-zero exit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "cli_process.h"
#include "gonio/storage/database.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

class FitCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const testing::CommandResult run =
        testing::Gonio({"run", "rough-interface-3", "--theta", "0,30", "--rays", "300",
                        "--wavelengths", "1", "--quiet", "-o", "small.db"},
                       dir_.path());
    ASSERT_EQ(run.exit_code, 0) << run.Describe();
  }
  testing::TempDir dir_;
};

TEST_F(FitCli, UnknownModelIsAUsageError) {
  const testing::CommandResult r =
      testing::Gonio({"fit", "small.db", "--model", "phong"}, dir_.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--model: unknown model 'phong' (known: beckmann, ggx)"));
  EXPECT_EQ(r.out, "");
}

TEST_F(FitCli, MissingDatabaseNamesThePath) {
  const testing::CommandResult r = testing::Gonio({"fit", "absent.db", "--json"}, dir_.path());
  EXPECT_NE(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("absent.db"));
  EXPECT_EQ(r.out, "");
}

TEST_F(FitCli, IncidentRangeOutsideTheDatabaseIsAnError) {
  const testing::CommandResult r =
      testing::Gonio({"fit", "small.db", "--max-theta", "120"}, dir_.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--max-theta"));
}

// A database with transmitted records only (a glass pane's, its reflected records removed): the
// models are BRDFs, so there is nothing to fit, and the message says why.
TEST_F(FitCli, TransmissionOnlyDatabaseSaysSo) {
  const testing::CommandResult run =
      testing::Gonio({"run", "glass-pane", "--theta", "0,30", "--rays", "200", "--wavelengths", "2",
                      "--quiet", "-o", "pane.db"},
                     dir_.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dir_.File("pane.db"));
  ASSERT_TRUE(db.ok()) << db.status();
  int kept = 0;
  for (proto::IncidentSample& s : *db->sphere.mutable_incident()) {
    auto* records = s.mutable_records();
    for (int k = records->size() - 1; k >= 0; --k) {
      if (!records->Get(k).transmitted()) records->DeleteSubrange(k, 1);
    }
    kept += records->size();
  }
  ASSERT_GT(kept, 0);
  ASSERT_TRUE(storage::WriteBrdfDatabase(dir_.File("transmission.db"), *db).ok());
  const testing::CommandResult r = testing::Gonio({"fit", "transmission.db"}, dir_.path());
  EXPECT_NE(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("transmission.db: no reflected light to fit: the database holds "
                               "transmission only"));
  EXPECT_EQ(r.out, "");
}

TEST(FitCliHelp, NamesTheModelsAndTheJsonKeys) {
  testing::TempDir dir;
  const testing::CommandResult r = testing::Gonio({"fit", "--help"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("beckmann or ggx"));
  EXPECT_THAT(r.out, HasSubstr("rms_error"));
}

}  // namespace
}  // namespace gonio
