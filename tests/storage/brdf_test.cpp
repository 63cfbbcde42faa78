// Merging per-angle trees into one sphere, and albedo and BRDF (eq. 9) read off it.
#include "gonio/storage/brdf.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "gonio/proto/plan.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/sphere.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"

namespace gonio::storage {
namespace {

using ::testing::HasSubstr;

proto::SamplingPlan TestPlan() {
  proto::SamplingPlan p;
  for (double t : {0.0, 30.0, 60.0}) p.add_theta_deg(t);
  for (double f : {0.0, 90.0}) p.add_phi_deg(f);
  p.set_rays(2000);
  p.set_wavelengths(4);
  return proto::WithDefaults(p);
}

// A plausible tree for task i: a glossy lobe about the mirror direction plus some transmission.
proto::CaptureTree TreeFor(const proto::SamplingPlan& plan, uint32_t task) {
  const proto::Direction in = proto::IncidentDirections(plan)[task];
  const int bins = int(plan.wavelengths());
  ExitSamples s;
  s.bins = bins;
  std::mt19937_64 rng(task + 1);
  std::normal_distribution<double> g(0, 0.08);
  std::vector<double> spec(bins);
  for (uint64_t i = 0; i < plan.rays(); ++i) {
    Vec3 d = Normalize(DirectionFromAngles(in.theta_deg(), in.phi_deg() + 180) +
                       Vec3(g(rng), g(rng), g(rng)));
    d.z = std::abs(d.z);
    for (int b = 0; b < bins; ++b) spec[b] = 0.05 + 0.01 * b + 0.001 * task;
    s.Add(d, false, i, spec.data());
    if (i % 3 == 0) {
      for (int b = 0; b < bins; ++b) spec[b] = 0.9 - 0.01 * b;
      s.Add(Normalize(Vec3(g(rng), g(rng), -1)), true, i, spec.data());
    }
  }
  proto::CaptureTree t;
  t.set_task_index(task);
  *t.mutable_incident() = in;
  t.set_rays(plan.rays());
  for (const auto& b : proto::WavelengthBins(plan)) t.add_wavelength_nm(b.center_nm);
  for (auto& r : BuildCaptureRecords(s, plan.rays(), {}, SurfaceFrame())) {
    *t.add_records() = std::move(r);
  }
  for (int b = 0; b < bins; ++b) {
    t.mutable_energy()->add_reflected(0.05 + 0.01 * b);
    t.mutable_energy()->add_transmitted(0.3);
    t.mutable_energy()->add_absorbed(0.6 - 0.01 * b);
    t.mutable_energy()->add_cut_off(1e-6 * task);
  }
  t.set_segments(12345 + task);
  t.set_trace_seconds(0.25 * task);  // worker-side details that must not reach the sphere
  return t;
}

std::vector<proto::CaptureTree> AllTrees(const proto::SamplingPlan& plan) {
  std::vector<proto::CaptureTree> trees;
  for (uint32_t i = 0; i < proto::IncidentDirections(plan).size(); ++i) {
    trees.push_back(TreeFor(plan, i));
  }
  return trees;
}

std::string Bytes(const proto::BrdfSphere& s) {
  std::string out;
  google::protobuf::io::StringOutputStream stream(&out);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  s.SerializeToCodedStream(&coded);
  coded.Trim();
  return out;
}

TEST(Merge, AnyOrderGivesTheSameBytes) {
  const proto::SamplingPlan plan = TestPlan();
  const std::vector<proto::CaptureTree> trees = AllTrees(plan);
  absl::StatusOr<proto::BrdfSphere> ref = MergeCaptureTrees(plan, trees);
  ASSERT_TRUE(ref.ok()) << ref.status();
  const std::string want = Bytes(*ref);
  ASSERT_EQ(ref->incident_size(), 6);
  const auto dirs = proto::IncidentDirections(plan);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(ref->incident(i).incident().theta_deg(), dirs[i].theta_deg());
    EXPECT_EQ(ref->incident(i).incident().phi_deg(), dirs[i].phi_deg());
    EXPECT_EQ(ref->incident(i).rays(), plan.rays());
    EXPECT_EQ(ref->incident(i).records_size(), trees[i].records_size());
    EXPECT_DOUBLE_EQ(ref->incident(i).energy().cut_off(0), 1e-6 * i);
  }
  EXPECT_THAT(std::vector<double>(ref->wavelength_nm().begin(), ref->wavelength_nm().end()),
              ::testing::ElementsAre(430, 530, 630, 730));
  EXPECT_EQ(ref->min_nm(), 380);
  EXPECT_EQ(ref->max_nm(), 780);

