// `gonio export`'s writers (issue 11): a BRDF database as a file other tools open. Every value is
// read through storage::BrdfQuery (Evaluate / AlbedoAt, what `gonio eval` and `gonio albedo`
// use), so an exported file agrees with the CLI. Tested without the CLI in tests/export.
//
//   absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase("paint.db");
//   auto q = storage::BrdfQuery::Create(db->sphere);
//   absl::Status s = exports::Export(*db, **q, exports::Format::kRgl, {}, "paint.bsdf");
#ifndef GONIO_CLIENT_EXPORT_EXPORT_H_
#define GONIO_CLIENT_EXPORT_EXPORT_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"

namespace gonio::exports {

// kRglRgb: the RGL .bsdf with linear sRGB (`rgb`) in place of the spectrum, for Mitsuba 3's RGB
// variants (which refuse a file holding `wavelengths`, as its spectral variants refuse one
// without): `--format rgl-rgb`.
// kPbsdf: Mitsuba 3's `measured_polarized` tensor file (Mueller pBRDF per Rusinkiewicz angle and
// five wavelengths) from a polarimetric database: `--format pbsdf`.
enum class Format { kRgl, kMerl, kKlems, kCsv, kRglRgb, kPbsdf };
// Which scattering to write: kDefault is each format's own (reflection for RGL and MERL, both
// for Klems and CSV).
enum class Side { kDefault, kReflection, kTransmission, kBoth };

// "rgl", "merl", "klems", "csv", "rgl-rgb", "pbsdf": INVALID_ARGUMENT naming the known formats
// otherwise.
absl::StatusOr<Format> ParseFormat(std::string_view name);
// "reflection", "transmission", "both".
absl::StatusOr<Side> ParseSide(std::string_view name);
std::string FormatName(Format f);

// One paragraph: what the format keeps and what it loses (for --help and the README).
std::string FormatSummary(Format f);

// The fewest distinct sampled incident thetas a format can be written from: 2 for RGL, MERL and
// Klems (their readers interpolate over incident angle), 1 for CSV.
int MinIncidentThetas(Format f);

struct Options {
  Side side = Side::kDefault;
  // RGL: resolution of the NDF/sigma grid and of the VNDF / spectra square (each side).
  int rgl_ndf_resolution = 64;
  int rgl_warp_resolution = 96;
  // RGL: the largest step between the file's theta_i slices (degrees); slices between the
  // sampled thetas are evaluated through the query's interpolation.
  double rgl_theta_step_deg = 2.5;
  // RGL: write `rgb` (linear sRGB under D65, a flat spectrum giving r = g = b) instead of
  // `spectra` and `wavelengths` -- what Format::kRglRgb sets.
  bool rgl_rgb = false;
  // Klems: outgoing directions drawn (BrdfQuery::Sample) per incident patch for the patch
  // averages; the hemispherical sums are exact means of these, each patch's value is noisy as
  // 1 / sqrt(the draws that land in it).
  int klems_samples = 16384;
  // pbsdf: grid sizes over theta_h ((k / (n - 1))^2 90 degrees), theta_d (equal steps over
  // 0..90 degrees) and phi_d (equal steps over -180..180 degrees).
  int pbsdf_theta_h = 46;
  int pbsdf_theta_d = 46;
  int pbsdf_phi_d = 37;
};

// Checks the request against the database (format's minimum incident thetas, the side the format
// can hold, that the database has that side at all) and writes `path`. INVALID_ARGUMENT naming
// the problem for a request the format cannot hold; the writers' I/O errors otherwise.
absl::Status Export(const storage::BrdfDatabase& db, const storage::BrdfQuery& query, Format f,
                    const Options& options, const std::string& path);

// The writers, without Export's checks (they assume them).
absl::Status WriteRgl(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                      const Options& options, const std::string& path);
absl::Status WriteMerl(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                       const std::string& path);
absl::Status WriteKlems(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                        bool reflection, bool transmission, const Options& options,
                        const std::string& path);
// The file's five wavelengths (nm, integers): equal steps over the bins' centres (the bins'
// values there by linear interpolation).
std::vector<double> PbsdfWavelengths(const storage::BrdfQuery& query);
absl::Status WritePbsdf(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                        const Options& options, const std::string& path);
absl::Status WriteCsv(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                      bool reflection, bool transmission, const std::string& path);

}  // namespace gonio::exports

#endif  // GONIO_CLIENT_EXPORT_EXPORT_H_
