// The capture sphere on real traced jobs (paper section 3): Tr/Tt collapse a glass pane onto the
// pole, interpolation over incident angle reproduces the pane's Fresnel reflectance, records
// conserve the traced energy, and Monte Carlo noise does not deepen the tree.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <string>

#include "fresnel.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/database.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "traced.h"

namespace gonio {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  return (fs::path(::testing::TempDir()) / (name + "_" + std::to_string(::getpid()) + ".db"))
      .string();
}

std::vector<double> Thetas(double lo, double hi, double step) {
  std::vector<double> t;
  for (double x = lo; x <= hi + 1e-9; x += step) t.push_back(x);
  return t;
}

// Paper 3.3: "for light incident on a smooth pane of glass in air, all reflected and transmitted
// rays are captured by the same small bucket". With theta_i = 0, 10, ..., 80, every record of
// every angle, reflected or transmitted, sits in one of the (at most four) cells that have the
// pole as a vertex, and the whole database stays small.
TEST(GlassPane, EveryAngleLandsInAtMostFourCellsAtThePole) {
  const proto::Material m = testing::Preset("glass-pane");
  const proto::SamplingPlan plan = testing::MakePlan(Thetas(0, 80, 10), 10000, 20);
  const storage::BrdfDatabase db = testing::TraceJob(m, plan);
  ASSERT_EQ(db.sphere.incident_size(), 9);
  std::set<storage::CellKey> keys;
  int records = 0;
  for (const proto::IncidentSample& in : db.sphere.incident()) {
    EXPECT_EQ(in.frame(), proto::CELL_FRAME_SPECULAR);
    for (const proto::CellRecord& r : in.records()) {
      ++records;
      keys.insert(r.key());
      const storage::Triangle t = storage::CellTriangle(r.key());
      const Vec3 pole(0, 0, 1);
      EXPECT_TRUE(t.a == pole || t.b == pole || t.c == pole)
          << "theta " << in.incident().theta_deg() << ": record in cell " << r.key() << " (level "
          << storage::KeyLevel(r.key()) << ") away from the pole";
    }
  }
  EXPECT_LE(keys.size(), 4u);
  const std::string path = TempPath("glass_pane");
  ASSERT_TRUE(storage::WriteBrdfDatabase(path, db).ok());
  const uint64_t bytes = fs::file_size(path);
  EXPECT_LT(bytes, 100u * 1024);
  int level = 0;
  for (storage::CellKey k : keys) level = std::max(level, storage::KeyLevel(k));
  std::printf(
      "glass pane, theta 0..80 step 10: %d records in %zu cells (level %d) at the pole, "
      "database %llu bytes\n",
      records, keys.size(), level, static_cast<unsigned long long>(bytes));
  fs::remove(path);
}

