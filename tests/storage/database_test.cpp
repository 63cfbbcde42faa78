// The BRDF database file: round trip, byte-identical output, versioning and refusals.
#include "gonio/storage/database.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/sphere.h"
#include "google/protobuf/util/message_differencer.h"

namespace gonio::storage {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Each test gets a fresh directory, removed afterwards.
class Database : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) /
           (std::string("gonio_db_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path TestDir() const { return dir_; }
  fs::path dir_;
};

// A small but complete database: two incident directions, records in the upper and lower roots
// (the lower ones have bit 63 set: negative as SQLite integers), an empty energy spectrum.
BrdfDatabase Sample() {
  BrdfDatabase db;
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(
      R"pb(name: "thin-film-test"
           description: "a 310.5 nm film, \"quoted\" and unicode \xc3\xa9"
           layers { name: "film" index: 2.3 optical_thickness_nm: 310.5 }
           backing { kind: BLACK })pb",
      "sample");
  EXPECT_TRUE(m.ok()) << m.status();
  db.material = *m;
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.add_theta_deg(1.0 / 3.0);  // a value that needs all 17 digits
  plan.set_rays(500);
  plan.set_wavelengths(5);
  db.plan = proto::WithDefaults(plan);
  std::vector<proto::CaptureTree> trees;
  const auto dirs = proto::IncidentDirections(db.plan);
  for (uint32_t i = 0; i < dirs.size(); ++i) {
    ExitSamples s;
    s.bins = 5;
    for (int r = 0; r < 500; ++r) {
      const double p[5] = {0.1 / 3, 0.2, 0.3, 0.4 + r * 1e-4, 0.5};
      s.Add(Normalize(Vec3(std::sin(r * 0.37), std::cos(r * 0.91), 1.5)), false, r, p);
      s.Add(Normalize(Vec3(std::sin(r * 0.13), std::cos(r * 0.51), -2.0)), true, r, p);
    }
    proto::CaptureTree t;
    t.set_task_index(i);
    *t.mutable_incident() = dirs[i];
    t.set_rays(500);
    for (auto& r : BuildCaptureRecords(s, 500, {0.05, 16, 6}, SurfaceFrame())) *t.add_records() = r;
    for (int b = 0; b < 5; ++b) {
      t.mutable_energy()->add_reflected(0.1 * b);
      t.mutable_energy()->add_transmitted(0.2);
      t.mutable_energy()->add_absorbed(0.7 - 0.1 * b);
      t.mutable_energy()->add_cut_off(1e-12);
    }
    trees.push_back(t);
  }
  absl::StatusOr<proto::BrdfSphere> sphere = MergeCaptureTrees(db.material, db.plan, trees);
  EXPECT_TRUE(sphere.ok()) << sphere.status();
  db.sphere = *sphere;
  return db;
}

void ExpectSame(const BrdfDatabase& a, const BrdfDatabase& b) {
  using google::protobuf::util::MessageDifferencer;
  std::string diff;
  MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(a.material, b.material)) << diff;
  EXPECT_TRUE(d.Compare(a.plan, b.plan)) << diff;
  EXPECT_TRUE(d.Compare(a.sphere, b.sphere)) << diff;
  // Bit for bit, not merely equal as doubles.
  EXPECT_EQ(a.sphere.SerializeAsString(), b.sphere.SerializeAsString());
}

void SetMeta(const fs::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << err;
  sqlite3_free(err);
  sqlite3_close(db);
}