  std::vector<int> order = {0, 1, 2, 3, 4, 5};
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<proto::CaptureTree> shuffled;
    for (int i : order) shuffled.push_back(trees[i]);
    // A tree whose records arrive out of order is put in canonical order too.
    std::reverse(shuffled[0].mutable_records()->begin(), shuffled[0].mutable_records()->end());
    absl::StatusOr<proto::BrdfSphere> got = MergeCaptureTrees(plan, std::move(shuffled));
    ASSERT_TRUE(got.ok()) << got.status();
    ASSERT_EQ(Bytes(*got), want) << "trial " << trial;
  }
}

TEST(Merge, RejectsMissingDuplicateAndMismatchedTrees) {
  const proto::SamplingPlan plan = TestPlan();
  const std::vector<proto::CaptureTree> trees = AllTrees(plan);

  auto missing = trees;
  missing.erase(missing.begin() + 3);
  absl::Status s = MergeCaptureTrees(plan, missing).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("no tree for task 3"));

  auto duplicate = trees;
  duplicate.push_back(trees[2]);
  s = MergeCaptureTrees(plan, duplicate).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("trees[6].task_index: task 2 already"));

  auto out_of_range = trees;
  out_of_range[1].set_task_index(6);
  s = MergeCaptureTrees(plan, out_of_range).status();
  EXPECT_THAT(std::string(s.message()), HasSubstr("trees[1].task_index: 6 is out of range"));

  auto wrong_dir = trees;
  wrong_dir[4].mutable_incident()->set_theta_deg(45);
  s = MergeCaptureTrees(plan, wrong_dir).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("trees[4].incident"));

  auto wrong_bins = trees;
  wrong_bins[0].mutable_records(0)->add_ratio(1.0);
  s = MergeCaptureTrees(plan, wrong_bins).status();
  EXPECT_THAT(std::string(s.message()), HasSubstr("trees[0].records[0].ratio"));

  auto overlap = trees;
  proto::CellRecord parent = overlap[5].records(0);
  parent.set_key(ParentKey(parent.key()));
  *overlap[5].add_records() = parent;
  s = MergeCaptureTrees(plan, overlap).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("lies inside"));
}

// A hand-made sphere with one incident direction.
proto::BrdfSphere OneIncident(double theta, double phi, int bins) {
  proto::BrdfSphere s;
  for (int b = 0; b < bins; ++b) s.add_wavelength_nm(400 + 100 * b);
  proto::IncidentSample* in = s.add_incident();
  in->mutable_incident()->set_theta_deg(theta);
  in->mutable_incident()->set_phi_deg(phi);
  in->set_rays(1000);
  return s;
}

proto::CellRecord Record(CellKey key, bool transmitted, std::vector<double> ratio) {
  proto::CellRecord r;
  r.set_key(key);
  r.set_transmitted(transmitted);
  r.set_ray_count(1);
  for (double v : ratio) r.add_ratio(v), r.add_variance(0);
  return r;
}

proto::Direction Dir(double theta, double phi) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

void AnglesOf(const Vec3& v, double* theta, double* phi) {
  *theta = Degrees(std::acos(std::clamp(v.z, -1.0, 1.0)));
  *phi = Degrees(std::atan2(v.y, v.x));
}

TEST(Brdf, FindIncidentMatchesSampledDirectionsOnly) {
  proto::BrdfSphere s = OneIncident(0, 0, 1);
  *s.add_incident()->mutable_incident() = Dir(30, -90);
  EXPECT_EQ(*FindIncident(s, 0, 123), 0);  // phi is meaningless at normal incidence
  EXPECT_EQ(*FindIncident(s, 30, 270), 1);
  EXPECT_EQ(*FindIncident(s, 30 + 1e-7, -90), 1);
  absl::StatusOr<int> miss = FindIncident(s, 45, 0);
  EXPECT_EQ(miss.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(miss.status().message()), HasSubstr("(0, 0), (30, -90)"));
}

TEST(Brdf, AlbedoIsTheSumOfTheRatios) {
  proto::BrdfSphere s = OneIncident(30, 0, 2);
  const CellKey a = LocateCell({0.5, 0, 0.8}, 3), b = LocateCell({-0.5, 0.1, 0.8}, 5);
  const CellKey t = LocateCell({0, 0, -1}, 2);
  *s.mutable_incident(0)->add_records() = Record(a, false, {0.125, 0.25});
  *s.mutable_incident(0)->add_records() = Record(b, false, {0.0625, 0.5});
  *s.mutable_incident(0)->add_records() = Record(t, true, {0.75, 0.125});
  absl::StatusOr<Albedo> al = ComputeAlbedo(s, 30, 0);
  ASSERT_TRUE(al.ok()) << al.status();
  EXPECT_THAT(al->wavelength_nm, ::testing::ElementsAre(400, 500));
  EXPECT_THAT(al->reflectance, ::testing::ElementsAre(0.1875, 0.75));
  EXPECT_THAT(al->transmittance, ::testing::ElementsAre(0.75, 0.125));
  // One sampled direction: the range is that direction alone.
  EXPECT_EQ(ComputeAlbedo(s, 31, 0).status().code(), absl::StatusCode::kOutOfRange);
}