// The pane's reflectance read off the sphere: at the sampled angles the slab's within 1e-3 (as in
// the tracer's own pane test: the 3 mm pane's fringes averaged over a 20 nm bin leave a small
// sinc(pi dP dsigma) fraction of the cross terms), and interpolated bilinearly at 35 degrees within
// 0.005 of the incoherent two-face slab reflectance there (s and p averaged) -- what the pane
// actually reflects.
TEST(GlassPane, InterpolatedReflectanceMatchesFresnelBetweenSamples) {
  const proto::Material m = testing::Preset("glass-pane");
  const double n = m.layers(0).index();
  const proto::SamplingPlan plan = testing::MakePlan(Thetas(0, 80, 10), 2000, 20);
  const storage::BrdfDatabase db = testing::TraceJob(m, plan);
  for (double theta : Thetas(0, 80, 10)) {
    absl::StatusOr<storage::Albedo> a = storage::ComputeAlbedo(db.sphere, theta, 0);
    ASSERT_TRUE(a.ok()) << a.status();
    for (int b = 0; b < 20; ++b) {
      EXPECT_NEAR(a->reflectance[b], testing::SlabReflectance(n, theta), 1e-3) << theta;
      EXPECT_NEAR(a->transmittance[b], testing::SlabTransmittance(n, theta), 1e-3) << theta;
    }
  }
  double worst = 0;
  for (double theta : {35.0, 5.0, 45.0, 62.5, 77.0}) {
    absl::StatusOr<storage::Albedo> a = storage::ComputeAlbedo(db.sphere, theta, 123.0);
    ASSERT_TRUE(a.ok()) << a.status();
    const double fresnel = testing::SlabReflectance(n, theta);
    const double fresnel_t = testing::SlabTransmittance(n, theta);
    // Issue 10 item 3: at every angle, within 1.5 times the error of a correct bilinear scheme
    // (3.4), measured here: the two bracketing samples' albedos (exact at sampled directions,
    // checked above) weighted linearly in theta. A neighbouring sample instead of the
    // interpolation is off by the slab reflectance's change over 5 degrees (at 35: 0.0024 and
    // 0.0041 against 0.0009).
    const double lo = 10.0 * std::floor(theta / 10.0), w = (theta - lo) / 10.0;
    absl::StatusOr<storage::Albedo> a0 = storage::ComputeAlbedo(db.sphere, lo, 0);
    absl::StatusOr<storage::Albedo> a1 = storage::ComputeAlbedo(db.sphere, lo + 10.0, 0);
    ASSERT_TRUE(a0.ok() && a1.ok());
    double bilinear_r = 0, bilinear_t = 0, err_r = 0, err_t = 0;
    for (int b = 0; b < 20; ++b) {
      const double r = (1 - w) * a0->reflectance[b] + w * a1->reflectance[b];
      const double t = (1 - w) * a0->transmittance[b] + w * a1->transmittance[b];
      bilinear_r = std::max(bilinear_r, std::abs(r - fresnel));
      bilinear_t = std::max(bilinear_t, std::abs(t - fresnel_t));
      err_r = std::max(err_r, std::abs(a->reflectance[b] - fresnel));
      err_t = std::max(err_t, std::abs(a->transmittance[b] - fresnel_t));
    }
    for (int b = 0; b < 20; ++b) {
      EXPECT_NEAR(a->reflectance[b], fresnel, 1.5 * bilinear_r) << theta << " bin " << b;
      EXPECT_NEAR(a->transmittance[b], fresnel_t, 1.5 * bilinear_t) << theta << " bin " << b;
    }
    std::printf(
        "theta %5.1f: R interpolated %.5f, slab Fresnel %.5f (diff %+.5f); T %.5f vs "
        "%.5f; max |R - slab| %.5f (bilinear of the samples %.5f), |T - slab| %.5f (%.5f)\n",
        theta, a->reflectance[7], fresnel, a->reflectance[7] - fresnel, a->transmittance[7],
        fresnel_t, err_r, bilinear_r, err_t, bilinear_t);
    if (theta == 35.0) {
      for (int b = 0; b < 20; ++b) {
        EXPECT_NEAR(a->reflectance[b], fresnel, 0.005) << b;
        EXPECT_NEAR(a->transmittance[b], fresnel_t, 0.005) << b;
        worst = std::max(worst, std::abs(a->reflectance[b] - fresnel));
      }
    }
  }
  std::printf("at 35 degrees: max |R - slab Fresnel| = %.5f (tolerance 0.005)\n", worst);

  // The BRDF and BTDF at 35 degrees are the interpolated pole records over the projected solid
  // angle of the pole cell, taken back to the mirror (or straight-through) direction.
  proto::Direction in;
  in.set_theta_deg(35);
  absl::StatusOr<std::vector<double>> f =
      storage::EvaluateBrdf(db.sphere, in, DirectionFromAngles(35, 180));
  ASSERT_TRUE(f.ok()) << f.status();
  absl::StatusOr<std::vector<double>> t =
      storage::EvaluateBrdf(db.sphere, in, DirectionFromAngles(180 - 35, 180));
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_GT((*f)[0], 1e3);  // a delta, spread over a level-10 cell
  EXPECT_GT((*t)[0], (*f)[0]);
  absl::StatusOr<std::vector<double>> off =
      storage::EvaluateBrdf(db.sphere, in, DirectionFromAngles(30, 180));
  EXPECT_EQ((*off)[0], 0.0);
  std::printf(
      "35 degrees: BRDF at the mirror direction %.4g 1/sr, BTDF straight through %.4g "
      "1/sr, 5 degrees off the mirror %g\n",
      (*f)[0], (*t)[0], (*off)[0]);

  // Issue 10 item 3: the delta's height. The pane's record at each sampled angle is alone in its
  // pole cell, so its BRDF there is the record's ratio over the cell's projected solid angle in
  // the sample's own frame (eq. 9), flat over the cell: f at the mirror direction (and the BTDF
  // straight through) times that projected solid angle is the slab's reflectance (and
  // transmittance). A reconstruction from neighbours (a tent whose vertex values depend only on
  // the vertices' valence) puts tens of percent more or less at the cell's vertex.
  const auto own_projected = [&](const proto::IncidentSample& s, bool transmitted) {
    const double th = s.incident().theta_deg(), ph = s.incident().phi_deg();
    const storage::Rotation own =
        transmitted ? storage::TransmissionTransform(th, ph, db.sphere.ambient_index(),
                                                     db.sphere.backing_index())
                    : storage::ReflectionTransform(th, ph);
    double p = 0;
    for (const proto::CellRecord& r : s.records()) {
      if (r.transmitted() != transmitted) continue;
      const storage::Triangle c = storage::CellTriangle(r.key());
      p = storage::PolygonProjectedSolidAngle(storage::ClipToHemisphere(
          storage::Triangle{own.ApplyInverse(c.a), own.ApplyInverse(c.b), own.ApplyInverse(c.c)},
          !transmitted));
    }
    return p;
  };
  double delta_r = 0, delta_t = 0;
  // At 35: the mean of the reflectances R(30) and R(40) the samples' deltas hold, per bin (a
  // delta is mixed linearly in what it reflects, storage/query.cpp).
  std::vector<double> between_r(20, 0.0), between_t(20, 0.0);
  for (const proto::IncidentSample& s : db.sphere.incident()) {
    const double th = s.incident().theta_deg();
    absl::StatusOr<std::vector<double>> fr =
        storage::EvaluateBrdf(db.sphere, s.incident(), DirectionFromAngles(th, 180));
    absl::StatusOr<std::vector<double>> ft =
        storage::EvaluateBrdf(db.sphere, s.incident(), DirectionFromAngles(180 - th, 180));
    ASSERT_TRUE(fr.ok() && ft.ok());
    const double pr = own_projected(s, false), pt = own_projected(s, true);
    ASSERT_GT(pr, 0);
    ASSERT_GT(pt, 0);
    for (int b = 0; b < 20; ++b) {
      delta_r = std::max(delta_r, std::abs((*fr)[b] * pr - testing::SlabReflectance(n, th)));
      delta_t = std::max(delta_t, std::abs((*ft)[b] * pt - testing::SlabTransmittance(n, th)));
      // 3.1e-4 seen (at 60-80 degrees: the 3 mm pane's fringes over a 20 nm bin, as above)
      EXPECT_NEAR((*fr)[b] * pr, testing::SlabReflectance(n, th), 1e-3) << th << " bin " << b;
      EXPECT_NEAR((*ft)[b] * pt, testing::SlabTransmittance(n, th), 1e-3) << th << " bin " << b;
    }
    if (th == 30 || th == 40) {
      for (int b = 0; b < 20; ++b) {
        between_r[size_t(b)] += 0.5 * (*fr)[b] * pr;
        between_t[size_t(b)] += 0.5 * (*ft)[b] * pt;
      }
    }
    std::printf("theta %4.1f: f x P %.6f (slab R %.6f), BTDF x P %.6f (slab T %.6f)\n", th,
                (*fr)[7] * pr, testing::SlabReflectance(n, th), (*ft)[7] * pt,
                testing::SlabTransmittance(n, th));
  }
  // Between samples a delta keeps what it reflects (issue 26): at 35 degrees the pole cell's
  // value times its projected solid angle at 35 is the samples' reflectances interpolated in
  // theta (a monotone cubic, storage/query.cpp), which is the slab's R(35) and T(35) within
  // 2e-4 (1.3e-4 seen in the worst bin). The chord of the 30 and 40 degree ones (printed)
  // stands 8.7e-4 off, and the heights' geometric mean the query took before, each over its own cos
  // theta, 1.3e-3 (R) and 4e-3 (T).
  ASSERT_EQ(db.sphere.incident(3).incident().theta_deg(), 30);  // its one pole cell, both flags
  ASSERT_EQ(db.sphere.incident(3).records_size(), 2);
  proto::IncidentSample at35;
  at35.mutable_incident()->set_theta_deg(35);
  *at35.add_records() = db.sphere.incident(3).records(0);
  *at35.add_records() = db.sphere.incident(3).records(1);
  const double p35 = own_projected(at35, false), p35t = own_projected(at35, true);
  double worst35 = 0;
  for (int b = 0; b < 20; ++b) {
    EXPECT_NEAR((*f)[b] * p35, testing::SlabReflectance(n, 35), 2e-4) << b;
    EXPECT_NEAR((*t)[b] * p35t, testing::SlabTransmittance(n, 35), 2e-4) << b;
    worst35 = std::max({worst35, std::abs((*f)[b] * p35 - testing::SlabReflectance(n, 35)),
                        std::abs((*t)[b] * p35t - testing::SlabTransmittance(n, 35))});
  }
  std::printf(
      "35 degrees: f x P_35 %.6f (the 30 and 40 degree chord %.6f, slab R(35) %.6f), BTDF x "
      "P_35 %.6f (%.6f, slab T(35) %.6f); max difference to the slab %.2e\n",
      (*f)[7] * p35, between_r[7], testing::SlabReflectance(n, 35), (*t)[7] * p35t, between_t[7],
      testing::SlabTransmittance(n, 35), worst35);
  std::printf("delta height: max |f P - R_slab| %.2e, |f P - T_slab| %.2e\n", delta_r, delta_t);
}

