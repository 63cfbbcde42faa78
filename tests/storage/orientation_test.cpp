// Orientation stated in the database (issue 26 item 4): a sphere records how the tracer met the
// tile (BrdfSphere.orientation, meta "orientation" of the file), and only an isotropic one
// (averaged or flat) has an azimuth it did not sample turned onto the one it did. A fixed
// single-azimuth sphere of an anisotropic BRDF is read as it is: at normal incidence (where the
// incident azimuth means nothing) the sample's own value, not the one turned by the query's
// azimuth; at other azimuths OUT_OF_RANGE. A file written before issue 26 has no orientation
// and reads as it always did (one azimuth: isotropic). The default is averaging whatever the
// azimuth list, since every material gonio describes is statistically isotropic.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"

namespace gonio::storage {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// An anisotropic BRDF: a lobe towards +x (phi_o 0 and 180), the same at every incident
// direction, f = 0.05 (1 + 3 x^2) for the unit exit (x, y, z); at theta_o 40 it is 0.112 /sr
// along phi_o 0 and 0.05 along phi_o 90.
double Anisotropic(const Vec3& d) { return 0.05 * (1.0 + 3.0 * d.x * d.x); }

// One sample per theta in `thetas` at phi 0, records in the surface frame on the upper
// hemisphere's level-4 cells holding Anisotropic's integral f cos over each cell (midpoint).
proto::BrdfSphere HandMade(const std::vector<double>& thetas, proto::Orientation orientation) {
  proto::BrdfSphere s;
  s.add_wavelength_nm(580);
  s.set_min_nm(380);
  s.set_max_nm(780);
  s.set_orientation(orientation);
  for (double theta : thetas) {
    proto::IncidentSample* in = s.add_incident();
    in->mutable_incident()->set_theta_deg(theta);
    in->mutable_incident()->set_phi_deg(0);
    in->set_rays(1000000);
    in->set_frame(proto::CELL_FRAME_SURFACE);
    double reflected = 0;
    for (int root = 0; root < 4; ++root) {
      std::vector<CellKey> keys = {RootKey(root)};
      for (int level = 0; level < 4; ++level) {
        std::vector<CellKey> next;
        for (CellKey k : keys) {
          for (int c = 0; c < 4; ++c) next.push_back(ChildKey(k, c));
        }
        keys = next;
      }
      for (CellKey k : keys) {
        proto::CellRecord* r = in->add_records();
        r->set_key(k);
        r->set_ray_count(1000);
        const double ratio = Anisotropic(CellCenter(k)) * CellProjectedSolidAngle(k);
        r->add_ratio(ratio);
        r->add_variance(1e-6 * ratio * ratio);
        reflected += ratio;
      }
    }
    in->mutable_energy()->add_reflected(reflected);
    in->mutable_energy()->add_transmitted(0);
    in->mutable_energy()->add_absorbed(1 - reflected);
    in->mutable_energy()->add_cut_off(0);
    in->mutable_energy()->add_lost(0);
  }
  return s;
}

std::shared_ptr<const BrdfQuery> Query(const proto::BrdfSphere& s) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(s);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : nullptr;
}

absl::StatusOr<double> Eval(const BrdfQuery& q, double ti, double pi, double to, double po) {
  double f = 0;
  absl::Status st = q.Evaluate(DirectionFromAngles(ti, pi), DirectionFromAngles(to, po), &f);
  if (!st.ok()) return st;
  return f;
}

TEST(Orientation, FixedSingleAzimuthIsNotTurnedAsIfIsotropic) {
  const auto fixed = Query(HandMade({0, 20}, proto::ORIENTATION_FIXED));
  const auto old = Query(HandMade({0, 20}, proto::ORIENTATION_UNRECORDED));
  const auto averaged = Query(HandMade({0, 20}, proto::ORIENTATION_AVERAGED));
  ASSERT_TRUE(fixed && old && averaged);
  // The lobe as sampled: at normal incidence from phi_i 0, out (40, 0) against (40, 90).
  const double along = *Eval(*fixed, 0, 0, 40, 0), across = *Eval(*fixed, 0, 0, 40, 90);
  std::printf("sampled at normal incidence: f(40, 0) %.5f, f(40, 90) %.5f\n", along, across);
  EXPECT_NEAR(along, 0.05 * (1 + 3 * std::pow(std::sin(40 * kPi / 180), 2)), 0.02 * along);
  EXPECT_NEAR(across, 0.05, 0.02 * 0.05);
  // Normal incidence named with phi_i 90 is the same direction, and gets the sample's own value.
  EXPECT_DOUBLE_EQ(*Eval(*fixed, 0, 90, 40, 0), along);
  // The BRDF is tied to the tile (the same for every incident direction), so from (20, 90) the
  // truth towards (40, 0) is still `along`. The isotropic rule turns the exit by -90 degrees
  // onto the lobe's weak side, 2.2 times too low: right for an averaged sphere (whose BRDF is
  // isotropic), and what a sphere without a recorded orientation still gets, but wrong for this
  // one, which refuses instead (OUT_OF_RANGE naming the one azimuth it holds).
  const double turned = *Eval(*old, 20, 90, 40, 0);
  std::printf("from (20, 90) to (40, 0): truth %.5f, turned as if isotropic %.5f\n", along, turned);
  EXPECT_NEAR(turned, across, 0.02 * across);
  EXPECT_LT(turned, 0.5 * along);
  EXPECT_DOUBLE_EQ(*Eval(*averaged, 20, 90, 40, 0), turned);
  for (double theta : {10.0, 20.0}) {
    const absl::StatusOr<double> off = Eval(*fixed, theta, 90, 40, 0);
    ASSERT_EQ(off.status().code(), absl::StatusCode::kOutOfRange) << off.status();
    EXPECT_THAT(std::string(off.status().message()),
                HasSubstr("phi 0 only (one azimuth of a fixed-orientation sphere)"));
  }
  EXPECT_EQ(fixed->CheckIncident(DirectionFromAngles(10, 90)).code(),
            absl::StatusCode::kOutOfRange);
  // At the sampled azimuth (and round it by 360) fixed and isotropic agree exactly.
  for (double phi : {0.0, 360.0}) {
    EXPECT_DOUBLE_EQ(*Eval(*fixed, 10, phi, 40, 30), *Eval(*old, 10, 0, 40, 30)) << phi;
  }
}

