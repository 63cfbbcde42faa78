// The BRDF database file, format version 2: one self-contained SQLite file that a plain
// `sqlite3` shell reads in full -- spectra are JSON arrays and two views unnest them -- so no
// gonio code is needed to use it.
//
//   PRAGMA page_size = 4096; PRAGMA journal_mode = DELETE;
//   PRAGMA application_id = 0x474f4e49;                          -- "GONI"
//
//   CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
//     format_version  "2" (a reader refuses a larger one)
//     created_by      "gonio <GONIO_VERSION>"
//     material_name   Material.name
//     material_text   the Material in protobuf text format (proto/gonio/material.proto)
//     plan_text       the SamplingPlan in protobuf text format (proto/gonio/sampling.proto)
//     min_nm, max_nm  the spectral range, "%.17g" (round-trips)
//     ambient_index   n_a and n_b of Tt below: the ambient medium's index and the backing's
//     backing_index   (the ambient's again for an opaque backing), "%.17g"
//     orientation     "averaged", "fixed" or "flat": how the tracer met the tile's orientation
//                     (proto/gonio/capture.proto Orientation, proto::OrientationOf). Optional:
//                     a file written before issue 26 has none and reads as UNRECORDED.
//   CREATE TABLE wavelengths (idx INTEGER PRIMARY KEY,           -- bin b of every spectrum
//                             center_nm REAL, lo_nm REAL, hi_nm REAL);
//   CREATE TABLE incident (idx INTEGER PRIMARY KEY,              -- plan order, 0..n-1
//                          theta_deg REAL, phi_deg REAL,
//                          rays INTEGER,                         -- incident rays traced
//                          frame TEXT,                           -- 'specular' or 'surface'
//                          reflected TEXT, transmitted TEXT,     -- EnergyBalance, per bin, as
//                          absorbed TEXT, cut_off TEXT, lost TEXT);  -- fractions of D_i
//   CREATE TABLE cells (cell_key INTEGER PRIMARY KEY,            -- storage/sphere.h key, the
//                       level INTEGER, root INTEGER,             -- int64 with the same 64 bits
//                       parent_key INTEGER,                      -- NULL at a root
//                       solid_angle_sr REAL,                     -- exact
//                       ax REAL, ay REAL, az REAL, bx REAL, by REAL, bz REAL,
//                       cx REAL, cy REAL, cz REAL);  -- vertices, counter-clockwise from outside
//     The nodes of the merged sphere that hold a record (paper 3.2): a node may be a leaf for one
//     incident direction and hold the coarser record of another.
//   CREATE TABLE records (id INTEGER PRIMARY KEY,   -- sphere order: incident, then
//                         incident_idx INTEGER,     -- (transmitted, cell_key as unsigned)
//                         cell_key INTEGER, level INTEGER,
//                         transmitted INTEGER,      -- 0 reflected, 1 transmitted
//                         ray_count INTEGER,        -- exits captured
//                         ratio TEXT,               -- eq. 8, D_k / D_i, per bin
//                         variance TEXT);           -- Var(ratio), Monte Carlo, per bin
//   CREATE UNIQUE INDEX records_cell ON records (incident_idx, transmitted, cell_key);
//   CREATE TABLE mueller (record_id INTEGER PRIMARY KEY REFERENCES records(id),
//                         value TEXT,              -- 16 per bin, bin-major, row-major
//                         variance TEXT);          -- per element
//     Only in a database of a polarimetric plan (SamplingPlan.polarimetric): each record's Mueller
//     matrix per bin (CellRecord.mueller; frames and signs in storage/mueller.h), element 0 of a
//     bin equal to the record's ratio. A plain plan's database has no such table.
//   CREATE VIEW record_values  -- one row per record and bin: record_id, incident_idx, theta_deg,
//     phi_deg, cell_key, level, transmitted, ray_count, bin, center_nm, ratio, variance
//   CREATE VIEW albedo         -- one row per incident direction and bin: incident_idx,
//     theta_deg, phi_deg, bin, center_nm, reflectance, transmittance (sums of the ratios)
//
// Spectra are JSON arrays of numbers, bin 0 first, each the shortest decimal that reads back as
// the same double: `SELECT json_extract(ratio, '$[3]') FROM records` is bin 3.
//
// Frames (paper 3.3). The keys of a 'specular' incident direction index outgoing directions after
// Tr (reflected records) or Tt (transmitted ones), which take the mirror and the ideal
// transmission direction to +z; those of a 'surface' one index them as they are. With
// b = phi + 180 degrees, t = theta and u = asin(min(1, n_a / n_b sin t)) they are the rotations
//   Tr = ( cos t cos b,  cos t sin b, -sin t)     Tt = (-cos u cos b, -cos u sin b, -sin u)
//        (-sin b,        cos b,        0    )          (-sin b,        cos b,        0    )
//        ( sin t cos b,  sin t sin b,  cos t)          ( sin u cos b,  sin u sin b, -cos u)
// so the transpose maps a cell's vertices back to the surface frame; there a record's BRDF
// (eq. 9) is its ratio over the cell's projected solid angle on the record's side of the horizon.
//
// Format 1 (read, never written): no cells table and no frame column, every key in the surface
// frame, and every spectrum a BLOB of little-endian IEEE float64s, bin 0 first.
//
// No timestamps or host names: the file's bytes depend only on its contents. It is written in
// one transaction beside the target (path + ".tmp") and renamed over it.
#include "gonio/storage/database.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "google/protobuf/text_format.h"

