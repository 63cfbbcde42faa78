// The BRDF database file. Schema, format version 1:
//
//   PRAGMA page_size = 4096; PRAGMA journal_mode = DELETE;   -- one self-contained file
//   PRAGMA application_id = 0x474f4e49;                      -- "GONI"
//
//   CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
//     format_version  "1"
//     created_by      "gonio <GONIO_VERSION>"
//     material_name   Material.name
//     material_text   the Material in protobuf text format (proto::MaterialToText)
//     plan_text       the SamplingPlan in protobuf text format
//     min_nm, max_nm  the spectral range, "%.17g" (round-trips)
//   CREATE TABLE wavelengths (idx INTEGER PRIMARY KEY, center_nm REAL NOT NULL,
//                             lo_nm REAL NOT NULL, hi_nm REAL NOT NULL);
//   CREATE TABLE incident (idx INTEGER PRIMARY KEY,            -- plan order, 0..n-1
//                          theta_deg REAL NOT NULL, phi_deg REAL NOT NULL,
//                          rays INTEGER NOT NULL,              -- incident rays traced
//                          reflected BLOB, transmitted BLOB,   -- EnergyBalance, per bin
//                          absorbed BLOB, cut_off BLOB, lost BLOB);
//   CREATE TABLE records (id INTEGER PRIMARY KEY,              -- sphere order
//                         incident_idx INTEGER NOT NULL REFERENCES incident(idx),
//                         cell_key INTEGER NOT NULL,          -- sphere.h key, as the int64
//                                                             -- with the same 64 bits
//                         level INTEGER NOT NULL,             -- the key's level
//                         transmitted INTEGER NOT NULL,       -- 0 reflected, 1 transmitted
//                         ray_count INTEGER NOT NULL,         -- exits captured
//                         ratio BLOB NOT NULL,                -- eq. 8, per bin
//                         variance BLOB NOT NULL);            -- Var(ratio), per bin
//   CREATE UNIQUE INDEX records_cell ON records (incident_idx, transmitted, cell_key);
//
// Every spectrum BLOB is the bins' values as little-endian IEEE float64, bin 0 first. No
// timestamps or host names: the file's bytes depend only on its contents. The file is written
// in one transaction beside the target (path + ".tmp") and renamed over it.
#include "gonio/storage/database.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/sphere.h"
#include "google/protobuf/text_format.h"

namespace gonio::storage {
namespace {

constexpr int kApplicationId = 0x474f4e49;  // "GONI"

constexpr const char* kSchema = R"sql(
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE wavelengths (idx INTEGER PRIMARY KEY, center_nm REAL NOT NULL,
                          lo_nm REAL NOT NULL, hi_nm REAL NOT NULL);
CREATE TABLE incident (idx INTEGER PRIMARY KEY, theta_deg REAL NOT NULL, phi_deg REAL NOT NULL,
                       rays INTEGER NOT NULL, reflected BLOB, transmitted BLOB, absorbed BLOB,
                       cut_off BLOB, lost BLOB);
CREATE TABLE records (id INTEGER PRIMARY KEY,
                      incident_idx INTEGER NOT NULL REFERENCES incident(idx),
                      cell_key INTEGER NOT NULL, level INTEGER NOT NULL,
                      transmitted INTEGER NOT NULL, ray_count INTEGER NOT NULL,
                      ratio BLOB NOT NULL, variance BLOB NOT NULL);
CREATE UNIQUE INDEX records_cell ON records (incident_idx, transmitted, cell_key);
)sql";

// --- SQLite handles (move-only RAII) -------------------------------------------------------

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
using DbPtr = std::unique_ptr<sqlite3, DbCloser>;
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using StmtPtr = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

std::string SqliteError(sqlite3* db) { return db ? sqlite3_errmsg(db) : "out of memory"; }

absl::Status Exec(sqlite3* db, const char* sql, const std::string& what) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : SqliteError(db);
    sqlite3_free(err);
    return absl::InternalError(absl::StrCat(what, ": ", msg));
  }
  return absl::OkStatus();
}

absl::StatusOr<StmtPtr> Prepare(sqlite3* db, const char* sql, const std::string& what) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK) {
    return absl::InternalError(absl::StrCat(what, ": ", SqliteError(db)));
  }
  return StmtPtr(s);
}

// --- Spectra as little-endian float64 BLOBs --------------------------------------------------