// The flux-weighted mean of the point BRDF over a cell, int f |cos| dw / int |cos| dw, by the
// midpoint rule on the cell subdivided 6 times (4096 triangles).
double CellMean(const proto::BrdfSphere& s, const proto::Direction& in, CellKey key) {
  std::vector<Triangle> tris = {CellTriangle(key)};
  for (int l = 0; l < 6; ++l) {
    std::vector<Triangle> next;
    for (const Triangle& t : tris) {
      for (const Triangle& c : Subdivide(t)) next.push_back(c);
    }
    tris = std::move(next);
  }
  double fw = 0, w = 0;
  for (const Triangle& t : tris) {
    const Vec3 m = Normalize(t.a + t.b + t.c);
    const double wt = SolidAngle(t) * std::abs(m.z);
    fw += (*EvaluateBrdf(s, in, m))[0] * wt;
    w += wt;
  }
  return fw / w;
}

// Eq. 9: a record's ratio over the projected solid angle of its cell is the cell's mean BRDF.
// The point value is smooth over the cell (interpolated from its vertices, which see the empty
// cells around a lone record), positive inside it and zero outside, and conserves the cell's
// flux: its flux-weighted mean over the cell is ratio / projected solid angle.
TEST(Brdf, EvalOfOneRecordIsRatioOverProjectedSolidAngle) {
  proto::BrdfSphere s = OneIncident(20, 0, 1);
  const CellKey k = LocateCell(DirectionFromAngles(35, 200), 4);
  const CellKey kt = LocateCell(DirectionFromAngles(170, 10), 6);
  constexpr double r = 0.3, rt = 0.6;
  *s.mutable_incident(0)->add_records() = Record(k, false, {r});
  *s.mutable_incident(0)->add_records() = Record(kt, true, {rt});
  double theta, phi;
  AnglesOf(CellCenter(k), &theta, &phi);
  absl::StatusOr<std::vector<double>> v = EvaluateBrdf(s, Dir(20, 0), Dir(theta, phi));
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->size(), 1u);
  const double mean = CellMean(s, Dir(20, 0), k);
  EXPECT_NEAR(mean, r / CellProjectedSolidAngle(k), 1e-3 * mean);
  // Eq. 9 with the centre's cosine agrees to second order in the cell's angular size.
  const double centre_form = r / (CellSolidAngle(k) * CellCenter(k).z);
  EXPECT_NEAR(mean / centre_form, 1.0, CellSolidAngle(k));
  std::printf(
      "level-4 cell: mean %.6f 1/sr (exact %.6f), centre %.6f, centre-cosine form "
      "%.6f 1/sr\n",
      mean, r / CellProjectedSolidAngle(k), (*v)[0], centre_form);
  // Positive anywhere in the cell; elsewhere there is no record.
  const Triangle tri = CellTriangle(k);
  AnglesOf(Normalize(tri.a * 0.8 + tri.b * 0.1 + tri.c * 0.1), &theta, &phi);
  EXPECT_GT((*EvaluateBrdf(s, Dir(20, 0), Dir(theta, phi)))[0], 0.0);
  EXPECT_EQ((*EvaluateBrdf(s, Dir(20, 0), Dir(35, 20)))[0], 0.0);
  // The BTDF side.
  AnglesOf(CellCenter(kt), &theta, &phi);
  ASSERT_GT(theta, 90);
  EXPECT_GT((*EvaluateBrdf(s, Dir(20, 0), Dir(theta, phi)))[0], 0.0);
  const double mean_t = CellMean(s, Dir(20, 0), kt);
  EXPECT_NEAR(mean_t, rt / CellProjectedSolidAngle(kt), 1e-3 * mean_t);
  EXPECT_EQ((*EvaluateBrdf(s, Dir(20, 0), Dir(180 - theta, phi)))[0], 0.0);
  // Errors.
  EXPECT_EQ(EvaluateBrdf(s, Dir(21, 0), Dir(10, 0)).status().code(), absl::StatusCode::kOutOfRange);
  absl::Status bad = EvaluateBrdf(s, Dir(20, 0), Dir(181, 0)).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.message()), HasSubstr("out.theta_deg"));
}