namespace gonio::storage {
namespace {

constexpr int kApplicationId = 0x474f4e49;  // "GONI"

constexpr const char* kSchema = R"sql(
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE wavelengths (idx INTEGER PRIMARY KEY, center_nm REAL NOT NULL,
                          lo_nm REAL NOT NULL, hi_nm REAL NOT NULL);
CREATE TABLE incident (idx INTEGER PRIMARY KEY, theta_deg REAL NOT NULL, phi_deg REAL NOT NULL,
                       rays INTEGER NOT NULL, frame TEXT NOT NULL, reflected TEXT NOT NULL,
                       transmitted TEXT NOT NULL, absorbed TEXT NOT NULL, cut_off TEXT NOT NULL,
                       lost TEXT NOT NULL);
CREATE TABLE cells (cell_key INTEGER PRIMARY KEY, level INTEGER NOT NULL, root INTEGER NOT NULL,
                    parent_key INTEGER, solid_angle_sr REAL NOT NULL,
                    ax REAL NOT NULL, ay REAL NOT NULL, az REAL NOT NULL,
                    bx REAL NOT NULL, by REAL NOT NULL, bz REAL NOT NULL,
                    cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL);
CREATE TABLE records (id INTEGER PRIMARY KEY,
                      incident_idx INTEGER NOT NULL REFERENCES incident(idx),
                      cell_key INTEGER NOT NULL REFERENCES cells(cell_key),
                      level INTEGER NOT NULL, transmitted INTEGER NOT NULL,
                      ray_count INTEGER NOT NULL, ratio TEXT NOT NULL, variance TEXT NOT NULL);
CREATE UNIQUE INDEX records_cell ON records (incident_idx, transmitted, cell_key);
CREATE VIEW record_values AS
  SELECT r.id AS record_id, r.incident_idx, i.theta_deg, i.phi_deg, r.cell_key, r.level,
         r.transmitted, r.ray_count, w.idx AS bin, w.center_nm,
         json_extract(r.ratio, '$[' || w.idx || ']') AS ratio,
         json_extract(r.variance, '$[' || w.idx || ']') AS variance
  FROM records r JOIN incident i ON i.idx = r.incident_idx CROSS JOIN wavelengths w;
CREATE VIEW albedo AS
  SELECT incident_idx, theta_deg, phi_deg, bin, center_nm,
         total(CASE WHEN transmitted = 0 THEN ratio END) AS reflectance,
         total(CASE WHEN transmitted = 1 THEN ratio END) AS transmittance
  FROM record_values GROUP BY incident_idx, bin;
)sql";

// Only in a polarimetric plan's database (the schema above).
constexpr const char* kMuellerSchema = R"sql(
CREATE TABLE mueller (record_id INTEGER PRIMARY KEY REFERENCES records(id),
                      value TEXT NOT NULL, variance TEXT NOT NULL);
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

// --- Spectra as JSON arrays (format 2) and float64 BLOBs (format 1) --------------------------

template <typename Doubles>
std::string EncodeJson(const Doubles& values) {
  std::string out = "[";
  char buf[32];
  for (double v : values) {
    if (out.size() > 1) out.push_back(',');
    const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
    out.append(buf, r.ptr);
  }
  out.push_back(']');
  return out;
}

// False unless the text is a JSON array of numbers.
bool DecodeJson(const char* text, int n, google::protobuf::RepeatedField<double>* out) {
  out->Clear();
  if (!text) return false;
  const char* p = text;
  const char* end = text + n;
  auto skip = [&] {
    while (p < end && (*p == ' ' || *p == '\n' || *p == '\t' || *p == '\r')) ++p;
  };
  skip();
  if (p == end || *p++ != '[') return false;
  skip();
  if (p < end && *p == ']') return ++p, skip(), p == end;
  for (;;) {
    skip();
    double v;
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc()) return false;
    out->Add(v);
    p = r.ptr;
    skip();
    if (p == end) return false;
    if (*p == ']') break;
    if (*p++ != ',') return false;
  }
  ++p;
  skip();
  return p == end;
}