template <typename Doubles>
std::string EncodeSpectrum(const Doubles& values) {
  std::string out;
  out.reserve(values.size() * 8);
  for (double v : values) {
    const uint64_t bits = std::bit_cast<uint64_t>(v);
    for (int i = 0; i < 8; ++i) out.push_back(char((bits >> (8 * i)) & 0xff));
  }
  return out;
}

// False if the BLOB is not a whole number of float64s.
bool DecodeSpectrum(sqlite3_stmt* s, int col, google::protobuf::RepeatedField<double>* out) {
  const int n = sqlite3_column_bytes(s, col);
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s, col));
  if (n % 8 != 0) return false;
  out->Clear();
  out->Reserve(n / 8);
  for (int i = 0; i < n; i += 8) {
    uint64_t bits = 0;
    for (int k = 0; k < 8; ++k) bits |= uint64_t(p[i + k]) << (8 * k);
    out->Add(std::bit_cast<double>(bits));
  }
  return true;
}

void BindBlob(sqlite3_stmt* s, int col, const std::string& bytes) {
  // A non-null pointer even when empty, so an empty spectrum is x'' rather than NULL.
  sqlite3_bind_blob(s, col, bytes.data(), int(bytes.size()), SQLITE_TRANSIENT);
}

std::string RoundTrip(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// --- Writing ---------------------------------------------------------------------------------

absl::Status CheckShape(const BrdfDatabase& db, size_t bins) {
  const proto::BrdfSphere& s = db.sphere;
  if (size_t(s.wavelength_nm_size()) != bins) {
    return absl::InvalidArgumentError(absl::StrCat("sphere.wavelength_nm: has ",
                                                   s.wavelength_nm_size(),
                                                   " bins, the plan has ", bins));
  }
  for (int i = 0; i < s.incident_size(); ++i) {
    for (int j = 0; j < s.incident(i).records_size(); ++j) {
      const proto::CellRecord& r = s.incident(i).records(j);
      if (size_t(r.ratio_size()) != bins || (r.variance_size() != 0 &&
                                             size_t(r.variance_size()) != bins)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "sphere.incident[", i, "].records[", j, "]: ratio/variance have ", r.ratio_size(),
            "/", r.variance_size(), " values, the plan has ", bins, " bins"));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status WriteContents(sqlite3* sql, const BrdfDatabase& db,
                           const std::vector<proto::WavelengthBin>& bins) {
  const std::string pragmas =
      absl::StrCat("PRAGMA page_size = 4096; PRAGMA journal_mode = DELETE; ",
                   "PRAGMA application_id = ", kApplicationId, ";");
  absl::Status st = Exec(sql, pragmas.c_str(), "pragmas");
  if (!st.ok()) return st;
  if (!(st = Exec(sql, "BEGIN", "begin")).ok()) return st;
  if (!(st = Exec(sql, kSchema, "schema")).ok()) return st;

  std::string plan_text;
  google::protobuf::TextFormat::PrintToString(db.plan, &plan_text);
  const std::pair<const char*, std::string> meta[] = {
      {"format_version", std::to_string(kDatabaseFormatVersion)},
      {"created_by", "gonio " GONIO_VERSION},
      {"material_name", db.material.name()},
      {"material_text", proto::MaterialToText(db.material)},
      {"plan_text", plan_text},
      {"min_nm", RoundTrip(db.sphere.min_nm())},
      {"max_nm", RoundTrip(db.sphere.max_nm())},
  };
  {
    auto s = Prepare(sql, "INSERT INTO meta (key, value) VALUES (?, ?)", "meta");
    if (!s.ok()) return s.status();
    for (const auto& [k, v] : meta) {
      sqlite3_bind_text(s->get(), 1, k, -1, SQLITE_STATIC);
      sqlite3_bind_text(s->get(), 2, v.data(), int(v.size()), SQLITE_TRANSIENT);
      if (sqlite3_step(s->get()) != SQLITE_DONE) {
        return absl::InternalError(absl::StrCat("meta: ", SqliteError(sql)));
      }
      sqlite3_reset(s->get());
    }
  }
  {
    auto s = Prepare(sql, "INSERT INTO wavelengths VALUES (?, ?, ?, ?)", "wavelengths");
    if (!s.ok()) return s.status();
    for (size_t b = 0; b < bins.size(); ++b) {
      sqlite3_bind_int64(s->get(), 1, int64_t(b));
      sqlite3_bind_double(s->get(), 2, db.sphere.wavelength_nm(int(b)));
      sqlite3_bind_double(s->get(), 3, bins[b].lo_nm);
      sqlite3_bind_double(s->get(), 4, bins[b].hi_nm);
      if (sqlite3_step(s->get()) != SQLITE_DONE) {
        return absl::InternalError(absl::StrCat("wavelengths: ", SqliteError(sql)));
      }
      sqlite3_reset(s->get());
    }
  }
  auto inc = Prepare(sql, "INSERT INTO incident VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", "incident");
  if (!inc.ok()) return inc.status();
  auto rec = Prepare(sql,
                     "INSERT INTO records (incident_idx, cell_key, level, transmitted, "
                     "ray_count, ratio, variance) VALUES (?, ?, ?, ?, ?, ?, ?)",
                     "records");
  if (!rec.ok()) return rec.status();
  for (int i = 0; i < db.sphere.incident_size(); ++i) {
    const proto::IncidentSample& in = db.sphere.incident(i);
    sqlite3_stmt* s = inc->get();
    sqlite3_bind_int64(s, 1, i);
    sqlite3_bind_double(s, 2, in.incident().theta_deg());
    sqlite3_bind_double(s, 3, in.incident().phi_deg());
    sqlite3_bind_int64(s, 4, int64_t(in.rays()));
    BindBlob(s, 5, EncodeSpectrum(in.energy().reflected()));
    BindBlob(s, 6, EncodeSpectrum(in.energy().transmitted()));
    BindBlob(s, 7, EncodeSpectrum(in.energy().absorbed()));
    BindBlob(s, 8, EncodeSpectrum(in.energy().cut_off()));
    BindBlob(s, 9, EncodeSpectrum(in.energy().lost()));
    if (sqlite3_step(s) != SQLITE_DONE) {
      return absl::InternalError(absl::StrCat("incident[", i, "]: ", SqliteError(sql)));
    }
    sqlite3_reset(s);
    for (const proto::CellRecord& r : in.records()) {
      sqlite3_stmt* t = rec->get();
      sqlite3_bind_int64(t, 1, i);
      sqlite3_bind_int64(t, 2, static_cast<int64_t>(r.key()));
      sqlite3_bind_int(t, 3, KeyLevel(r.key()));
      sqlite3_bind_int(t, 4, r.transmitted() ? 1 : 0);
      sqlite3_bind_int64(t, 5, int64_t(r.ray_count()));
      BindBlob(t, 6, EncodeSpectrum(r.ratio()));
      BindBlob(t, 7, EncodeSpectrum(r.variance()));
      if (sqlite3_step(t) != SQLITE_DONE) {
        return absl::InternalError(
            absl::StrCat("incident[", i, "] record ", r.key(), ": ", SqliteError(sql)));
      }
      sqlite3_reset(t);
    }
  }
  return Exec(sql, "COMMIT", "commit");
}

void SyncDirectory(const std::filesystem::path& file) {
  std::filesystem::path dir = file.parent_path();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// --- Reading ---------------------------------------------------------------------------------

absl::Status NotGonio(const std::string& path, const std::string& why) {
  return absl::InvalidArgumentError(
      absl::StrCat(path, ": not a gonio BRDF database (", why, ")"));
}

// Opens read-only and checks that the file is a gonio database this build can read.
absl::StatusOr<DbPtr> OpenForReading(const std::string& path, int* version) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  DbPtr db(raw);
  if (rc != SQLITE_OK) return NotGonio(path, SqliteError(raw));
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db.get(), "SELECT value FROM meta WHERE key = 'format_version'", -1,
                         &s, nullptr) != SQLITE_OK) {
    return NotGonio(path, SqliteError(db.get()));
  }
  StmtPtr stmt(s);
  if (sqlite3_step(s) != SQLITE_ROW) return NotGonio(path, "no format_version in meta");
  const char* text = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  char* end = nullptr;
  const long v = text ? std::strtol(text, &end, 10) : 0;
  if (!text || end == text || *end != '\0' || v < 1) {
    return NotGonio(path, absl::StrCat("format_version '", text ? text : "", "'"));
  }
  if (v > kDatabaseFormatVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": BRDF database format version ",
                                                      v, ", this gonio reads up to ",
                                                      kDatabaseFormatVersion));
  }
  *version = int(v);
  return db;
}

