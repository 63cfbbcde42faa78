// Multi-angle colour, the flop index and the specular colour of traced databases against closed
// forms: an ideal Lambertian (pi f = rho at every angle), Airy's thin film (tests/common/
// thin_stack.h, averaged over the same bins), and a metallic paint's flop.
#include "gonio/instruments/measure.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "colour.h"
#include "gonio/proto/plan.h"
#include "thin_stack.h"
#include "traced.h"

namespace gonio {
namespace {

class MeasureTraced : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

TEST(FlopIndex, IsTheFormula) {
  EXPECT_NEAR(instruments::FlopIndex(120, 60, 20), 2.69 * std::pow(100, 1.11) / std::pow(60, 0.86),
              1e-12);
  EXPECT_EQ(instruments::FlopIndex(50, 50, 50), 0.0);
}

TEST_F(MeasureTraced, IdealLambertianHalfIsGreyL7607AtEveryAngleWithNoFlop) {
  const std::string m = testing::Lambertian(dir_, "lambert", 0.5);
  auto q = testing::Traced(dir_, m, "45", "20000");
  ASSERT_TRUE(q);
  instruments::MeasureOptions o;
  o.gloss = o.specular = false;
  absl::StatusOr<instruments::Readings> r = instruments::Measure(*q, o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->multiangle && r->flop_index);
  EXPECT_EQ(r->multiangle->observer, "10");
  ASSERT_EQ(r->multiangle->lab.size(), 6u);
  for (size_t i = 0; i < r->multiangle->lab.size(); ++i) {
    const client::Lab& c = r->multiangle->lab[i];
    EXPECT_NEAR(c.l, 76.07, 0.5) << "aspecular " << r->multiangle->aspecular_deg[i];
    EXPECT_LE(std::abs(c.a), 0.5);
    EXPECT_LE(std::abs(c.b), 0.5);
  }
  EXPECT_NEAR(*r->flop_index, 0.0, 0.3);
  // The hemispherical colour: the whole reflected flux, rho = 0.5 in every bin, so Y = 0.5 and
  // L* = 116 cbrt(0.5) - 16 whatever the bins' weights (the tracer conserves each ray's energy).
  ASSERT_TRUE(r->hemispherical);
  std::printf("Lambertian 0.5: hemispherical L*a*b* %.8f %.3g %.3g\n", r->hemispherical->lab.l,
              r->hemispherical->lab.a, r->hemispherical->lab.b);
  EXPECT_NEAR(r->hemispherical->lab.l, 116 * std::cbrt(0.5) - 16, 1e-6);
  EXPECT_LE(std::abs(r->hemispherical->lab.a), 1e-6);
  EXPECT_LE(std::abs(r->hemispherical->lab.b), 1e-6);
}

// A film over black reflects only specularly: its hemispherical colour at 45 degrees is that of
// Airy's reflectance there, averaged over each bin.
TEST_F(MeasureTraced, ThinFilmHemisphericalColourIsAirys) {
  auto q = testing::Traced(dir_, "thin-film-310.5", "45", "200");
  ASSERT_TRUE(q);
  instruments::MeasureOptions o;
  o.gloss = o.specular = false;
  absl::StatusOr<instruments::Readings> r = instruments::Measure(*q, o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->hemispherical);
  proto::SamplingPlan plan;
  plan.set_wavelengths(20);
  plan.set_min_nm(380);
  plan.set_max_nm(780);
  std::vector<double> airy;
  for (const proto::WavelengthBin& b : proto::WavelengthBins(plan)) {
    airy.push_back(testing::SimpsonMean(1.0 / b.hi_nm, 1.0 / b.lo_nm, 64, [&](double sigma) {
      return testing::ThinStackRT(1.0, 1.0, M_PI / 4, {{2.3, 310.5 / 2.3}}, sigma).R();
    }));
  }
  absl::StatusOr<client::Lab> expected =
      client::ReflectanceToLab(proto::WavelengthBins(plan), airy, client::Observer::kTenDegree);
  ASSERT_TRUE(expected.ok());
  const double de = client::DeltaE2000(r->hemispherical->lab, *expected);
  std::printf("thin-film-310.5 hemispherical at 45: CIEDE2000 from Airy %.3g\n", de);
  EXPECT_LT(de, 1e-6);
}

// The eight films of the paper's Figure 9 (index 2.3, free-standing over black): the colour of the
// specular reflection at 15, 45 and 75 degrees against Airy's reflectance averaged over each bin.
TEST_F(MeasureTraced, ThinFilmSpecularHuesFollowAiry) {
  const std::vector<double> thicknesses = {218.5, 264.5, 310.5, 345.0, 448.5, 517.5, 586.5, 667.0};
  const std::vector<double> thetas = {15, 45, 75};
  proto::SamplingPlan plan;
  plan.set_wavelengths(20);
  plan.set_min_nm(380);
  plan.set_max_nm(780);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  double worst = 0;
  for (double nd : thicknesses) {
    char name[32];
    std::snprintf(name, sizeof name, "thin-film-%.1f", nd);
    auto q = testing::Traced(dir_, name, "15,45,75", "200");
    ASSERT_TRUE(q);
    instruments::MeasureOptions o;
    o.gloss = o.multiangle = false;
    o.samples = 1024;
    absl::StatusOr<instruments::Readings> r = instruments::Measure(*q, o);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->specular.size(), thetas.size()) << name;
    for (size_t t = 0; t < thetas.size(); ++t) {
      std::vector<double> airy;
      for (const proto::WavelengthBin& b : bins) {
        airy.push_back(testing::SimpsonMean(1.0 / b.hi_nm, 1.0 / b.lo_nm, 64, [&](double sigma) {
          return testing::ThinStackRT(1.0, 1.0, thetas[t] * M_PI / 180, {{2.3, nd / 2.3}}, sigma)
              .R();
        }));
      }
      absl::StatusOr<client::Lab> expected =
          client::ReflectanceToLab(bins, airy, client::Observer::kTenDegree);
      ASSERT_TRUE(expected.ok());
      const double de = client::DeltaE2000(r->specular[t].lab, *expected);
      worst = std::max(worst, de);
      EXPECT_LT(de, 1.0) << name << " at " << thetas[t] << ": L*a*b* " << r->specular[t].lab.l
                         << " " << r->specular[t].lab.a << " " << r->specular[t].lab.b << ", Airy "
                         << expected->l << " " << expected->a << " " << expected->b;
    }
  }
  std::printf("thin films: largest CIEDE2000 from Airy %.4f\n", worst);
}

TEST_F(MeasureTraced, MetallicSilverFlopsAboveFive) {
  auto q = testing::Traced(dir_, "metallic-silver", "45", "4000");
  ASSERT_TRUE(q);
  instruments::MeasureOptions o;
  o.gloss = o.specular = false;
  absl::StatusOr<instruments::Readings> r = instruments::Measure(*q, o);
  ASSERT_TRUE(r.ok()) << r.status();
  std::printf("metallic-silver flop index %.2f\n", *r->flop_index);
  EXPECT_GT(*r->flop_index, 5.0);
  // Bright near the mirror, dark far from it: L* falls with the aspecular angle past 15.
  EXPECT_GT(r->multiangle->lab[1].l, r->multiangle->lab[5].l);
}

TEST_F(MeasureTraced, RefusesADatabaseLackingTheAnglesAndNamesThem) {
  auto q = testing::Traced(dir_, "thin-film-310.5", "0,45", "100");
  ASSERT_TRUE(q);
  absl::StatusOr<instruments::Readings> r = instruments::Measure(*q, {});
  ASSERT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("lacks 20, 60, 85"), std::string::npos) << r.status();
  EXPECT_NE(r.status().message().find("it has theta 0, 45"), std::string::npos) << r.status();
}

TEST(Compare, IsZeroForOneReadingAndCountsEveryAngle) {
  instruments::Readings a;
  a.multiangle = instruments::MultiAngle{};
  a.multiangle->aspecular_deg = {15, 45};
  a.multiangle->lab = {{50, 10, 0}, {40, 0, 10}};
  absl::StatusOr<instruments::Comparison> same = instruments::Compare(a, a);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->max_delta_e, 0.0);
  instruments::Readings b = a;
  b.multiangle->lab[1] = {50, 2.5, 0};
  a.multiangle->lab[1] = {73, 25, -18};  // Sharma et al.'s pair 17: 27.1492
  absl::StatusOr<instruments::Comparison> c = instruments::Compare(a, b);
  ASSERT_TRUE(c.ok());
  EXPECT_NEAR(c->max_delta_e, 27.1492, 1e-4);
  EXPECT_NEAR(c->mean_delta_e, 27.1492 / 2, 1e-4);
  EXPECT_FALSE(instruments::Compare(instruments::Readings{}, b).ok());
}

}  // namespace
}  // namespace gonio