bool DecodeColumn(sqlite3_stmt* s, int col, int version,
                  google::protobuf::RepeatedField<double>* out) {
  if (version >= 2) {
    return DecodeJson(reinterpret_cast<const char*>(sqlite3_column_text(s, col)),
                      sqlite3_column_bytes(s, col), out);
  }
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

void BindText(sqlite3_stmt* s, int col, const std::string& text) {
  sqlite3_bind_text(s, col, text.data(), int(text.size()), SQLITE_TRANSIENT);
}

std::string RoundTrip(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

const char* FrameName(proto::CellFrame f) {
  return f == proto::CELL_FRAME_SPECULAR ? "specular" : "surface";
}

// --- Writing ---------------------------------------------------------------------------------

template <typename Doubles>
bool AllFinite(const Doubles& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

const char* OrientationName(proto::Orientation o) {
  switch (o) {
    case proto::ORIENTATION_AVERAGED:
      return "averaged";
    case proto::ORIENTATION_FIXED:
      return "fixed";
    case proto::ORIENTATION_FLAT:
      return "flat";
    default:
      break;
  }
  return "unrecorded";
}

absl::Status CheckShape(const BrdfDatabase& db, size_t bins, const CaptureFrame& indices) {
  const proto::BrdfSphere& s = db.sphere;
  if (size_t(s.wavelength_nm_size()) != bins) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sphere.wavelength_nm: has ", s.wavelength_nm_size(), " bins, the plan has ", bins));
  }
  if ((s.ambient_index() != 0 && s.ambient_index() != indices.n_ambient) ||
      (s.backing_index() != 0 && s.backing_index() != indices.n_backing)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sphere.ambient_index: the sphere's Tt indices (", s.ambient_index(), ", ",
                     s.backing_index(), ") are not the material's (", indices.n_ambient, ", ",
                     indices.n_backing, ")"));
  }
  for (int i = 0; i < s.incident_size(); ++i) {
    const proto::EnergyBalance& e = s.incident(i).energy();
    if (!AllFinite(e.reflected()) || !AllFinite(e.transmitted()) || !AllFinite(e.absorbed()) ||
        !AllFinite(e.cut_off()) || !AllFinite(e.lost())) {
      return absl::InvalidArgumentError(
          absl::StrCat("sphere.incident[", i, "].energy: not finite"));
    }
    for (int j = 0; j < s.incident(i).records_size(); ++j) {
      const proto::CellRecord& r = s.incident(i).records(j);
      const std::string field = absl::StrCat("sphere.incident[", i, "].records[", j, "]");
      if (size_t(r.ratio_size()) != bins ||
          (r.variance_size() != 0 && size_t(r.variance_size()) != bins)) {
        return absl::InvalidArgumentError(absl::StrCat(field, ": ratio/variance have ",
                                                       r.ratio_size(), "/", r.variance_size(),
                                                       " values, the plan has ", bins, " bins"));
      }
      if (!AllFinite(r.ratio()) || !AllFinite(r.variance()) || !AllFinite(r.mueller()) ||
          !AllFinite(r.mueller_variance())) {
        return absl::InvalidArgumentError(absl::StrCat(field, ": not finite"));
      }
      if ((r.mueller_size() != 0 && size_t(r.mueller_size()) != 16 * bins) ||
          r.mueller_variance_size() != r.mueller_size()) {
        return absl::InvalidArgumentError(
            absl::StrCat(field, ": mueller/mueller_variance have ", r.mueller_size(), "/",
                         r.mueller_variance_size(), " values, not 16 per bin (", 16 * bins, ")"));
      }
      if (KeyLevel(r.key()) > kMaxLevel) {
        return absl::InvalidArgumentError(absl::StrCat(field, ".key: level above ", kMaxLevel));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status Step(sqlite3* sql, sqlite3_stmt* s, const std::string& what) {
  if (sqlite3_step(s) != SQLITE_DONE) {
    return absl::InternalError(absl::StrCat(what, ": ", SqliteError(sql)));
  }
  sqlite3_reset(s);
  return absl::OkStatus();
}

absl::Status WriteContents(sqlite3* sql, const BrdfDatabase& db,
                           const std::vector<proto::WavelengthBin>& bins,
                           const CaptureFrame& indices) {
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
      {"ambient_index", RoundTrip(indices.n_ambient)},
      {"backing_index", RoundTrip(indices.n_backing)},
      {"orientation", OrientationName(db.sphere.orientation() != proto::ORIENTATION_UNRECORDED
                                          ? db.sphere.orientation()
                                          : proto::OrientationOf(db.material, db.plan))},
  };
  {
    auto s = Prepare(sql, "INSERT INTO meta (key, value) VALUES (?, ?)", "meta");
    if (!s.ok()) return s.status();
    for (const auto& [k, v] : meta) {
      sqlite3_bind_text(s->get(), 1, k, -1, SQLITE_STATIC);
      BindText(s->get(), 2, v);
      if (!(st = Step(sql, s->get(), "meta")).ok()) return st;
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
      if (!(st = Step(sql, s->get(), "wavelengths")).ok()) return st;
    }
  }
  {
    // The nodes holding records, in unsigned key order.
    std::set<CellKey> keys;
    for (const proto::IncidentSample& in : db.sphere.incident()) {
      for (const proto::CellRecord& r : in.records()) keys.insert(r.key());
    }
    auto s = Prepare(sql, "INSERT INTO cells VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                     "cells");
    if (!s.ok()) return s.status();
    for (CellKey k : keys) {
      sqlite3_stmt* c = s->get();
      const Triangle t = CellTriangle(k);
      sqlite3_bind_int64(c, 1, static_cast<int64_t>(k));
      sqlite3_bind_int(c, 2, KeyLevel(k));
      sqlite3_bind_int(c, 3, KeyRoot(k));
      if (KeyLevel(k) > 0) {
        sqlite3_bind_int64(c, 4, static_cast<int64_t>(ParentKey(k)));
      } else {
        sqlite3_bind_null(c, 4);
      }
      sqlite3_bind_double(c, 5, SolidAngle(t));
      int col = 6;
      for (const Vec3& v : {t.a, t.b, t.c}) {
        sqlite3_bind_double(c, col++, v.x);
        sqlite3_bind_double(c, col++, v.y);
        sqlite3_bind_double(c, col++, v.z);
      }
      if (!(st = Step(sql, c, "cells")).ok()) return st;
    }
  }
  auto inc = Prepare(sql, "INSERT INTO incident VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", "incident");
  if (!inc.ok()) return inc.status();
  auto rec = Prepare(sql,
                     "INSERT INTO records (incident_idx, cell_key, level, transmitted, "
                     "ray_count, ratio, variance) VALUES (?, ?, ?, ?, ?, ?, ?)",
                     "records");
  if (!rec.ok()) return rec.status();
  bool polarimetric = false;
  for (const proto::IncidentSample& in : db.sphere.incident()) {
    for (const proto::CellRecord& r : in.records()) polarimetric |= r.mueller_size() > 0;
  }
  absl::StatusOr<StmtPtr> mueller;
  if (polarimetric) {
    if (!(st = Exec(sql, kMuellerSchema, "mueller schema")).ok()) return st;
    mueller = Prepare(sql, "INSERT INTO mueller VALUES (?, ?, ?)", "mueller");
    if (!mueller.ok()) return mueller.status();
  }
  for (int i = 0; i < db.sphere.incident_size(); ++i) {
    const proto::IncidentSample& in = db.sphere.incident(i);
    sqlite3_stmt* s = inc->get();
    sqlite3_bind_int64(s, 1, i);
    sqlite3_bind_double(s, 2, in.incident().theta_deg());
    sqlite3_bind_double(s, 3, in.incident().phi_deg());
    sqlite3_bind_int64(s, 4, int64_t(in.rays()));
    sqlite3_bind_text(s, 5, FrameName(in.frame()), -1, SQLITE_STATIC);
    BindText(s, 6, EncodeJson(in.energy().reflected()));
    BindText(s, 7, EncodeJson(in.energy().transmitted()));
    BindText(s, 8, EncodeJson(in.energy().absorbed()));
    BindText(s, 9, EncodeJson(in.energy().cut_off()));
    BindText(s, 10, EncodeJson(in.energy().lost()));
    if (!(st = Step(sql, s, absl::StrCat("incident[", i, "]"))).ok()) return st;
    for (const proto::CellRecord& r : in.records()) {
      sqlite3_stmt* t = rec->get();
      sqlite3_bind_int64(t, 1, i);
      sqlite3_bind_int64(t, 2, static_cast<int64_t>(r.key()));
      sqlite3_bind_int(t, 3, KeyLevel(r.key()));
      sqlite3_bind_int(t, 4, r.transmitted() ? 1 : 0);
      sqlite3_bind_int64(t, 5, int64_t(r.ray_count()));
      BindText(t, 6, EncodeJson(r.ratio()));
      BindText(t, 7, EncodeJson(r.variance()));
      if (!(st = Step(sql, t, absl::StrCat("incident[", i, "] record ", r.key()))).ok()) {
        return st;
      }
      if (polarimetric) {
        sqlite3_stmt* m = mueller->get();
        sqlite3_bind_int64(m, 1, sqlite3_last_insert_rowid(sql));
        BindText(m, 2, EncodeJson(r.mueller()));
        BindText(m, 3, EncodeJson(r.mueller_variance()));
        if (!(st = Step(sql, m, absl::StrCat("incident[", i, "] mueller ", r.key()))).ok()) {
          return st;
        }
      }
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
  return absl::InvalidArgumentError(absl::StrCat(path, ": not a gonio BRDF database (", why, ")"));
}

absl::Status Corrupt(const std::string& path, const std::string& what) {
  return absl::DataLossError(absl::StrCat(path, ": corrupt BRDF database: ", what));
}

uint32_t BigEndian32(const unsigned char* p) {
  return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
}

// Tells a gonio database from any other file by its 100-byte SQLite header (the layout of
// sqlite.org/fileformat.html): the magic string, then the application_id the writer sets. Read
// by hand because SQLite refuses even `PRAGMA application_id` on a truncated file, which would
// make a cut-short download look like a foreign file. A header that states more pages than the
// file holds is a truncated gonio database.
absl::Status CheckHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotGonio(path, absl::StrCat("cannot open: ", std::strerror(errno)));
  unsigned char h[100] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const std::streamsize got = in.gcount();
  if (got == 0) return NotGonio(path, "the file is empty");
  static constexpr char kMagic[] = "SQLite format 3";  // with its NUL: 16 bytes
  if (got < std::streamsize(sizeof h) || std::memcmp(h, kMagic, sizeof kMagic) != 0) {
    return NotGonio(path, "not an SQLite file");
  }
  const uint32_t app = BigEndian32(h + 68);
  if (app != uint32_t(kApplicationId)) {
    return NotGonio(
        path, absl::StrCat("SQLite application_id is 0x", absl::Hex(app, absl::kZeroPad8),
                           "; a gonio database has 0x",
                           absl::Hex(uint32_t(kApplicationId), absl::kZeroPad8), ", \"GONI\""));
  }
  const uint32_t raw_page = uint32_t(h[16]) << 8 | h[17];
  const uint64_t page_size = raw_page == 1 ? 65536 : raw_page;
  const uint32_t pages = BigEndian32(h + 28);
  // The stated size is valid when the change counter matches version-valid-for.
  const bool stated = pages != 0 && std::memcmp(h + 24, h + 92, 4) == 0;
  std::error_code ec;
  const uint64_t bytes = std::filesystem::file_size(path, ec);
  if (!ec && stated && bytes < page_size * pages) {
    return Corrupt(path, absl::StrCat("truncated: the file has ", bytes,
                                      " bytes, its header states ", page_size * pages));
  }
  return absl::OkStatus();
}

// Opens read-only and checks that the file is a gonio database this build can read and that
// SQLite finds its structure intact (PRAGMA quick_check: every page and b-tree, not the indices'
// contents).
absl::StatusOr<DbPtr> OpenForReading(const std::string& path, int* version) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  }
  if (absl::Status st = CheckHeader(path); !st.ok()) return st;
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  DbPtr db(raw);
  if (rc != SQLITE_OK) return Corrupt(path, SqliteError(raw));
  {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db.get(), "PRAGMA quick_check(1)", -1, &s, nullptr) != SQLITE_OK) {
      return Corrupt(path, SqliteError(db.get()));
    }
    StmtPtr stmt(s);
    if (sqlite3_step(s) != SQLITE_ROW) return Corrupt(path, SqliteError(db.get()));
    const char* text = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    if (!text || std::string(text) != "ok") {
      return Corrupt(path, absl::StrCat("SQLite integrity check: ", text ? text : "no answer"));
    }
  }
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db.get(), "SELECT value FROM meta WHERE key = 'format_version'", -1, &s,
                         nullptr) != SQLITE_OK) {
    return Corrupt(path, SqliteError(db.get()));
  }
  StmtPtr stmt(s);
  if (sqlite3_step(s) != SQLITE_ROW) return Corrupt(path, "no format_version in meta");
  const char* text = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  char* end = nullptr;
  const long v = text ? std::strtol(text, &end, 10) : 0;
  if (!text || end == text || *end != '\0' || v < 1) {
    return Corrupt(path, absl::StrCat("format_version '", text ? text : "", "'"));
  }
  if (v > kDatabaseFormatVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat(path, ": BRDF database format version ", v, ", this gonio reads up to ",
                     kDatabaseFormatVersion, "; use a newer gonio"));
  }
  *version = int(v);
  return db;
}