absl::Status Corrupt(const std::string& path, const std::string& what) {
  return absl::DataLossError(absl::StrCat(path, ": corrupt BRDF database: ", what));
}

}  // namespace

absl::Status WriteBrdfDatabase(const std::string& path, const BrdfDatabase& db) {
  const std::vector<proto::WavelengthBin> bins =
      proto::WavelengthBins(proto::WithDefaults(db.plan));
  absl::Status st = CheckShape(db, bins.size());
  if (!st.ok()) return st;

  const std::string tmp = path + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  std::filesystem::remove(tmp + "-journal", ec);
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(tmp.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                           nullptr);
  DbPtr sql(raw);
  if (rc != SQLITE_OK) {
    st = absl::InternalError(SqliteError(raw));
  } else {
    st = WriteContents(sql.get(), db, bins);
  }
  if (st.ok()) {
    rc = sqlite3_close(sql.release());
    if (rc != SQLITE_OK) st = absl::InternalError(absl::StrCat("close: ", sqlite3_errstr(rc)));
  }
  sql.reset();
  if (st.ok()) {
    std::filesystem::rename(tmp, path, ec);
    if (ec) st = absl::InternalError(absl::StrCat("rename ", tmp, ": ", ec.message()));
  }
  if (!st.ok()) {
    std::filesystem::remove(tmp, ec);
    std::filesystem::remove(tmp + "-journal", ec);
    return absl::Status(st.code(), absl::StrCat(path, ": writing the BRDF database: ",
                                                std::string(st.message())));
  }
  SyncDirectory(path);
  return absl::OkStatus();
}

