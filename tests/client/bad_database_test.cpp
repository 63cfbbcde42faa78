// Fault: `gonio info`, `albedo` and `eval` on files that are not good BRDF databases -- a
// random file, an SQLite file of another application, a gonio file with a foreign
// application_id, a truncated one and one with garbage over some pages -- and on a direction
// outside the sampled range: a message that names the file and the problem, and a non-zero exit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

class BadDatabase : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    const testing::CommandResult r =
        testing::Gonio({"run", "thin-film-310.5", "--theta", "0,30", "--rays", "300",
                        "--wavelengths", "4", "-o", dir_->File("good.db")},
                       dir_->path());
    ASSERT_EQ(r.exit_code, 0) << r.Describe();
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  static std::string Bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static std::string WriteBytes(const std::string& name, const std::string& bytes) {
    const std::string path = dir_->File(name);
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }

  // info, albedo and eval on `path` each exit non-zero with "gonio: ", the path and `problem`.
  static void ExpectRefused(const std::string& path, const std::string& problem, int exit_code) {
    const std::vector<std::vector<std::string>> commands = {
        {"info", path},
        {"info", path, "--json"},
        {"albedo", path, "--theta", "0", "--json"},
        {"eval", path, "--in", "0,0", "--out", "10,180"}};
    for (const std::vector<std::string>& args : commands) {
      SCOPED_TRACE(args[0]);
      const testing::CommandResult r = testing::Gonio(args, dir_->path(), 60);
      EXPECT_EQ(r.exit_code, exit_code) << r.Describe();
      EXPECT_THAT(r.err, StartsWith("gonio: " + path + ": ")) << r.Describe();
      EXPECT_THAT(r.err, HasSubstr(problem)) << r.Describe();
      EXPECT_EQ(r.out, "") << r.Describe();  // nothing half-printed
    }
  }

  static testing::TempDir* dir_;
};
testing::TempDir* BadDatabase::dir_ = nullptr;

TEST_F(BadDatabase, TheGoodOneIsRead) {
  const testing::CommandResult r =
      testing::Gonio({"info", dir_->File("good.db"), "--json"}, dir_->path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_EQ(testing::ParseJson(r.out)["format_version"].number, 2);
}

TEST_F(BadDatabase, ARandomFileIsNotAnSqliteFile) {
  std::string bytes;
  uint32_t x = 12345;
  for (int i = 0; i < 20000; ++i) {
    x = x * 1664525u + 1013904223u;
    bytes.push_back(char(x >> 24));
  }
  ExpectRefused(WriteBytes("random.db", bytes), "not a gonio BRDF database (not an SQLite file)",
                2);
  ExpectRefused(WriteBytes("empty.db", ""), "not a gonio BRDF database (the file is empty)", 2);
}

TEST_F(BadDatabase, AnotherApplicationsSqliteFileIsRefusedByItsApplicationId) {
  const std::string path = dir_->File("other.db");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  // Even with a meta table that looks like gonio's.
  ASSERT_EQ(sqlite3_exec(db,
                         "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                         "INSERT INTO meta VALUES ('format_version', '2');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  ExpectRefused(path, "not a gonio BRDF database (SQLite application_id is 0x00000000", 2);

  // A gonio file whose application_id was changed (offset 68 of the header, big-endian).
  std::string bytes = Bytes(dir_->File("good.db"));
  ASSERT_GT(bytes.size(), 100u);
  bytes.replace(68, 4, "XYZW");
  ExpectRefused(WriteBytes("foreign-id.db", bytes),
                "SQLite application_id is 0x58595a57; a gonio database has 0x474f4e49", 2);
}

TEST_F(BadDatabase, ATruncatedDatabaseSaysSo) {
  const std::string bytes = Bytes(dir_->File("good.db"));
  ASSERT_GT(bytes.size(), 3 * 4096u);
  ExpectRefused(WriteBytes("truncated.db", bytes.substr(0, bytes.size() / 2)),
                "corrupt BRDF database: truncated: the file has", 1);
  // Cut inside the first page: SQLite cannot read it at all.
  ExpectRefused(WriteBytes("stub.db", bytes.substr(0, 1000)),
                "corrupt BRDF database: truncated: the file has 1000 bytes", 1);
}

TEST_F(BadDatabase, GarbageOverPagesIsCorrupt) {
  std::string bytes = Bytes(dir_->File("good.db"));
  ASSERT_GT(bytes.size(), 3 * 4096u);
  uint32_t x = 99;
  for (size_t i = 4096; i < 3 * 4096; ++i) {  // pages 2 and 3
    x = x * 1664525u + 1013904223u;
    bytes[i] = char(x >> 24);
  }
  ExpectRefused(WriteBytes("garbled.db", bytes), "corrupt BRDF database: ", 1);
}

TEST_F(BadDatabase, AnIncidentDirectionOutsideTheSampledRangeIsNamed) {
  const testing::CommandResult r = testing::Gonio(
      {"eval", dir_->File("good.db"), "--in", "50,0", "--out", "10,180"}, dir_->path(), 60);
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, StartsWith("gonio: ")) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("50")) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("outside the sampled range")) << r.Describe();
}

}  // namespace
}  // namespace gonio
