// `gonio run --polarimetric` and `gonio eval --mueller --json` (issue 32): the thin film of Figure
// 9 at 45 degrees, through the real binary and its database. `mueller` is [bins][4][4] in 1/sr,
// its element 00 equal to `gonio eval`'s value, the symmetries of a film's matrix (a diattenuator
// and a retarder, r_s conj(r_p) per bin) read back from the file's mueller table; a plain run's
// database has no mueller table and eval --mueller refuses it, naming why.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_process.h"

namespace gonio {
namespace {

using testing::Gonio;
using testing::ParseJson;

TEST(MuellerCliTest, EvalMuellerPrintsBinsByFourByFour) {
  testing::TempDir dir;
  const std::string db = dir.File("film.db");
  testing::CommandResult r = Gonio({"run", "thin-film-310.5", "--theta", "45", "--rays", "16",
                                    "--wavelengths", "5", "--polarimetric", "-o", db, "--quiet"},
                                   dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"eval", db, "--in", "45,0", "--out", "45,180", "--mueller", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = ParseJson(r.out);
  const testing::Json& m = j["mueller"];
  ASSERT_EQ(m.array.size(), 5u);
  testing::CommandResult e =
      Gonio({"eval", db, "--in", "45,0", "--out", "45,180", "--json"}, dir.path());
  ASSERT_EQ(e.exit_code, 0) << e.Describe();
  const std::vector<double> value = ParseJson(e.out)["value"].Numbers();
  double max_m23 = 0;
  for (size_t b = 0; b < 5; ++b) {
    ASSERT_EQ(m.array[b].array.size(), 4u);
    std::vector<std::vector<double>> rows;
    for (const testing::Json& row : m.array[b].array) rows.push_back(row.Numbers());
    for (const auto& row : rows) ASSERT_EQ(row.size(), 4u);
    EXPECT_DOUBLE_EQ(rows[0][0], value[b]) << b;
    // The matrix of a diattenuator and retarder: m00 = m11, m22 = m33, m23 = -m32, m01 = m10;
    // m01^2 + m22^2 + m23^2 would be m00^2 for a single Jones matrix, and the bin's average over
    // wavenumber of the film's matrices (80 nm bins here) depolarizes a little: at most m00^2,
    // and within 1% of it (0.4% in the bluest bin).
    const double m00 = rows[0][0];
    EXPECT_NEAR(rows[1][1], m00, 1e-9 * m00);
    EXPECT_NEAR(rows[2][2], rows[3][3], 1e-9 * m00);
    EXPECT_NEAR(rows[2][3], -rows[3][2], 1e-9 * m00);
    EXPECT_NEAR(rows[0][1], rows[1][0], 1e-9 * m00);
    const double norm = rows[0][1] * rows[0][1] + rows[2][2] * rows[2][2] + rows[2][3] * rows[2][3];
    EXPECT_LE(norm, m00 * m00 * (1 + 1e-12)) << b;
    EXPECT_GE(norm, 0.99 * m00 * m00) << b;
    max_m23 = std::max(max_m23, std::abs(rows[2][3] / m00));
  }
  std::printf("thin film 45 deg through the CLI: max |m23| %.3f over 5 bins\n", max_m23);
  EXPECT_GT(max_m23, 0.05);  // the film's retardance is in the file

  // A plain database: no Mueller matrices, and eval --mueller says so.
  const std::string plain = dir.File("plain.db");
  r = Gonio({"run", "thin-film-310.5", "--theta", "45", "--rays", "16", "--wavelengths", "5", "-o",
             plain, "--quiet"},
            dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"eval", plain, "--in", "45,0", "--out", "45,180", "--mueller", "--json"}, dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--polarimetric"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace gonio