absl::StatusOr<BrdfDatabase> ReadBrdfDatabase(const std::string& path) {
  int version = 0;
  absl::StatusOr<DbPtr> opened = OpenForReading(path, &version);
  if (!opened.ok()) return opened.status();
  sqlite3* sql = opened->get();
  BrdfDatabase out;

  std::map<std::string, std::string> meta;
  {
    auto s = Prepare(sql, "SELECT key, value FROM meta", "meta");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    while (sqlite3_step(s->get()) == SQLITE_ROW) {
      const auto* k = reinterpret_cast<const char*>(sqlite3_column_text(s->get(), 0));
      const auto* v = reinterpret_cast<const char*>(sqlite3_column_text(s->get(), 1));
      if (k) meta[k] = v ? v : "";
    }
  }
  for (const char* k : {"material_text", "plan_text", "min_nm", "max_nm"}) {
    if (!meta.count(k)) return Corrupt(path, absl::StrCat("meta has no ", k));
  }
  if (!google::protobuf::TextFormat::ParseFromString(meta["material_text"], &out.material)) {
    return Corrupt(path, "meta.material_text does not parse");
  }
  if (!google::protobuf::TextFormat::ParseFromString(meta["plan_text"], &out.plan)) {
    return Corrupt(path, "meta.plan_text does not parse");
  }
  proto::BrdfSphere& sphere = out.sphere;
  sphere.set_min_nm(std::strtod(meta["min_nm"].c_str(), nullptr));
  sphere.set_max_nm(std::strtod(meta["max_nm"].c_str(), nullptr));

  {
    auto s = Prepare(sql, "SELECT idx, center_nm FROM wavelengths ORDER BY idx", "wavelengths");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    while (sqlite3_step(s->get()) == SQLITE_ROW) {
      if (sqlite3_column_int64(s->get(), 0) != sphere.wavelength_nm_size()) {
        return Corrupt(path, "wavelengths.idx is not 0..n-1");
      }
      sphere.add_wavelength_nm(sqlite3_column_double(s->get(), 1));
    }
  }
  const size_t bins = sphere.wavelength_nm_size();
  {
    auto s = Prepare(sql,
                     "SELECT idx, theta_deg, phi_deg, rays, reflected, transmitted, absorbed, "
                     "cut_off, lost FROM incident ORDER BY idx",
                     "incident");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    while (sqlite3_step(s->get()) == SQLITE_ROW) {
      sqlite3_stmt* r = s->get();
      if (sqlite3_column_int64(r, 0) != sphere.incident_size()) {
        return Corrupt(path, "incident.idx is not 0..n-1");
      }
      proto::IncidentSample* in = sphere.add_incident();
      in->mutable_incident()->set_theta_deg(sqlite3_column_double(r, 1));
      in->mutable_incident()->set_phi_deg(sqlite3_column_double(r, 2));
      in->set_rays(uint64_t(sqlite3_column_int64(r, 3)));
      proto::EnergyBalance* e = in->mutable_energy();
      if (!DecodeSpectrum(r, 4, e->mutable_reflected()) ||
          !DecodeSpectrum(r, 5, e->mutable_transmitted()) ||
          !DecodeSpectrum(r, 6, e->mutable_absorbed()) ||
          !DecodeSpectrum(r, 7, e->mutable_cut_off()) ||
          !DecodeSpectrum(r, 8, e->mutable_lost())) {
        return Corrupt(path, absl::StrCat("incident ", sphere.incident_size() - 1,
                                          ": energy BLOB is not float64s"));
      }
    }
  }
  {
    auto s = Prepare(sql,
                     "SELECT incident_idx, cell_key, transmitted, ray_count, ratio, variance "
                     "FROM records ORDER BY id",
                     "records");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      sqlite3_stmt* r = s->get();
      const int64_t i = sqlite3_column_int64(r, 0);
      if (i < 0 || i >= sphere.incident_size()) {
        return Corrupt(path, absl::StrCat("records.incident_idx ", i, " out of range"));
      }
      proto::CellRecord* rec = sphere.mutable_incident(int(i))->add_records();
      rec->set_key(static_cast<uint64_t>(sqlite3_column_int64(r, 1)));
      rec->set_transmitted(sqlite3_column_int(r, 2) != 0);
      rec->set_ray_count(uint64_t(sqlite3_column_int64(r, 3)));
      if (!DecodeSpectrum(r, 4, rec->mutable_ratio()) ||
          !DecodeSpectrum(r, 5, rec->mutable_variance()) ||
          size_t(rec->ratio_size()) != bins) {
        return Corrupt(path, absl::StrCat("record of cell ", rec->key(), ": ratio is not ",
                                          bins, " float64s"));
      }
    }
    if (rc != SQLITE_DONE) return Corrupt(path, SqliteError(sql));
  }
  return out;
}