bool ParseDouble(const std::string& s, double* v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// The mueller table of a polarimetric database, if it has one, into the records (in id order, as
// ReadBrdfDatabase reads them).
absl::Status ReadMueller(sqlite3* sql, const std::string& path, size_t bins,
                         proto::BrdfSphere* sphere) {
  {
    auto s = Prepare(sql, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'mueller'",
                     "mueller");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    if (sqlite3_step(s->get()) != SQLITE_ROW) return absl::OkStatus();
  }
  std::vector<proto::CellRecord*> by_id;
  for (proto::IncidentSample& in : *sphere->mutable_incident()) {
    for (proto::CellRecord& r : *in.mutable_records()) by_id.push_back(&r);
  }
  auto s = Prepare(sql,
                   "SELECT r.id, m.value, m.variance FROM records r LEFT JOIN mueller m ON "
                   "m.record_id = r.id ORDER BY r.id",
                   "mueller");
  if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
  size_t j = 0;
  int rc;
  while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
    if (j >= by_id.size()) return Corrupt(path, "mueller: more records than read");
    proto::CellRecord* rec = by_id[j++];
    if (sqlite3_column_type(s->get(), 1) == SQLITE_NULL) {
      return Corrupt(path, absl::StrCat("record of cell ", rec->key(), ": no mueller row"));
    }
    if (!DecodeColumn(s->get(), 1, 2, rec->mutable_mueller()) ||
        !DecodeColumn(s->get(), 2, 2, rec->mutable_mueller_variance()) ||
        size_t(rec->mueller_size()) != 16 * bins ||
        rec->mueller_variance_size() != rec->mueller_size()) {
      return Corrupt(path, absl::StrCat("record of cell ", rec->key(), ": mueller is not ",
                                        16 * bins, " numbers"));
    }
  }
  if (rc != SQLITE_DONE) return Corrupt(path, SqliteError(sql));
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteBrdfDatabase(const std::string& path, const BrdfDatabase& db) {
  const std::vector<proto::WavelengthBin> bins =
      proto::WavelengthBins(proto::WithDefaults(db.plan));
  const CaptureFrame indices = CaptureFrameFor(db.material, proto::Direction());
  absl::Status st = CheckShape(db, bins.size(), indices);
  if (!st.ok()) return st;

  const std::string tmp = path + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  std::filesystem::remove(tmp + "-journal", ec);
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(tmp.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  DbPtr sql(raw);
  if (rc != SQLITE_OK) {
    st = absl::InternalError(SqliteError(raw));
  } else {
    st = WriteContents(sql.get(), db, bins, indices);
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
    return absl::Status(
        st.code(), absl::StrCat(path, ": writing the BRDF database: ", std::string(st.message())));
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
  std::vector<const char*> required = {"material_text", "plan_text", "min_nm", "max_nm"};
  if (version >= 2) {
    required.push_back("ambient_index");
    required.push_back("backing_index");
  }
  for (const char* k : required) {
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
  if (version >= 2) {
    double na = 0, nb = 0;
    if (!ParseDouble(meta["ambient_index"], &na) || !ParseDouble(meta["backing_index"], &nb) ||
        !(na > 0) || !(nb > 0)) {
      return Corrupt(path, "meta.ambient_index/backing_index are not indices");
    }
    sphere.set_ambient_index(na);
    sphere.set_backing_index(nb);
  } else {
    const CaptureFrame f = CaptureFrameFor(out.material, proto::Direction());
    sphere.set_ambient_index(f.n_ambient);
    sphere.set_backing_index(f.n_backing);
  }

  if (auto o = meta.find("orientation"); o != meta.end()) {
    proto::Orientation parsed = proto::ORIENTATION_UNRECORDED;
    for (proto::Orientation k :
         {proto::ORIENTATION_AVERAGED, proto::ORIENTATION_FIXED, proto::ORIENTATION_FLAT}) {
      if (o->second == OrientationName(k)) parsed = k;
    }
    if (parsed == proto::ORIENTATION_UNRECORDED) {
      return Corrupt(path, absl::StrCat("meta.orientation '", o->second,
                                        "' is none of averaged, fixed, flat"));
    }
    sphere.set_orientation(parsed);
  }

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
                     version >= 2 ? "SELECT idx, theta_deg, phi_deg, rays, reflected, transmitted, "
                                    "absorbed, cut_off, lost, frame FROM incident ORDER BY idx"
                                  : "SELECT idx, theta_deg, phi_deg, rays, reflected, transmitted, "
                                    "absorbed, cut_off, lost FROM incident ORDER BY idx",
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
      if (!DecodeColumn(r, 4, version, e->mutable_reflected()) ||
          !DecodeColumn(r, 5, version, e->mutable_transmitted()) ||
          !DecodeColumn(r, 6, version, e->mutable_absorbed()) ||
          !DecodeColumn(r, 7, version, e->mutable_cut_off()) ||
          !DecodeColumn(r, 8, version, e->mutable_lost())) {
        return Corrupt(path, absl::StrCat("incident ", sphere.incident_size() - 1,
                                          ": an energy spectrum does not decode"));
      }
      if (version >= 2) {
        const auto* f = reinterpret_cast<const char*>(sqlite3_column_text(r, 9));
        const std::string frame = f ? f : "";
        if (frame == "specular") {
          in->set_frame(proto::CELL_FRAME_SPECULAR);
        } else if (frame != "surface") {
          return Corrupt(
              path, absl::StrCat("incident ", sphere.incident_size() - 1, ": frame '", frame, "'"));
        }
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
      if (!DecodeColumn(r, 4, version, rec->mutable_ratio()) ||
          !DecodeColumn(r, 5, version, rec->mutable_variance()) ||
          size_t(rec->ratio_size()) != bins) {
        return Corrupt(
            path, absl::StrCat("record of cell ", rec->key(), ": ratio is not ", bins, " numbers"));
      }
    }
    if (rc != SQLITE_DONE) return Corrupt(path, SqliteError(sql));
  }
  if (absl::Status st = ReadMueller(sql, path, bins, &sphere); !st.ok()) return st;
  return out;
}

absl::StatusOr<DatabaseInfo> InspectBrdfDatabase(const std::string& path) {
  DatabaseInfo info;
  absl::StatusOr<DbPtr> opened = OpenForReading(path, &info.format_version);
  if (!opened.ok()) return opened.status();
  sqlite3* sql = opened->get();
  std::error_code ec;
  info.file_bytes = std::filesystem::file_size(path, ec);
  // Rows of (level or flag, count) into a vector indexed by the first column.
  auto histogram = [&](const char* q, std::vector<uint64_t>* out) -> absl::Status {
    auto s = Prepare(sql, q, "count");
    if (!s.ok()) return Corrupt(path, std::string(s.status().message()));
    int rc;
    while ((rc = sqlite3_step(s->get())) == SQLITE_ROW) {
      const int64_t k = sqlite3_column_int64(s->get(), 0);
      if (k < 0 || k > kMaxLevel) return Corrupt(path, "level out of range");
      if (out->size() <= size_t(k)) out->resize(k + 1, 0);
      (*out)[k] = uint64_t(sqlite3_column_int64(s->get(), 1));
    }
    if (rc != SQLITE_DONE) return Corrupt(path, SqliteError(sql));
    return absl::OkStatus();
  };
  std::vector<uint64_t> by_flag;
  absl::Status st = histogram(
      "SELECT transmitted != 0, COUNT(*) FROM records GROUP BY transmitted != 0", &by_flag);
  if (!st.ok()) return st;
  by_flag.resize(2, 0);
  info.reflected_records = by_flag[0];
  info.transmitted_records = by_flag[1];
  info.records = by_flag[0] + by_flag[1];
  st = histogram(info.format_version >= 2
                     ? "SELECT level, COUNT(*) FROM cells GROUP BY level ORDER BY level"
                     : "SELECT level, COUNT(DISTINCT cell_key) FROM records GROUP BY level",
                 &info.cells_per_level);
  if (!st.ok()) return st;
  for (uint64_t n : info.cells_per_level) info.cells += n;
  st = histogram("SELECT level, COUNT(*) FROM records GROUP BY level ORDER BY level",
                 &info.records_per_level);
  if (!st.ok()) return st;
  info.frame = "surface";
  if (info.format_version >= 2) {
    std::vector<uint64_t> frames;
    st = histogram("SELECT frame = 'specular', COUNT(*) FROM incident GROUP BY 1", &frames);
    if (!st.ok()) return st;
    frames.resize(2, 0);
    info.frame = frames[0] && frames[1] ? "mixed" : frames[1] ? "specular" : "surface";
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