TEST_F(Database, WriteThenReadGivesTheSameContents) {
  const fs::path dir = TestDir();
  const BrdfDatabase db = Sample();
  bool lower = false;
  for (const auto& r : db.sphere.incident(0).records()) lower |= KeyRoot(r.key()) >= 4;
  ASSERT_TRUE(lower);
  const std::string path = (dir / "job.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(path, db).ok());
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_FALSE(fs::exists(path + ".tmp-journal"));
  absl::StatusOr<BrdfDatabase> back = ReadBrdfDatabase(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSame(db, *back);
  // What is read off it is the same, bit for bit.
  for (double theta : {0.0, 1.0 / 3.0}) {
    EXPECT_EQ(ComputeAlbedo(db.sphere, theta, 0)->reflectance,
              ComputeAlbedo(back->sphere, theta, 0)->reflectance);
  }
}

TEST_F(Database, SameContentsGiveByteIdenticalFiles) {
  const fs::path dir = TestDir();
  const BrdfDatabase db = Sample();
  const std::string a = (dir / "a.db").string(), b = (dir / "b.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(a, db).ok());
  {
    std::vector<std::string> churn(10000, std::string(100, 'x'));  // disturb the heap
    ASSERT_TRUE(WriteBrdfDatabase(b, Sample()).ok());
  }
  absl::StatusOr<std::string> ha = FileSha256(a), hb = FileSha256(b);
  ASSERT_TRUE(ha.ok() && hb.ok());
  EXPECT_EQ(*ha, *hb);
  EXPECT_EQ(ha->size(), 64u);
  // Replacing an existing file works and gives the same bytes again.
  ASSERT_TRUE(WriteBrdfDatabase(b, db).ok());
  EXPECT_EQ(*FileSha256(b), *ha);
  std::printf("database: %ju bytes, sha256 %s\n", uintmax_t(fs::file_size(a)), ha->c_str());
}

TEST_F(Database, Sha256OfKnownBytes) {
  const fs::path dir = TestDir();
  std::ofstream(dir / "abc") << "abc";
  EXPECT_EQ(*FileSha256((dir / "abc").string()),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");  // FIPS 180-2
  std::ofstream(dir / "empty");
  EXPECT_EQ(*FileSha256((dir / "empty").string()),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(FileSha256((dir / "nope").string()).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(Database, RefusesANewerFormatVersionNamingBoth) {
  const fs::path dir = TestDir();
  const std::string path = (dir / "v3.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(path, Sample()).ok());
  SetMeta(path, "UPDATE meta SET value = '3' WHERE key = 'format_version'");
  for (absl::Status s : {ReadBrdfDatabase(path).status(), InspectBrdfDatabase(path).status()}) {
    EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(std::string(s.message()), HasSubstr("format version 3"));
    EXPECT_THAT(std::string(s.message()), HasSubstr("reads up to 2"));
    EXPECT_THAT(std::string(s.message()), HasSubstr(path));
  }
}

TEST_F(Database, RefusesFilesThatAreNotGonioDatabasesNamingThePath) {
  const fs::path dir = TestDir();
  const std::string garbage = (dir / "garbage.db").string();
  {
    std::ofstream out(garbage, std::ios::binary);
    for (int i = 0; i < 10000; ++i) out.put(char((i * 7919) & 0xff));
  }
  const std::string other = (dir / "other.db").string();
  SetMeta(other, "CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1)");
  const std::string empty = (dir / "empty.db").string();
  std::ofstream(empty).flush();
  for (const std::string& path : {garbage, other, empty}) {
    absl::Status s = ReadBrdfDatabase(path).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    EXPECT_THAT(std::string(s.message()), HasSubstr(path));
    EXPECT_THAT(std::string(s.message()), HasSubstr("not a gonio BRDF database"));
    EXPECT_EQ(InspectBrdfDatabase(path).status().code(), absl::StatusCode::kInvalidArgument);
  }
  absl::Status s = ReadBrdfDatabase((dir / "missing.db").string()).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(s.message()), HasSubstr("missing.db"));
}

TEST_F(Database, InspectCountsRecordsAndCells) {
  const fs::path dir = TestDir();
  const BrdfDatabase db = Sample();
  const std::string path = (dir / "info.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(path, db).ok());
  absl::StatusOr<DatabaseInfo> info = InspectBrdfDatabase(path);
  ASSERT_TRUE(info.ok()) << info.status();
  std::set<CellKey> keys;
  std::map<int, std::set<CellKey>> by_level;
  uint64_t records = 0;
  for (const auto& in : db.sphere.incident()) {
    for (const auto& r : in.records()) {
      ++records;
      keys.insert(r.key());
      by_level[KeyLevel(r.key())].insert(r.key());
    }
  }
  EXPECT_EQ(info->format_version, kDatabaseFormatVersion);
  EXPECT_EQ(info->file_bytes, fs::file_size(path));
  EXPECT_EQ(info->records, records);
  EXPECT_EQ(info->cells, keys.size());
  ASSERT_EQ(info->cells_per_level.size(), size_t(by_level.rbegin()->first + 1));
  for (size_t l = 0; l < info->cells_per_level.size(); ++l) {
    EXPECT_EQ(info->cells_per_level[l], by_level.count(int(l)) ? by_level[int(l)].size() : 0u);
  }
}

TEST_F(Database, WriteFailuresLeaveNothingBehind) {
  const fs::path dir = TestDir();
  BrdfDatabase db = Sample();
  const std::string nowhere = (dir / "no" / "such" / "dir" / "x.db").string();
  absl::Status s = WriteBrdfDatabase(nowhere, db);
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.message()), HasSubstr(nowhere));
  // A sphere that does not match its plan is refused before anything is written.
  db.sphere.add_wavelength_nm(800);
  const std::string path = (dir / "bad.db").string();
  s = WriteBrdfDatabase(path, db);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("sphere.wavelength_nm"));
  EXPECT_TRUE(fs::is_empty(dir)) << "left files behind";
}

// Queries on the raw SQLite file, as a `sqlite3` shell runs them.
class Sql {
 public:
  explicit Sql(const std::string& path) { EXPECT_EQ(sqlite3_open(path.c_str(), &db_), SQLITE_OK); }
  ~Sql() { sqlite3_close(db_); }
  // The rows of a query, each column as text.
  std::vector<std::vector<std::string>> Rows(const std::string& q) {
    std::vector<std::vector<std::string>> rows;
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, q.c_str(), -1, &s, nullptr), SQLITE_OK)
        << q << ": " << sqlite3_errmsg(db_);
    while (s && sqlite3_step(s) == SQLITE_ROW) {
      std::vector<std::string>& row = rows.emplace_back();
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s, c));
        row.push_back(t ? t : "NULL");
      }
    }
    sqlite3_finalize(s);
    return rows;
  }
  // The first row's columns as doubles (SQLite's own REALs, not their 15-digit text).
  std::vector<double> Numbers(const std::string& q) {
    std::vector<double> out;
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, q.c_str(), -1, &s, nullptr), SQLITE_OK) << q;
    if (s && sqlite3_step(s) == SQLITE_ROW) {
      for (int c = 0; c < sqlite3_column_count(s); ++c) out.push_back(sqlite3_column_double(s, c));
    }
    sqlite3_finalize(s);
    return out;
  }
  double Number(const std::string& q) { return Numbers(q).at(0); }
  void Exec(const std::string& q) {
    char* err = nullptr;
    EXPECT_EQ(sqlite3_exec(db_, q.c_str(), nullptr, nullptr, &err), SQLITE_OK) << err;
    sqlite3_free(err);
  }

 private:
  sqlite3* db_ = nullptr;
};

