// Physics through the real CLI (issue 7, "Lambertian everywhere"): `gonio eval` of an ideal
// Lambertian reflector of reflectance 0.6 sampled at theta 0, 30, 60 with 10^5 rays, and of a
// diffuse transmitter (synthetic exits written through BuildCaptureRecords, MergeCaptureTrees
// and WriteBrdfDatabase), at theta_i 5, 15, 45, 55 -- between the samples -- on a grid of
// theta_o up to 89 degrees and all phi_o: rho / pi (T / pi) within 3% at every point, as issue
// 7 states it. The subdivision tests a uniform BRDF (capture_tree.h), so a Lambertian's cells stay
// large and each record holds thousands of exits: the largest relative Monte Carlo error of a
// record read is printed (1.7% for the reflector at 10^5 rays; the transmitter, whose cells the
// horizon cuts smaller, is captured with 10^6 rays to bring its records near 1%).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "cli_process.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/database.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio {
namespace {

constexpr double kRho = 0.6, kTransmittance = 0.5;
const std::vector<double> kSampled = {0, 30, 60};

// The largest relative standard error (sqrt(variance) / ratio, bin 0) of the records that the
// bracketing samples of (theta_i, 0) read `out` from: the query's Tr or Tt takes `out` into
// each sample's capture frame.
double RecordError(const proto::BrdfSphere& s, double theta_i, const Vec3& out) {
  const bool t = out.z < 0;
  double worst = 0;
  for (const proto::IncidentSample& in : s.incident()) {
    const double tk = in.incident().theta_deg();
    if (std::abs(tk - theta_i) >= 30) continue;  // not bracketing
    const storage::Rotation q =
        t ? storage::TransmissionTransform(theta_i, 0, s.ambient_index(), s.backing_index())
          : storage::ReflectionTransform(theta_i, 0);
    const Vec3 v = storage::ToCaptureFrame(q, out);
    for (const proto::CellRecord& r : in.records()) {
      if (r.transmitted() != t || !storage::CellContains(r.key(), v) || !(r.ratio(0) > 0)) {
        continue;
      }
      worst = std::max(worst, std::sqrt(r.variance(0)) / r.ratio(0));
    }
  }
  return worst;
}

struct Sweep {
  int points = 0, beyond = 0;
  double worst = 0, worst_sigma = 0;
};

// `gonio eval` at theta_i 5, 15, 45, 55 over theta_o {0, 15, ..., 75, 85, 89} (measured from -z
// for the BTDF) and phi_o every 45 degrees, against `want`.
void EvalSweep(const testing::TempDir& dir, const std::string& db_file,
               const proto::BrdfSphere& sphere, bool btdf, double want, Sweep* out) {
  Sweep& sweep = *out;
  for (double ti : {5.0, 15.0, 45.0, 55.0}) {
    for (double to : {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0}) {
      for (double po = 0; po < 360; po += 45) {
        if (to == 0 && po > 0) continue;
        const double theta_o = btdf ? 180 - to : to;
        const testing::CommandResult r =
            testing::Gonio({"eval", db_file, "--in", absl::StrCat(ti, ",0"), "--out",
                            absl::StrCat(theta_o, ",", po), "--json"},
                           dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.Describe();
        const std::vector<double> f = testing::ParseJson(r.out)["value"].Numbers();
        ASSERT_FALSE(f.empty());
        const double sigma = RecordError(sphere, ti, DirectionFromAngles(theta_o, po));
        const double tol = 0.03;
        const double rel = f[0] / want - 1;
        ++sweep.points;
        if (std::abs(rel) > 0.03) {
          ++sweep.beyond;
          std::printf("  in (%g, 0) out (%g, %g): %.4f rel %+.3f (record error %.3f)\n", ti,
                      theta_o, po, f[0], rel, sigma);
        }
        sweep.worst = std::max(sweep.worst, std::abs(rel));
        sweep.worst_sigma = std::max(sweep.worst_sigma, sigma);
        EXPECT_NEAR(f[0], want, tol * want)
            << "in (" << ti << ", 0) out (" << theta_o << ", " << po << "), sigma " << sigma;
      }
    }
  }
}

TEST(QueryCli, LambertianEverywhere) {
  testing::TempDir dir;
  {
    std::ofstream m(dir.File("lambertian.textproto"));
    m << "name: \"lambertian-0.6\"\n"
         "backing { kind: LAMBERTIAN reflectance { wavelength_nm: 550 value: 0.6 } }\n";
  }
  const testing::CommandResult run =
      testing::Gonio({"run", "lambertian.textproto", "--theta", "0,30,60", "--rays", "100000",
                      "--wavelengths", "2", "-o", "lambertian.db", "--quiet"},
                     dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(dir.File("lambertian.db"));
  ASSERT_TRUE(db.ok()) << db.status();
  Sweep s;
  EvalSweep(dir, "lambertian.db", db->sphere, false, kRho / kPi, &s);
  std::printf(
      "Lambertian: %d points, largest |f pi / rho - 1| = %.4f (%d beyond 3%%), largest "
      "record error %.4f\n",
      s.points, s.worst, s.beyond, s.worst_sigma);
  const testing::CommandResult grazing = testing::Gonio(
      {"eval", "lambertian.db", "--in", "15,0", "--out", "85,180", "--json"}, dir.path());
  ASSERT_EQ(grazing.exit_code, 0) << grazing.Describe();
  const double f = testing::ParseJson(grazing.out)["value"].Numbers()[0];
  std::printf("gonio eval --in 15,0 --out 85,180: %.4f /sr (rho / pi = %.4f)\n", f, kRho / kPi);
  EXPECT_NEAR(f, kRho / kPi, 0.05 * kRho / kPi);
}

// Synthetic diffuse transmitter: every incident ray leaves below with power T into a
// cosine-distributed direction, so BTDF = T / pi; captured in the specular frame of a clear
// half-space of index 1.5 (Tt tilts the cosine lobe across the capture frame's horizon).
TEST(QueryCli, DiffuseTransmitterEverywhere) {
  testing::TempDir dir;
  proto::Material m;
  m.set_name("diffuse-transmitter");
  m.mutable_backing()->set_kind(proto::Backing::TRANSPARENT);
  m.mutable_backing()->set_index(1.5);
  proto::SamplingPlan plan;
  for (double t : kSampled) plan.add_theta_deg(t);
  plan.set_rays(1000000);
  plan.set_wavelengths(1);
  plan = proto::WithDefaults(plan);
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  std::vector<proto::CaptureTree> trees;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (uint32_t k = 0; k < dirs.size(); ++k) {
    storage::ExitSamples exits;
    exits.bins = 1;
    for (uint64_t i = 0; i < plan.rays(); ++i) {
      const double r = std::sqrt(u(rng)), phi = 2 * kPi * u(rng);
      exits.Add({r * std::cos(phi), r * std::sin(phi), -std::sqrt(std::max(0.0, 1 - r * r))}, true,
                i, &kTransmittance);
    }
    proto::CaptureTree tree;
    tree.set_task_index(k);
    *tree.mutable_incident() = dirs[k];
    tree.set_rays(plan.rays());
    for (proto::CellRecord& rec :
         storage::BuildCaptureRecords(exits, plan.rays(), storage::kDefaultSubdivision,
                                      storage::CaptureFrameFor(m, dirs[k]))) {
      *tree.add_records() = std::move(rec);
    }
    trees.push_back(std::move(tree));
  }
  absl::StatusOr<proto::BrdfSphere> sphere = storage::MergeCaptureTrees(m, plan, std::move(trees));
  ASSERT_TRUE(sphere.ok()) << sphere.status();
  storage::BrdfDatabase db{m, plan, *sphere};
  ASSERT_TRUE(storage::WriteBrdfDatabase(dir.File("transmitter.db"), db).ok());
  absl::StatusOr<storage::BrdfDatabase> back =
      storage::ReadBrdfDatabase(dir.File("transmitter.db"));
  ASSERT_TRUE(back.ok()) << back.status();
  Sweep s;
  EvalSweep(dir, "transmitter.db", back->sphere, true, kTransmittance / kPi, &s);
  std::printf(
      "diffuse transmitter: %d points, largest |f pi / T - 1| = %.4f (%d beyond 3%%), "
      "largest record error %.4f\n",
      s.points, s.worst, s.beyond, s.worst_sigma);
}

}  // namespace
}  // namespace gonio