// The per-test directory, removed afterwards.
class OrientationFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("gonio_orientation_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

proto::Material Rough() {
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(
      R"pb(name: "rough"
           layers {
             index: 1.5
             thickness_um: 100
             top { gaussian { rms_height_um: 1 correlation_length_um: 20 } }
           }
           backing { kind: BLACK index: 1.5 })pb",
      "rough");
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

TEST(Orientation, AveragingIsTheDefaultWhateverTheAzimuthList) {
  const proto::Material rough = Rough();
  proto::SamplingPlan plan;
  plan.add_theta_deg(30);
  plan.add_phi_deg(0);
  plan.add_phi_deg(90);
  EXPECT_TRUE(proto::AveragesOrientation(plan));
  EXPECT_EQ(proto::OrientationOf(rough, plan), proto::ORIENTATION_AVERAGED);
  // What databases written before issue 26 were traced with: several azimuths, fixed.
  EXPECT_FALSE(proto::LegacyAveragesOrientation(plan));
  plan.set_azimuth_average(false);
  EXPECT_EQ(proto::OrientationOf(rough, plan), proto::ORIENTATION_FIXED);
  proto::Material flat = rough;
  flat.mutable_layers(0)->mutable_top()->mutable_flat();
  EXPECT_EQ(proto::OrientationOf(flat, plan), proto::ORIENTATION_FLAT);
}

TEST_F(OrientationFile, TheFileRecordsItAndOldFilesReadAsBefore) {
  BrdfDatabase db;
  db.material = Rough();
  proto::SamplingPlan plan;
  plan.add_theta_deg(0);
  plan.add_theta_deg(20);
  plan.set_wavelengths(1);
  plan.set_azimuth_average(false);  // `--orientation fixed`
  db.plan = proto::WithDefaults(plan);
  // A sphere merged without its material (as the coordinator merges) says nothing: the file
  // records what the plan and material traced.
  db.sphere = HandMade({0, 20}, proto::ORIENTATION_UNRECORDED);
  db.sphere.set_wavelength_nm(0, proto::WavelengthBins(db.plan)[0].center_nm);
  const std::string path = (dir_ / "fixed.db").string();
  ASSERT_TRUE(WriteBrdfDatabase(path, db).ok());
  absl::StatusOr<BrdfDatabase> back = ReadBrdfDatabase(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->sphere.orientation(), proto::ORIENTATION_FIXED);
  const auto q = Query(back->sphere);
  ASSERT_TRUE(q);
  EXPECT_EQ(Eval(*q, 20, 90, 40, 0).status().code(), absl::StatusCode::kOutOfRange);
  const double along = *Eval(*q, 20, 0, 40, 0);

  // A file of before issue 26: no meta.orientation. It reads UNRECORDED, and its one azimuth is
  // isotropic as it always was (turned, and any azimuth accepted).
  sqlite3* sql = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &sql), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(sql, "DELETE FROM meta WHERE key = 'orientation'", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(sql);
  absl::StatusOr<BrdfDatabase> old = ReadBrdfDatabase(path);
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->sphere.orientation(), proto::ORIENTATION_UNRECORDED);
  const auto qo = Query(old->sphere);
  ASSERT_TRUE(qo);
  EXPECT_NEAR(*Eval(*qo, 20, 90, 40, 0), *Eval(*qo, 20, 0, 40, 90), 1e-6 * along);

  // A value that is none of the three is a corrupt file, named.
  ASSERT_EQ(sqlite3_open(path.c_str(), &sql), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(sql, "INSERT INTO meta (key, value) VALUES ('orientation', 'sideways')",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(sql);
  absl::StatusOr<BrdfDatabase> bad = ReadBrdfDatabase(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("meta.orientation 'sideways'"));
}

}  // namespace
}  // namespace gonio::storage