// Closed form of a clear layer of index n over a Lambertian of albedo rho, lit from air at theta:
// the top's Fresnel reflection, plus what enters and comes back out after any number of diffuse
// bounces, each escaping with the cosine-weighted mean transmittance of the top seen from inside
// (1 - Rbar, Rbar = int_0^{pi/2} R_{n->1}(t) 2 sin t cos t dt, total internal reflection
// included): R = R_F + (1 - R_F) rho (1 - Rbar) / (1 - rho Rbar).
double ClearOverLambertianReflectance(double n, double rho, double theta_deg) {
  constexpr int kSteps = 200000;
  double rbar = 0;
  for (int k = 0; k < kSteps; ++k) {  // midpoint rule in t
    const double t = (k + 0.5) * (3.14159265358979323846 / 2) / kSteps;
    double rs, rp;
    testing::Fresnel(n, 1.0, t * 180 / 3.14159265358979323846, &rs, &rp);
    rbar += 0.5 * (rs + rp) * 2 * std::sin(t) * std::cos(t) * (3.14159265358979323846 / 2) / kSteps;
  }
  double rs, rp;
  testing::Fresnel(1.0, n, theta_deg, &rs, &rp);
  const double rf = 0.5 * (rs + rp);
  return rf + (1 - rf) * rho * (1 - rbar) / (1 - rho * rbar);
}

