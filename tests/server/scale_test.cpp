// Issue 27, item 4 on real processes (gonio-coordinator, gonio-worker, gonio) on 127.0.0.1: once a
// job has finished jobs.sqlite holds none of its task trees (under 2 MB after a 180-task job);
// and, built as scale_100k_test (run by hand, outside ctest: about 23 min on two shared cores), a
// job of 100,000 tasks (400 theta x 250 phi, one ray each) is accepted and finishes.
#include <sqlite3.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_join.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using ::testing::HasSubstr;

std::unique_ptr<BackgroundProcess> StartCoordinator(const TempDir& dir, std::string* address) {
  auto c = std::make_unique<BackgroundProcess>(
      std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                               "--data-dir", dir.File("data")},
      dir.File("coordinator"));
  *address = c->WaitForStdoutLine("listening on ", 60);
  return c;
}

std::vector<std::unique_ptr<BackgroundProcess>> StartWorkers(const TempDir& dir,
                                                             const std::string& address, int n,
                                                             int threads) {
  std::vector<std::unique_ptr<BackgroundProcess>> out;
  for (int i = 0; i < n; ++i) {
    const std::string name = "worker" + std::to_string(i);
    out.push_back(std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address, "--threads",
                                 std::to_string(threads), "--name", name},
        dir.File(name)));
  }
  return out;
}

std::string Grid(int n, double span) {
  std::vector<std::string> v;
  for (int i = 0; i < n; ++i) v.push_back(std::to_string(span * i / n));
  return absl::StrJoin(v, ",");
}

// Submits, then follows the job with `gonio watch` (exit 0 only if it succeeded).
std::string RunJob(const std::string& address, const std::string& material,
                   const std::vector<std::string>& flags, double timeout_seconds) {
  std::vector<std::string> submit = {BinaryPath("gonio"), "submit", material, "--coordinator",
                                     address};
  submit.insert(submit.end(), flags.begin(), flags.end());
  const CommandResult s = RunCommand(submit, 120);
  EXPECT_EQ(s.exit_code, 0) << s.Describe();
  std::string id = s.out;
  while (!id.empty() && (id.back() == '\n' || id.back() == ' ')) id.pop_back();
  const CommandResult w =
      RunCommand({BinaryPath("gonio"), "watch", id, "--coordinator", address}, timeout_seconds);
  EXPECT_EQ(w.exit_code, 0) << w.Describe();
  return id;
}

int64_t Count(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  int64_t n = -1;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
      n = sqlite3_column_int64(st, 0);
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return n;
}

#ifndef GONIO_SCALE_100K
// Issue 27: every task's capture tree stayed in jobs.sqlite after the merge (5.15 MB beside the
// job databases in one run). The trees are in the job's database once it succeeded.
TEST(ScaleTest, NoTaskTreesInTheStoreAfterAJob) {
  TempDir dir("gonio-scale");
  std::string address;
  auto coordinator = StartCoordinator(dir, &address);
  auto workers = StartWorkers(dir, address, 2, 1);
  // 18 x 10 = 180 tasks on a diffuse backing (records all over the hemisphere): their trees
  // alone are well over 2 MB.
  const std::string id =
      RunJob(address, "film-on-lambertian",
             {"--theta", Grid(18, 80), "--phi", Grid(10, 360), "--rays", "2000"}, 900);
  workers.clear();
  coordinator.reset();  // SIGTERM: checkpoints the write-ahead log into jobs.sqlite
  const std::string store = dir.File("data") + "/jobs.sqlite";
  const std::string database = dir.File("data") + "/jobs/" + id + ".db";
  ASSERT_TRUE(std::filesystem::exists(database)) << database;
  const auto db_bytes = std::filesystem::file_size(database);
  const auto store_bytes = std::filesystem::file_size(store);
  std::printf("180-task job: database %.2f MB, jobs.sqlite %.2f MB\n", db_bytes / 1e6,
              store_bytes / 1e6);
  EXPECT_EQ(Count(store, "SELECT COUNT(*) FROM tasks WHERE job_id = '" + id + "'"), 180);
  EXPECT_EQ(Count(store, "SELECT COUNT(*) FROM task_results"), 0);
  EXPECT_LT(store_bytes, 2u << 20);
}
#else
// Issue 27: a 100,000-task job was refused (at most 16384 directions, no flag).
TEST(ScaleTest, AHundredThousandTaskJobIsAcceptedAndFinishes) {
  TempDir dir("gonio-scale");
  std::string address;
  auto coordinator = StartCoordinator(dir, &address);
  auto workers = StartWorkers(dir, address, 2, 2);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string id = RunJob(
      address, "thin-film-310.5",
      {"--theta", Grid(400, 89), "--phi", Grid(250, 360), "--rays", "1", "--wavelengths", "4"},
      3000);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("100,000-task job %s finished in %.0f s (%.0f tasks/s)\n", id.c_str(), s, 1e5 / s);
  const CommandResult st =
      RunCommand({BinaryPath("gonio"), "status", id, "--coordinator", address, "--json"}, 60);
  EXPECT_EQ(st.exit_code, 0) << st.Describe();
  EXPECT_THAT(st.out, HasSubstr("SUCCEEDED"));
  EXPECT_THAT(st.out, HasSubstr("100000"));
  workers.clear();
  coordinator.reset();
  EXPECT_EQ(Count(dir.File("data") + "/jobs.sqlite", "SELECT COUNT(*) FROM task_results"), 0);
}
#endif

}  // namespace
}  // namespace gonio