// The upper hemisphere tiled with mixed levels: root r's cells at level 2 + r.
std::vector<CellKey> MixedLevelCells() {
  std::vector<CellKey> cells;
  for (int r = 0; r < 4; ++r) {
    std::vector<CellKey> frontier = {RootKey(r)};
    for (int l = 0; l < 2 + r; ++l) {
      std::vector<CellKey> next;
      for (CellKey k : frontier) {
        for (int c = 0; c < 4; ++c) next.push_back(ChildKey(k, c));
      }
      frontier = next;
    }
    cells.insert(cells.end(), frontier.begin(), frontier.end());
  }
  return cells;
}

// A Lambertian reflector of albedo rho puts rho P_k / pi into cell k (P_k its projected solid
// angle): its albedo is rho and its BRDF rho / pi everywhere, exactly, at any cell size.
TEST(Brdf, LambertianSphereHasClosedFormAlbedoAndBrdf) {
  constexpr double kRho = 0.7;
  proto::BrdfSphere s = OneIncident(45, 0, 1);
  for (CellKey k : MixedLevelCells()) {
    *s.mutable_incident(0)->add_records() =
        Record(k, false, {kRho * CellProjectedSolidAngle(k) / kPi});
  }
  EXPECT_NEAR(ComputeAlbedo(s, 45, 0)->reflectance[0], kRho, 1e-12);
  EXPECT_EQ(ComputeAlbedo(s, 45, 0)->transmittance[0], 0.0);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 2000; ++i) {
    const double theta = Degrees(std::acos(u(rng))), phi = 360 * u(rng) - 180;
    absl::StatusOr<std::vector<double>> v = EvaluateBrdf(s, Dir(45, 0), Dir(theta, phi));
    ASSERT_TRUE(v.ok());
    ASSERT_NEAR((*v)[0], kRho / kPi, 1e-12) << theta << " " << phi;
  }
}

// The same Lambertian with each cell's share computed here, independently of
// CellProjectedSolidAngle (issue 10 item 7: records built with it and divided by it again would
// hide an error in it): rho / pi times int_cell cos theta dw by the midpoint rule on the cell
// subdivided kLevels times. The albedo is then rho within the quadrature's error and the BRDF
// rho / pi everywhere within it (each cell's value is its ratio over the library's own
// projected solid angle).
TEST(Brdf, LambertianFromAnIndependentQuadratureHasAlbedoRhoAndBrdfRhoOverPi) {
  constexpr double kRho = 0.7;
  constexpr int kLevels = 5;
  proto::BrdfSphere s = OneIncident(45, 0, 1);
  double worst_cell = 0;  // the largest |quadrature / library - 1| over the cells
  for (CellKey k : MixedLevelCells()) {
    std::vector<Triangle> tris = {CellTriangle(k)};
    for (int l = 0; l < kLevels; ++l) {
      std::vector<Triangle> next;
      for (const Triangle& t : tris) {
        for (const Triangle& c : Subdivide(t)) next.push_back(c);
      }
      tris = std::move(next);
    }
    double projected = 0;
    for (const Triangle& t : tris) projected += SolidAngle(t) * Normalize(t.a + t.b + t.c).z;
    worst_cell = std::max(worst_cell, std::abs(projected / CellProjectedSolidAngle(k) - 1));
    *s.mutable_incident(0)->add_records() = Record(k, false, {kRho * projected / kPi});
  }
  const double albedo = ComputeAlbedo(s, 45, 0)->reflectance[0];
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    const double theta = Degrees(std::acos(u(rng))), phi = 360 * u(rng) - 180;
    absl::StatusOr<std::vector<double>> v = EvaluateBrdf(s, Dir(45, 0), Dir(theta, phi));
    ASSERT_TRUE(v.ok());
    worst = std::max(worst, std::abs((*v)[0] * kPi / kRho - 1));
  }
  std::printf(
      "Lambertian from a level-%d midpoint quadrature: albedo %.9f (rho %.1f), max |f pi / rho "
      "- 1| %.3g, max cell |quadrature / library - 1| %.3g\n",
      kLevels, albedo, kRho, worst, worst_cell);
  // The hemisphere's projected solid angle is pi (the root octants pi / 4 each).
  EXPECT_NEAR(albedo, kRho, 1e-5);  // 2.4e-6 seen
  EXPECT_LT(worst, 5e-5);           // 1.6e-5 seen
}

}  // namespace
}  // namespace gonio::storage