// Energy: per incident direction and wavelength, the records' ratios add up to the albedo the
// tracer accounted (EnergyBalance reflected and transmitted), for specular and diffuse light;
// and (issue 10 item 7: that sum is bookkeeping, the tracer checked against itself) to the
// closed forms of what the materials reflect and transmit: the pane's incoherent slab within
// 1e-3 (its fringes, as above; 1.4e-4 seen), the Lambertian under its clear layer within
// kDiffuseTolerance (the Monte Carlo noise of 20000 rays).
constexpr double kDiffuseTolerance = 0.004;  // 0.0012 seen

TEST(Energy, RecordsSumToTheStoredAlbedo) {
  for (const proto::Material& m :
       {testing::Preset("glass-pane"), testing::ClearOverLambertian(1.5, 1.0, 0.7)}) {
    const proto::SamplingPlan plan = testing::MakePlan({0, 30, 60}, 20000, 20);
    const storage::BrdfDatabase db = testing::TraceJob(m, plan);
    const bool pane = m.name() == "glass-pane";
    double worst = 0, worst_closed = 0;
    for (const proto::IncidentSample& in : db.sphere.incident()) {
      std::vector<double> r(20, 0.0), t(20, 0.0);
      for (const proto::CellRecord& rec : in.records()) {
        for (int b = 0; b < 20; ++b) (rec.transmitted() ? t : r)[b] += rec.ratio(b);
      }
      absl::StatusOr<storage::Albedo> a =
          storage::ComputeAlbedo(db.sphere, in.incident().theta_deg(), 0);
      ASSERT_TRUE(a.ok());
      for (int b = 0; b < 20; ++b) {
        const double er = in.energy().reflected(b), et = in.energy().transmitted(b);
        EXPECT_NEAR(r[b], er, 1e-12 * std::max(1.0, er)) << m.name() << " bin " << b;
        EXPECT_NEAR(t[b], et, 1e-12 * std::max(1.0, et)) << m.name() << " bin " << b;
        EXPECT_EQ(a->reflectance[b], r[b]);  // at a sampled direction, exactly that direction's
        EXPECT_EQ(a->transmittance[b], t[b]);
        worst = std::max({worst, std::abs(r[b] - er), std::abs(t[b] - et)});
        const double theta = in.incident().theta_deg();
        const double want_r = pane ? testing::SlabReflectance(m.layers(0).index(), theta)
                                   : ClearOverLambertianReflectance(1.5, 0.7, theta);
        const double want_t = pane ? testing::SlabTransmittance(m.layers(0).index(), theta) : 0.0;
        const double tol = pane ? 1e-3 : kDiffuseTolerance;
        EXPECT_NEAR(r[b], want_r, tol) << m.name() << " theta " << theta << " bin " << b;
        EXPECT_NEAR(t[b], want_t, tol) << m.name() << " theta " << theta << " bin " << b;
        worst_closed = std::max({worst_closed, std::abs(r[b] - want_r), std::abs(t[b] - want_t)});
      }
    }
    std::printf("%s: max |sum of ratios - stored albedo| = %.3g, max |sum - closed form| = %.3g\n",
                m.name().c_str(), worst, worst_closed);
  }
}