// Everything in the file is readable without gonio: the format version, the material as text,
// spectra as JSON arrays (json_extract), the views that unnest them, and the cells with their
// geometry.
TEST_F(Database, ReadableFromAPlainSqliteShell) {
  const BrdfDatabase db = Sample();
  const std::string path = (TestDir() / "shell.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(path, db).ok());
  Sql sql(path);
  EXPECT_EQ(sql.Rows("SELECT value FROM meta WHERE key = 'format_version'")[0][0], "2");
  EXPECT_THAT(sql.Rows("SELECT value FROM meta WHERE key = 'material_text'")[0][0],
              HasSubstr("optical_thickness_nm: 310.5"));
  EXPECT_EQ(sql.Number("SELECT value FROM meta WHERE key = 'backing_index'"), 1.0);
  EXPECT_EQ(sql.Rows("SELECT frame FROM incident WHERE idx = 0")[0][0], "surface");
  // A record's spectrum, bin by bin, exactly (shortest round-trip decimals).
  const proto::CellRecord& r = db.sphere.incident(1).records(2);
  for (int b = 0; b < 5; ++b) {
    const std::string q =
        absl::StrCat("SELECT json_extract(ratio, '$[", b, "]'), json_extract(variance, '$[", b,
                     "]') FROM records WHERE incident_idx = 1 AND cell_key = ", int64_t(r.key()),
                     " AND transmitted = ", r.transmitted() ? 1 : 0);
    const std::vector<double> v = sql.Numbers(q);
    ASSERT_EQ(v.size(), 2u);
    // SQLite's decimal reader is within an ulp; gonio's own reader is exact.
    EXPECT_NEAR(v[0], r.ratio(b), 4e-16 * r.ratio(b)) << b;
    EXPECT_NEAR(v[1], r.variance(b), 4e-16 * r.variance(b)) << b;
  }
  // The views: one row per record and bin, and the albedo per direction and bin.
  uint64_t records = 0;
  for (const auto& in : db.sphere.incident()) records += in.records_size();
  EXPECT_EQ(sql.Number("SELECT COUNT(*) FROM record_values"), double(records * 5));
  for (int i = 0; i < 2; ++i) {
    const Albedo a = *ComputeAlbedo(db.sphere, db.sphere.incident(i).incident().theta_deg(), 0);
    for (int b = 0; b < 5; ++b) {
      const std::vector<double> row = sql.Numbers(absl::StrCat(
          "SELECT reflectance, transmittance, center_nm FROM albedo WHERE incident_idx = ", i,
          " AND bin = ", b));
      ASSERT_EQ(row.size(), 3u);
      EXPECT_NEAR(row[0], a.reflectance[b], 1e-12);
      EXPECT_NEAR(row[1], a.transmittance[b], 1e-12);
      EXPECT_EQ(row[2], a.wavelength_nm[b]);
    }
  }
  // Every record's cell is in the cells table, with its level, solid angle and vertices.
  EXPECT_EQ(sql.Number("SELECT COUNT(*) FROM records WHERE cell_key NOT IN "
                       "(SELECT cell_key FROM cells)"),
            0.0);
  for (const auto& row : sql.Rows("SELECT cell_key, level, solid_angle_sr, ax, ay, az, "
                                  "parent_key FROM cells")) {
    const CellKey k = CellKey(std::stoll(row[0]));
    EXPECT_EQ(std::stoi(row[1]), KeyLevel(k));
    EXPECT_NEAR(std::stod(row[2]), CellSolidAngle(k), 1e-15);
    EXPECT_NEAR(std::stod(row[3]), CellTriangle(k).a.x, 1e-15);
    if (KeyLevel(k) > 0) {
      EXPECT_EQ(CellKey(std::stoll(row[6])), ParentKey(k));
    }
  }
}

// Format 1 (float64 BLOBs, no frames, no cells table) is still read, as the surface frame.
TEST_F(Database, ReadsFormatVersionOne) {
  const std::string path = (TestDir() / "v1.db").string();
  {
    Sql sql(path);
    // Format 1's writer set the application_id too.
    sql.Exec(R"sql(
      PRAGMA application_id = 1196379721;
      CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
      CREATE TABLE wavelengths (idx INTEGER PRIMARY KEY, center_nm REAL NOT NULL,
                                lo_nm REAL NOT NULL, hi_nm REAL NOT NULL);
      CREATE TABLE incident (idx INTEGER PRIMARY KEY, theta_deg REAL NOT NULL,
                             phi_deg REAL NOT NULL, rays INTEGER NOT NULL, reflected BLOB,
                             transmitted BLOB, absorbed BLOB, cut_off BLOB, lost BLOB);
      CREATE TABLE records (id INTEGER PRIMARY KEY, incident_idx INTEGER NOT NULL,
                            cell_key INTEGER NOT NULL, level INTEGER NOT NULL,
                            transmitted INTEGER NOT NULL, ray_count INTEGER NOT NULL,
                            ratio BLOB NOT NULL, variance BLOB NOT NULL);
      INSERT INTO meta VALUES ('format_version', '1'), ('min_nm', '380'), ('max_nm', '780'),
                              ('material_text', 'name: "old"'), ('plan_text', 'rays: 10');
      INSERT INTO wavelengths VALUES (0, 580, 380, 780);
      -- 0.5 and 0.25 as little-endian float64
      INSERT INTO incident VALUES (0, 30, 0, 10, x'000000000000E03F', x'', x'', x'', x'');
      INSERT INTO records VALUES (1, 0, 2305843009213693952, 0, 0, 3, x'000000000000D03F',
                                  x'0000000000000000');
    )sql");
  }
  absl::StatusOr<BrdfDatabase> back = ReadBrdfDatabase(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->sphere.incident_size(), 1);
  const proto::IncidentSample& in = back->sphere.incident(0);
  EXPECT_EQ(in.frame(), proto::CELL_FRAME_SURFACE);
  EXPECT_EQ(in.energy().reflected(0), 0.5);
  ASSERT_EQ(in.records_size(), 1);
  EXPECT_EQ(in.records(0).ratio(0), 0.25);
  EXPECT_EQ(in.records(0).key(), RootKey(1));
  EXPECT_EQ(back->material.name(), "old");
  absl::StatusOr<DatabaseInfo> info = InspectBrdfDatabase(path);
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->format_version, 1);
  EXPECT_EQ(info->cells, 1u);
  EXPECT_EQ(info->frame, "surface");
}

}  // namespace
}  // namespace gonio::storage
