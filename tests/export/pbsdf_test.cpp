// `gonio export --format pbsdf` (issue 32 item 4): Mitsuba 3's measured_polarized tensor file read
// back by readers.h's PbsdfReader (written from the plugin's source, sharing no code with the
// writer) gives storage::BrdfQuery::EvaluateMueller (= gonio eval --mueller) at random pairs.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "cli_process.h"
#include "export.h"
#include "gonio/storage/database.h"
#include "gonio/storage/mueller.h"
#include "gonio/storage/query.h"
#include "readers.h"

namespace gonio {
namespace {

using testing::Gonio;
using testing::PbsdfReader;
using testing::TempDir;

struct Db {
  storage::BrdfDatabase db;
  std::shared_ptr<const storage::BrdfQuery> query;
};

Db Trace(const TempDir& dir, const std::vector<std::string>& args, const std::string& out) {
  std::vector<std::string> a = args;
  a.insert(a.end(), {"--quiet", "-o", dir.File(out)});
  const testing::CommandResult r = Gonio(a, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dir.File(out));
  EXPECT_TRUE(db.ok()) << db.status();
  auto q = storage::BrdfQuery::Create(db->sphere);
  EXPECT_TRUE(q.ok()) << q.status();
  return {*db, *q};
}

PbsdfReader::V Arr(const Vec3& v) { return {v.x, v.y, v.z}; }

// The errors of a pbsdf file against EvaluateMueller at random pairs (M00 above 1% of the peak),
// per pair and wavelength relative to the query's M00: the largest over the 16 elements, each
// element's, and M00's own; the mean |M01| / M00 (how polarizing the sample is).
struct PairErrors {
  std::vector<double> worst, element[16], m00;
  double polar = 0;
  int rejected = 0, tried = 0;
};

PairErrors CompareAtRandomPairs(const Db& d, const std::string& path) {
  PairErrors out;
  PbsdfReader r(path);
  const std::vector<double> wvls = r.wavelengths();
  EXPECT_EQ(wvls.size(), 5u);
  // Five bins: the file's wavelengths are their centres.
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(wvls[k], d.query->wavelength_nm()[k], 0.5);
  const int bins = d.query->bins();
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> mq(16 * bins);
  double top = 0;
  struct Pair {
    Vec3 in, out;
  };
  std::vector<Pair> pairs;
  for (int k = 0; k < 3000; ++k) {
    const Vec3 in = DirectionFromAngles(u(rng) * d.query->max_theta_deg(), 360 * u(rng));
    const Vec3 out = DirectionFromAngles(u(rng) * 75, 360 * u(rng));
    pairs.push_back({in, out});
    EXPECT_TRUE(d.query->Evaluate(in, out, mq.data()).ok());
    top = std::max(top, mq[0]);
  }
  for (const Pair& p : pairs) {
    EXPECT_TRUE(d.query->EvaluateMueller(storage::AnglesOf(p.in), p.out, mq.data()).ok());
    if (mq[0] < 0.01 * top) continue;
    ++out.tried;
    // The query's frames: s/p of the planes holding the normal (storage/mueller.h).
    Vec3 xi, yi, xo, yo;
    storage::StokesFrame(-p.in, Vec3(1, 0, 0), &xi, &yi);
    storage::StokesFrame(p.out, Vec3(1, 0, 0), &xo, &yo);
    for (int b = 0; b < bins; ++b) {
      double mf[16], mr[16];
      PbsdfReader::V fx_in, fx_out;
      if (!r.Eval(Arr(p.in), Arr(p.out), wvls[b], mf, &fx_in, &fx_out)) {
        ++out.rejected;
        continue;
      }
      PbsdfReader::ToFrames(mf, Arr(-p.in), fx_in, Arr(xi), Arr(p.out), fx_out, Arr(xo), mr);
      const double* q = &mq[16 * b];
      double e = 0;
      for (int i = 0; i < 16; ++i) {
        const double ei = std::abs(mr[i] - q[i]) / q[0];
        e = std::max(e, ei);
        out.element[i].push_back(ei);
      }
      out.worst.push_back(e);
      out.m00.push_back(std::abs(mr[0] / q[0] - 1));
      out.polar += std::abs(q[1]) / q[0];
    }
  }
  out.polar /= std::max<size_t>(1, out.worst.size());
  std::sort(out.worst.begin(), out.worst.end());
  std::sort(out.m00.begin(), out.m00.end());
  for (std::vector<double>& e : out.element) std::sort(e.begin(), e.end());
  return out;
}

double Pct(const std::vector<double>& v, double f) { return v[size_t(f * (v.size() - 1))]; }

// A rough dielectric (RMS 6 um over a clear matrix on black): a broad lobe with strong linear
// polarization (|M01| / M00 up to ~0.5 near Brewster), so both the frames and the grid matter.
// The "within 2%" taken per element relative to M00: each of the 16 elements within 2% at
// 90% of the (pair, wavelength); and the worst of the 16 at a pair within 2% at 90% of them on a
// grid of twice the default's phi_d (the azimuthal difference is what the grid resolves least:
// 2.6% at the default 37 phi_d, 1.7% at 73; 1.7% and 1.5% doubling theta_d or theta_h instead).
TEST(PbsdfExport, ReadsBackAsEvaluateMuellerAtRandomPairs) {
  TempDir dir;
  const Db d = Trace(dir,
                     {"run", "rough-interface-6", "--theta", "0,15,30,45,60", "--rays", "20000",
                      "--wavelengths", "5", "--polarimetric"},
                     "ri6.db");
  ASSERT_TRUE(d.query->polarimetric());
  for (int phi_d : {37, 73}) {
    exports::Options o;
    o.pbsdf_phi_d = phi_d;
    const std::string path = dir.File("ri6.pbsdf");
    absl::Status s = exports::Export(d.db, *d.query, exports::Format::kPbsdf, o, path);
    ASSERT_TRUE(s.ok()) << s;
    const PairErrors e = CompareAtRandomPairs(d, path);
    ASSERT_GT(e.worst.size(), 2000u);
    double element90 = 0;
    int element_at = 0;
    for (int i = 0; i < 16; ++i) {
      if (Pct(e.element[i], 0.9) > element90) element90 = Pct(e.element[i], 0.9), element_at = i;
    }
    std::printf(
        "pbsdf (phi_d %d) vs EvaluateMueller, %zu (pair, wavelength) with M00 > 1%% of the peak "
        "(%d of the pairs' bins rejected as NaN corners): max_ij |dM_ij| / M00 median %.3f%%, "
        "90th %.3f%%, 99th %.3f%%, max %.2f%%; per element 90th at most %.3f%% (m%d%d); M00 "
        "relative median %.3f%%, 90th %.3f%%; mean |M01| / M00 %.3f\n",
        phi_d, e.worst.size(), e.rejected, 100 * Pct(e.worst, 0.5), 100 * Pct(e.worst, 0.9),
        100 * Pct(e.worst, 0.99), 100 * e.worst.back(), 100 * element90, element_at / 4,
        element_at % 4, 100 * Pct(e.m00, 0.5), 100 * Pct(e.m00, 0.9), e.polar);
    EXPECT_GT(e.polar, 0.1) << "the sample must polarize for the frames to matter";
    EXPECT_LE(e.rejected, int(0.02 * e.tried * d.query->bins()));
    // M00 (the power BRDF) within 2% at 90% of the pairs (0.97% measured at phi_d 37).
    EXPECT_LE(Pct(e.m00, 0.5), 0.005);
    EXPECT_LE(Pct(e.m00, 0.9), 0.02);
    // Every element within 2% of M00 at 90% of the pairs (1.5% measured at phi_d 37; before
    // EvaluateMueller was continuous between cells, half the pairs were 2.9% off in some element
    // and a tenth 30%).
    for (int i = 0; i < 16; ++i) EXPECT_LE(Pct(e.element[i], 0.9), 0.02) << "m" << i / 4 << i % 4;
    EXPECT_LE(Pct(e.worst, 0.5), 0.01);  // 0.45% measured at phi_d 37
    if (phi_d == 73) {
      EXPECT_LE(Pct(e.worst, 0.9), 0.02);  // 1.7% measured
    }
  }
}

// The file's grid nodes, reached by random (l, v) built from the plugin's Rusinkiewicz definition
// (h at a random azimuth, b = normalize(n x h), t = normalize(b x h), l = cos(theta_d) h +
// sin(theta_d) (cos(phi_d) t + sin(phi_d) b), v the mirror of l about h): there the reader's
// interpolation is the node itself, so all 16 elements must be EvaluateMueller's (in our s/p
// frames, turned by the reader from the plugin's plane-of-reflection frames) to float precision.
// A writer that skipped the frames' rotation, or wrote the axes in another order, fails this.
TEST(PbsdfExport, GridNodesAreEvaluateMuellerInEveryElement) {
  TempDir dir;
  const Db d = Trace(dir,
                     {"run", "rough-interface-6", "--theta", "0,20,40,60", "--rays", "5000",
                      "--wavelengths", "5", "--polarimetric"},
                     "ri6.db");
  const std::string path = dir.File("ri6.pbsdf");
  exports::Options o;  // distinct sizes, so that a permuted index order cannot pass
  o.pbsdf_phi_d = 25;
  o.pbsdf_theta_d = 19;
  o.pbsdf_theta_h = 23;
  absl::Status s = exports::Export(d.db, *d.query, exports::Format::kPbsdf, o, path);
  ASSERT_TRUE(s.ok()) << s;
  const std::map<std::string, testing::Tensor> t = testing::ReadTensorFile(path);
  ASSERT_EQ(t.at("M").shape, (std::vector<uint64_t>{25, 19, 23, 5, 4, 4}));
  const std::vector<float>& th = t.at("theta_h").f;
  const std::vector<float>& td = t.at("theta_d").f;
  const std::vector<float>& pd = t.at("phi_d").f;
  EXPECT_NEAR(pd.front(), -kPi, 1e-6);
  EXPECT_NEAR(pd.back(), kPi, 1e-6);
  EXPECT_NEAR(th.back(), kPi / 2, 1e-6);
  PbsdfReader r(path);
  const std::vector<double> wvls = r.wavelengths();
  std::mt19937_64 rng(320);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> mq(16 * d.query->bins());
  double worst = 0, polar = 0;
  int n = 0, beside_horizon = 0, compared = 0;
  while (n < 400) {
    // phi_d = 0 and +-180 degrees left out: l and v in the plane of incidence, where
    // EvaluateMueller's m02 is zero only within its noise (mirror symmetry asks 0) and so takes
    // the side of a 1e-16 azimuth (the writer's rounding against this test's); there the two
    // differ by the mirror's sign of m02, m12, m20, m21 only.
    // theta_d = 0 and theta_h = 0 are the plugin's own degenerate frames.
    const int ip = 1 + int(u(rng) * 23), id = 1 + int(u(rng) * 18), ih = 1 + int(u(rng) * 22);
    if (ip == 12) continue;
    const double psi = 2 * kPi * u(rng);
    const Vec3 h =
        Vec3(std::sin(th[ih]) * std::cos(psi), std::sin(th[ih]) * std::sin(psi), std::cos(th[ih]));
    const Vec3 b = Normalize(Cross(Vec3(0, 0, 1), h)), tt = Normalize(Cross(b, h));
    const Vec3 l =
        h * std::cos(td[id]) + (tt * std::cos(pd[ip]) + b * std::sin(pd[ip])) * std::sin(td[id]);
    const Vec3 v = h * (2 * Dot(l, h)) - l;
    if (l.z <= 0.02 || v.z <= 0.02 || Degrees(std::acos(l.z)) > d.query->max_theta_deg()) continue;
    ASSERT_TRUE(d.query->EvaluateMueller(storage::AnglesOf(l), v, mq.data()).ok());
    Vec3 xi, yi, xo, yo;
    storage::StokesFrame(-l, Vec3(1, 0, 0), &xi, &yi);
    storage::StokesFrame(v, Vec3(1, 0, 0), &xo, &yo);
    for (int k = 0; k < 5; ++k) {
      double mf[16], mr[16];
      PbsdfReader::V fx_in, fx_out;
      // A node beside the horizon's NaN cells: the plugin's interpolation gives zero there too.
      if (!r.Eval(Arr(l), Arr(v), wvls[k], mf, &fx_in, &fx_out)) {
        ++beside_horizon;
        continue;
      }
      PbsdfReader::ToFrames(mf, Arr(-l), fx_in, Arr(xi), Arr(v), fx_out, Arr(xo), mr);
      const double* q = &mq[16 * k];
      if (q[0] <= 0) continue;
      double ee = 0;
      for (int e = 0; e < 16; ++e) ee = std::max(ee, std::abs(mr[e] - q[e]) / q[0]);
      worst = std::max(worst, ee);
      polar += std::hypot(q[1], q[2]) / q[0];
      ++compared;
    }
    ++n;
  }
  polar /= compared;
  std::printf(
      "pbsdf at %d random grid nodes x 5 wavelengths (%d compared, %d beside the "
      "horizon's NaN cells): max_ij |dM_ij| / M00 = %.2e; mean linear diattenuation "
      "|(m01, m02)| / m00 %.3f\n",
      n, compared, beside_horizon, worst, polar);
  EXPECT_GT(compared, 1500);
  EXPECT_GT(polar, 0.1);
  EXPECT_LT(worst, 2e-5);  // float storage: 5.6e-6 measured
}

TEST(PbsdfExport, RefusesAPlainDatabaseNamingPolarimetric) {
  TempDir dir;
  const Db d = Trace(
      dir, {"run", "rough-interface-6", "--theta", "0,40", "--rays", "500", "--wavelengths", "5"},
      "plain.db");
  ASSERT_FALSE(d.query->polarimetric());
  absl::Status s =
      exports::Export(d.db, *d.query, exports::Format::kPbsdf, {}, dir.File("plain.pbsdf"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_NE(s.message().find("--polarimetric"), std::string::npos) << s;
  EXPECT_FALSE(std::filesystem::exists(dir.File("plain.pbsdf")));
  // Through the binary: the same message, exit code non-zero.
  const testing::CommandResult r =
      Gonio({"export", dir.File("plain.db"), "--format", "pbsdf", "-o", dir.File("plain2.pbsdf")},
            dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.Describe().find("--polarimetric"), std::string::npos) << r.Describe();
}

}  // namespace
}  // namespace gonio