// Merge (3.2): the same job's task results in any order -- and each tree's records in any order
// -- give a byte-identical database. A rough interface: its lobe has structure that each
// direction resolves differently (a Lambertian is one uniform BRDF, whose trees coincide).
TEST(Merge, AnyPermutationOfTaskResultsGivesAByteIdenticalDatabase) {
  const proto::Material m = testing::Preset("rough-interface-3");
  proto::SamplingPlan plan = testing::MakePlan({0, 20, 40, 60}, 5000, 8, {0, 90});
  plan.set_power_threshold(1e-3);
  const std::vector<proto::CaptureTree> trees = testing::TraceTrees(m, plan);
  ASSERT_EQ(trees.size(), 8u);
  std::string want;
  std::vector<int> order = {0, 1, 2, 3, 4, 5, 6, 7};
  std::mt19937 rng(9);
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<proto::CaptureTree> shuffled;
    for (int i : order) shuffled.push_back(trees[i]);
    if (trial > 0) {
      auto* recs = shuffled[trial].mutable_records();
      std::reverse(recs->begin(), recs->end());
    }
    const std::string path = TempPath("merge_" + std::to_string(trial));
    ASSERT_TRUE(storage::WriteBrdfDatabase(path, testing::Merge(m, plan, shuffled)).ok());
    absl::StatusOr<std::string> sha = storage::FileSha256(path);
    ASSERT_TRUE(sha.ok());
    if (trial == 0) want = *sha;
    EXPECT_EQ(*sha, want) << "permutation " << trial;
    fs::remove(path);
    std::shuffle(order.begin(), order.end(), rng);
  }
  // Nodes appear as angles arrive: some direction's record sits at a cell that is an interior
  // node of the merged sphere, because another direction split it further.
  const storage::BrdfDatabase db = testing::Merge(m, plan, trees);
  std::set<storage::CellKey> keys;
  for (const proto::IncidentSample& in : db.sphere.incident()) {
    for (const proto::CellRecord& r : in.records()) keys.insert(r.key());
  }
  int interior = 0;
  for (storage::CellKey k : keys) {
    for (storage::CellKey a = k; storage::KeyLevel(a) > 0;) {
      if (keys.count(a = storage::ParentKey(a))) {
        ++interior;
        break;
      }
    }
  }
  EXPECT_GT(interior, 0);
  std::printf(
      "6 permutations of 8 task results: sha256 %s each time; %zu nodes, %d of them "
      "below another direction's record\n",
      want.c_str(), keys.size(), interior);
}