absl::StatusOr<DatabaseInfo> InspectBrdfDatabase(const std::string& path) {
  DatabaseInfo info;
  absl::StatusOr<DbPtr> opened = OpenForReading(path, &info.format_version);
  if (!opened.ok()) return opened.status();
  sqlite3* sql = opened->get();
  std::error_code ec;
  info.file_bytes = std::filesystem::file_size(path, ec);
  auto count = [&](const char* q) -> absl::StatusOr<uint64_t> {
    auto s = Prepare(sql, q, "count");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    if (sqlite3_step(s->get()) != SQLITE_ROW) return Corrupt(path, SqliteError(sql));
    return uint64_t(sqlite3_column_int64(s->get(), 0));
  };
  absl::StatusOr<uint64_t> n = count("SELECT COUNT(*) FROM records");
  if (!n.ok()) return n.status();
  info.records = *n;
  n = count("SELECT COUNT(DISTINCT cell_key) FROM records");
  if (!n.ok()) return n.status();
  info.cells = *n;
  auto s = Prepare(sql,
                   "SELECT level, COUNT(DISTINCT cell_key) FROM records GROUP BY level "
                   "ORDER BY level",
                   "levels");
  if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
  while (sqlite3_step(s->get()) == SQLITE_ROW) {
    const int64_t level = sqlite3_column_int64(s->get(), 0);
    if (level < 0 || level > kMaxLevel) return Corrupt(path, "records.level out of range");
    if (info.cells_per_level.size() <= size_t(level)) info.cells_per_level.resize(level + 1, 0);
    info.cells_per_level[level] = uint64_t(sqlite3_column_int64(s->get(), 1));
  }
  return info;
}

absl::StatusOr<std::string> FileSha256(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open: ", std::strerror(errno)));
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    return absl::InternalError("sha256: cannot initialise OpenSSL digest");
  }
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const std::streamsize got = in.gcount();
    if (got > 0 && EVP_DigestUpdate(ctx.get(), buf.data(), size_t(got)) != 1) {
      return absl::InternalError("sha256: digest update failed");
    }
  }
  if (in.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), md, &len) != 1) {
    return absl::InternalError("sha256: digest final failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) {
    hex.push_back(kHex[md[i] >> 4]);
    hex.push_back(kHex[md[i] & 15]);
  }
  return hex;
}

}  // namespace gonio::storage
