// Databases for the instrument tests, traced by the real `gonio run` into a temporary directory.
#ifndef GONIO_TESTS_INSTRUMENTS_TRACED_H_
#define GONIO_TESTS_INSTRUMENTS_TRACED_H_

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "cli_process.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"

namespace gonio::testing {

// `gonio run MATERIAL --theta THETAS --rays RAYS -o NAME.db` in `dir` (MATERIAL a preset or a file
// there), then its query; a failed run or read fails the test and returns null.
inline std::shared_ptr<const storage::BrdfQuery> Traced(const TempDir& dir,
                                                        const std::string& material,
                                                        const std::string& thetas,
                                                        const std::string& rays) {
  const std::string base = material.substr(material.rfind('/') + 1);
  const std::string out = base.substr(0, base.find(".textproto")) + ".db";
  const CommandResult run =
      Gonio({"run", material, "--theta", thetas, "--rays", rays, "--quiet", "-o", out}, dir.path());
  EXPECT_EQ(run.exit_code, 0) << run.Describe();
  if (run.exit_code != 0) return nullptr;
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dir.File(out));
  EXPECT_TRUE(db.ok()) << db.status();
  if (!db.ok()) return nullptr;
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : nullptr;
}

// A smooth black half-space of index n in air: the interface reflects by Fresnel, the backing
// absorbs everything transmitted.
inline std::string BlackHalfSpace(const TempDir& dir, const std::string& name, double n) {
  return dir.Write(name + ".textproto",
                   "name: \"" + name + "\"\nambient_index: 1.0\nbacking { kind: BLACK index: " +
                       std::to_string(n) + " }\n");
}

// An ideal Lambertian backing of reflectance `rho` at every wavelength, in air.
inline std::string Lambertian(const TempDir& dir, const std::string& name, double rho) {
  const std::string r = std::to_string(rho);
  return dir.Write(name + ".textproto",
                   "name: \"" + name +
                       "\"\nbacking { kind: LAMBERTIAN index: 1.0 reflectance { wavelength_nm: 380 "
                       "wavelength_nm: 780 value: " +
                       r + " value: " + r + " } }\n");
}

// Fresnel reflectance of natural light from air onto a clear half-space, written out here (Born
// and Wolf 1.5.2) so the tests do not lean on the code under test's worker::Fresnel.
inline double FresnelR(double n, double theta_deg) {
  const double ci = std::cos(theta_deg * M_PI / 180), si = std::sin(theta_deg * M_PI / 180);
  const double ct = std::sqrt(1 - si * si / (n * n));
  const double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
  return 0.5 * (rs * rs + rp * rp);
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_INSTRUMENTS_TRACED_H_