struct TreeStats {
  size_t records = 0;
  int deepest = 0;  // over all records
  // Over the records outside the specular spike's refinement: neither a cell at the pole nor a
  // child of one (the spike splits its pole cell down to the level cap, and the three siblings
  // of each level's pole cell come with it).
  int deepest_diffuse = 0;
  std::map<int, int> per_level;
};

TreeStats Stats(const proto::CaptureTree& t) {
  TreeStats s;
  for (const proto::CellRecord& r : t.records()) {
    const int level = storage::KeyLevel(r.key());
    ++s.records;
    ++s.per_level[level];
    s.deepest = std::max(s.deepest, level);
    auto at_pole = [](storage::CellKey k) {
      const storage::Triangle tri = storage::CellTriangle(k);
      const Vec3 pole(0, 0, 1);
      return tri.a == pole || tri.b == pole || tri.c == pole;
    };
    if (!at_pole(r.key()) && !(level > 0 && at_pole(storage::ParentKey(r.key())))) {
      s.deepest_diffuse = std::max(s.deepest_diffuse, level);
    }
  }
  return s;
}

// Noise (3.2): a Lambertian backing under a thin clear layer, traced with 10^5 and 10^6 rays.
// The diffuse light has real structure (a cosine falling to the horizon), which the tolerance
// resolves to a fixed depth; ten times the rays shrink the noise, and the tree does not grow
// deeper or larger because of it. Only the specular spike at the pole goes to the level cap.
TEST(Noise, TenTimesTheRaysDoNotDeepenTheTree) {
  const proto::Material m = testing::ClearOverLambertian(1.5, 1.0, 0.5);
  TreeStats stats[2];
  for (int k = 0; k < 2; ++k) {
    const uint64_t rays = k ? 1000000 : 100000;
    proto::SamplingPlan plan = testing::MakePlan({30}, rays, 4);
    plan.set_power_threshold(1e-3);  // a short ray tree: a few seconds for 10^6 rays
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<proto::CaptureTree> trees = testing::TraceTrees(m, plan, 2);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(trees.size(), 1u);
    stats[k] = Stats(trees[0]);
    std::string levels;
    for (auto [l, n] : stats[k].per_level)
      levels += " L" + std::to_string(l) + ":" + std::to_string(n);
    std::printf(
        "%8llu rays: %zu records (cells), deepest level %d, deepest outside the spike %d;"
        "%s (%.1f s)\n",
        static_cast<unsigned long long>(rays), stats[k].records, stats[k].deepest,
        stats[k].deepest_diffuse, levels.c_str(), secs);
  }
  EXPECT_LE(stats[1].deepest_diffuse, stats[0].deepest_diffuse);
  EXPECT_LE(stats[1].deepest, stats[0].deepest);
  EXPECT_LE(double(stats[1].records), 1.25 * double(stats[0].records));
  // Both ways (issue 10 item 2): a tree shallower or smaller at the higher count means noise drove
  // splits at the lower one: the same diffuse depth at both counts, record counts within 25%
  // either way. A criterion that never splits would pass those; it fails on the top's specular
  // spike, real structure that both counts resolve down to the level cap.
  EXPECT_EQ(stats[1].deepest_diffuse, stats[0].deepest_diffuse);
  EXPECT_LE(double(stats[0].records), 1.25 * double(stats[1].records));
  const int cap = int(storage::SubdivisionFromPlan(testing::MakePlan({30}, 1, 4)).max_level);
  EXPECT_EQ(stats[0].deepest, cap);
  EXPECT_EQ(stats[1].deepest, cap);
  // The diffuse depth >= 2 is asserted on the step BRDF of
  // CaptureTree.NoiseDoesNotDeepenAStepBrdfResolvedAtLevelTwo, whose structure ends at level 2.
  // This diffuse light is smooth: its structure halves with each level and never ends, so at a
  // tolerance that resolves it past level 0 the 10^6-ray tree legitimately goes deeper where the
  // 10^5-ray one cannot yet tell structure from noise (at tolerance 0.1: diffuse depth 2 and 4).
}

}  // namespace
}  // namespace gonio
