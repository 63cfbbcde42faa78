// Fuzz target (d): opening and querying a BRDF database file (storage/database.h, query.h), as
// `gonio info/albedo/eval/render` and the coordinator's BrdfService do with a downloaded or
// stored file. The input's bytes are written to a temporary file, which is read
// (ReadBrdfDatabase), inspected (InspectBrdfDatabase) and hashed; a database that reads is then
// indexed (BrdfQuery::Create) and asked a few questions (Evaluate, Pdf, Sample, AlbedoAt, and the
// sphere-level ComputeAlbedo / EvaluateBrdf). Properties beyond "no crash, leak or sanitizer
// report": a refusal is one of the documented codes and names the path; a query that answers
// gives one value per bin.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/vec3.h"

namespace {

bool Documented(const absl::Status& s) {
  switch (s.code()) {
    case absl::StatusCode::kInvalidArgument:     // not a gonio database
    case absl::StatusCode::kDataLoss:            // damaged
    case absl::StatusCode::kFailedPrecondition:  // newer format
    case absl::StatusCode::kNotFound:
      return true;
    default:
      return false;
  }
}

void Query(const gonio::storage::BrdfDatabase& db) {
  using namespace gonio;
  const proto::BrdfSphere& sphere = db.sphere;
  const size_t bins = size_t(sphere.wavelength_nm_size());
  if (sphere.incident_size() > 0) {
    const proto::Direction& d = sphere.incident(0).incident();
    absl::StatusOr<storage::Albedo> a = storage::ComputeAlbedo(sphere, d.theta_deg(), d.phi_deg());
    if (a.ok()) GONIO_FUZZ_CHECK(a->reflectance.size() == bins, "albedo bins");
    proto::Direction out;
    out.set_theta_deg(d.theta_deg());
    out.set_phi_deg(d.phi_deg() + 180);
    absl::StatusOr<std::vector<double>> f = storage::EvaluateBrdf(sphere, d, out);
    if (f.ok()) GONIO_FUZZ_CHECK(f->size() == bins, "EvaluateBrdf bins");
  }
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q = storage::BrdfQuery::Create(sphere);
  if (!q.ok()) return;
  const storage::BrdfQuery& query = **q;
  GONIO_FUZZ_CHECK(size_t(query.bins()) == bins, "query bins");
  std::vector<double> value(bins);
  const double lo = query.min_theta_deg(), hi = query.max_theta_deg();
  for (double t : {lo, 0.5 * (lo + hi), hi, 89.9}) {
    proto::Direction in;
    in.set_theta_deg(t);
    in.set_phi_deg(17.0);
    const Vec3 ins = DirectionFromAngles(t, 17.0);
    for (const Vec3& out : {DirectionFromAngles(t, 197.0), DirectionFromAngles(30, 0),
                            DirectionFromAngles(150, 40), Vec3{0, 0, 1}}) {
      query.Evaluate(in, out, value.data()).IgnoreError();
      query.Pdf(in, out).IgnoreError();
    }
    query.Sample(in, 0.25, 0.5, 0.75).IgnoreError();
    query.Sample(ins, 0.999, 0.001, 0.5).IgnoreError();
    absl::StatusOr<storage::Albedo> a = query.AlbedoAt(in);
    if (a.ok()) GONIO_FUZZ_CHECK(a->transmittance.size() == bins, "AlbedoAt bins");
    query.ClampIncident(ins);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace gonio;
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("gonio-fuzz-db-" + std::to_string(::getpid()) + ".db"))
                               .string();
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  }
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  absl::StatusOr<storage::DatabaseInfo> info = storage::InspectBrdfDatabase(path);
  absl::StatusOr<std::string> sha = storage::FileSha256(path);
  GONIO_FUZZ_CHECK(sha.ok() && sha->size() == 64, sha.status().ToString());
  for (const absl::Status& s : {db.status(), info.status()}) {
    GONIO_FUZZ_CHECK(s.ok() || Documented(s), s.ToString());
    GONIO_FUZZ_CHECK(s.ok() || s.message().find(path) != std::string_view::npos,
                     "the error must name the file: " + s.ToString());
  }
  if (info.ok()) GONIO_FUZZ_CHECK(info->file_bytes == size, "file_bytes");
  if (db.ok()) Query(*db);
  std::remove(path.c_str());
  // A database whose header says WAL leaves these beside it.
  std::remove((path + "-wal").c_str());
  std::remove((path + "-shm").c_str());
  std::remove((path + "-journal").c_str());
  return 0;
}
