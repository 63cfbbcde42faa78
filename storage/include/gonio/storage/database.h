// The BRDF database: one SQLite file per job holding the merged sphere. The schema, readable from
// a plain sqlite3 shell (spectra are JSON arrays; views unnest them), is documented at the top of
// database.cpp.
#ifndef GONIO_STORAGE_DATABASE_H_
#define GONIO_STORAGE_DATABASE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::storage {

// 2: spectra as JSON text, records in the specular frame of Tr/Tt (incident.frame), a cells
// table, Tt's indices in meta. 1 (read, never written): float64 BLOBs, surface frame.
inline constexpr int kDatabaseFormatVersion = 2;

struct BrdfDatabase {
  proto::Material material;
  proto::SamplingPlan plan;
  proto::BrdfSphere sphere;
};

// Writes the database to `path` (replacing it atomically: written beside it, then renamed).
// The bytes depend only on the contents. Tt's indices come from the material; a sphere that
// states other ones is INVALID_ARGUMENT, as are non-finite values.
absl::Status WriteBrdfDatabase(const std::string& path, const BrdfDatabase& db);

// Reads a database back (format 1 or 2), the sphere's Tt indices filled. A newer format version
// is FAILED_PRECONDITION naming both versions; a file that is not a gonio database is
// INVALID_ARGUMENT naming the path; a damaged one DATA_LOSS.
absl::StatusOr<BrdfDatabase> ReadBrdfDatabase(const std::string& path);

// Summary for `gonio info`.
struct DatabaseInfo {
  int format_version = 0;
  uint64_t file_bytes = 0;
  uint64_t records = 0;
  uint64_t reflected_records = 0, transmitted_records = 0;
  uint64_t cells = 0;  // distinct cell keys: the nodes of the merged sphere holding records
  std::vector<uint64_t> cells_per_level;
  std::vector<uint64_t> records_per_level;
  std::string frame;  // "specular", "surface" or "mixed": the frames of the incident samples
};
absl::StatusOr<DatabaseInfo> InspectBrdfDatabase(const std::string& path);

// Lowercase hex SHA-256 of a file's bytes.
absl::StatusOr<std::string> FileSha256(const std::string& path);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_DATABASE_H_
