// The BRDF database: one SQLite file per job holding the merged sphere. Schema in database.cpp.
#ifndef GONIO_STORAGE_DATABASE_H_
#define GONIO_STORAGE_DATABASE_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::storage {

inline constexpr int kDatabaseFormatVersion = 1;

struct BrdfDatabase {
  proto::Material material;
  proto::SamplingPlan plan;
  proto::BrdfSphere sphere;
};

// Writes the database to `path` (replacing it atomically: written beside it, then renamed).
// The bytes depend only on the contents.
absl::Status WriteBrdfDatabase(const std::string& path, const BrdfDatabase& db);

// Reads a database back. A newer format version is FAILED_PRECONDITION naming both versions; a
// file that is not a gonio database is INVALID_ARGUMENT naming the path.
absl::StatusOr<BrdfDatabase> ReadBrdfDatabase(const std::string& path);

// Summary for `gonio info`.
struct DatabaseInfo {
  int format_version = 0;
  uint64_t file_bytes = 0;
  uint64_t records = 0;
  uint64_t cells = 0;  // distinct cell keys
  std::vector<uint64_t> cells_per_level;
};
absl::StatusOr<DatabaseInfo> InspectBrdfDatabase(const std::string& path);

// Lowercase hex SHA-256 of a file's bytes.
absl::StatusOr<std::string> FileSha256(const std::string& path);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_DATABASE_H_
