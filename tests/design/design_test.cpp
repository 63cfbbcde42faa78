// client/design without the CLI: --vary parsing, the grid + BOBYQA minimiser and the
// noise-weighted response surface.
#include "gonio/design/design.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace gonio {
namespace {

using ::testing::HasSubstr;

TEST(ParseVary, ReadsTheBoxAndRefusesAnEmptyRange) {
  absl::StatusOr<design::Variable> v = design::ParseVary("layers[0].optical_thickness_nm=250:400");
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_EQ(v->field, "layers[0].optical_thickness_nm");
  EXPECT_EQ(v->lo, 250);
  EXPECT_EQ(v->hi, 400);
  EXPECT_THAT(design::ParseVary("x=3:3").status().message(), HasSubstr("empty range"));
  EXPECT_THAT(design::ParseVary("x=4:3").status().message(), HasSubstr("empty range"));
  EXPECT_THAT(design::ParseVary("x=a:3").status().message(), HasSubstr("must be numbers"));
  EXPECT_THAT(design::ParseVary("x").status().message(), HasSubstr("FIELD=LO:HI"));
}

// A multimodal objective like a film's: a cosine of the thickness (interference orders) over a
// parabola, whose global minimum at 310.5 a local method started at an end would miss.
TEST(Minimise, FindsTheGlobalMinimumOfAMultimodalObjective) {
  int calls = 0;
  absl::StatusOr<design::DesignResult> r =
      design::Minimise({{"t", 250, 400}},
                       [&](const std::vector<double>& x) -> absl::StatusOr<double> {
                         ++calls;
                         const double d = x[0] - 310.5;
                         return 1e-4 * d * d + 0.5 * (1 - std::cos(2 * M_PI * d / 40));
                       },
                       {});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->x[0], 310.5, 0.2);
  EXPECT_LT(r->residual, 1e-4);
  EXPECT_EQ(r->evaluations, calls);
  EXPECT_EQ(int(r->path.size()), calls);
  EXPECT_EQ(r->path.front().stage, "grid");
  EXPECT_EQ(r->path.back().stage, "bobyqa");
}

TEST(Minimise, TwoVariables) {
  absl::StatusOr<design::DesignResult> r =
      design::Minimise({{"a", 0, 10}, {"b", 1, 5}},
                       [](const std::vector<double>& x) -> absl::StatusOr<double> {
                         return std::pow(x[0] - 3.3, 2) + 4 * std::pow(x[1] - 2.2, 2);
                       },
                       {});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->x[0], 3.3, 0.02);
  EXPECT_NEAR(r->x[1], 2.2, 0.02);
}

TEST(Minimise, AnObjectiveErrorStopsTheSearch) {
  absl::StatusOr<design::DesignResult> r =
      design::Minimise({{"a", 0, 1}},
                       [](const std::vector<double>&) -> absl::StatusOr<double> {
                         return absl::InvalidArgumentError("boom");
                       },
                       {});
  EXPECT_EQ(r.status().message(), "boom");
  EXPECT_FALSE(design::Minimise({}, design::Objective(nullptr), {}).ok());
}

TEST(FitQuadratic, ReproducesAQuadraticAndRefusesTooFewPoints) {
  const std::vector<design::Variable> box = {{"a", 0, 10}, {"b", 1, 5}};
  auto f = [](const std::vector<double>& x) {
    return 2 - 0.5 * x[0] + 0.25 * x[1] + 0.1 * x[0] * x[0] - 0.3 * x[0] * x[1] + 0.7 * x[1] * x[1];
  };
  std::vector<std::vector<double>> xs;
  std::vector<double> ys;
  for (double a : {0.5, 3.0, 7.0, 9.5}) {
    for (double b : {1.5, 2.5, 4.5}) {
      xs.push_back({a, b});
      ys.push_back(f({a, b}));
    }
  }
  absl::StatusOr<design::Quadratic> q = design::FitQuadratic(box, xs, ys);
  ASSERT_TRUE(q.ok()) << q.status();
  for (const std::vector<double>& x :
       std::vector<std::vector<double>>{{0, 1}, {4.2, 3.3}, {10, 5}}) {
    EXPECT_NEAR((*q)(x), f(x), 1e-10);
  }
  xs.resize(6);
  ys.resize(6);
  EXPECT_THAT(design::FitQuadratic(box, xs, ys).status().message(), HasSubstr("more than 6"));
}

// Readings like a paint's: two that carry the values, read to 0.05 (the gloss, the
// hemispherical colour), and six that scatter by 3 run to run (point colours of few-ray cells)
// and move by as much over the box. Weighted by each reading's own noise, the surface recovers
// the point (0.37, 0.61) -- off the 5 x 5 grid's nodes -- within 0.023 over 8 seeds; with every
// sigma 1 the noisy six, three times as many and 60 times noisier, drag it off by up to 0.74.
struct NoisyReadings {
  bool weighted = true;
  std::vector<double> truth = {0.37, 0.61};
  std::vector<double> Clean(const std::vector<double>& x) const {
    std::vector<double> r = {5 * x[0], 4 * x[1] + x[0] * x[0]};
    for (int k = 0; k < 6; ++k) r.push_back(3 * std::sin(1.3 * x[0] + 2.1 * x[1] + k));
    return r;
  }
  std::vector<double> Noisy(const std::vector<double>& x, std::mt19937_64& rng) const {
    std::normal_distribution<double> unit(0, 1);
    std::vector<double> r = Clean(x);
    for (size_t i = 0; i < r.size(); ++i) r[i] += (i < 2 ? 0.05 : 3.0) * unit(rng);
    return r;
  }
  absl::StatusOr<design::SurfaceResult> Run(uint64_t seed) const {
    std::mt19937_64 target_rng(seed);
    design::ReadingVector target;
    target.values = Noisy(truth, target_rng);
    for (size_t i = 0; i < target.values.size(); ++i) target.names.push_back(std::to_string(i));
    std::mt19937_64 rng(seed + 1000);
    design::SurfaceOptions options;
    options.noise_weighted = weighted;
    return design::MinimiseSurface(
        {{"a", 0, 1}, {"b", 0, 1}},
        [&](const std::vector<std::vector<double>>& xs,
            int) -> absl::StatusOr<std::vector<std::vector<double>>> {
          std::vector<std::vector<double>> out;
          for (const std::vector<double>& x : xs) out.push_back(Noisy(x, rng));
          return out;
        },
        target, options);
  }
};

TEST(MinimiseSurface, WeightsEachReadingByItsOwnNoise) {
  NoisyReadings weighted, unweighted;
  unweighted.weighted = false;
  double worst = 0, worst_unweighted = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    absl::StatusOr<design::SurfaceResult> r = weighted.Run(seed);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->evaluations, 27);  // 25 grid points and the two-seed pair
    EXPECT_EQ(r->path.size(), 27u);
    ASSERT_EQ(r->readings.size(), 8u);
    // The larger of the fit's residual RMS (about 0.05) and one two-seed difference over sqrt 2.
    EXPECT_GE(r->readings[0].sigma, 0.03);
    EXPECT_LT(r->readings[0].sigma, 0.2);
    EXPECT_GT(r->readings[2].sigma, 1.5);
    const double e = std::hypot(r->x[0] - 0.37, r->x[1] - 0.61);
    worst = std::max(worst, e);
    absl::StatusOr<design::SurfaceResult> u = unweighted.Run(seed);
    ASSERT_TRUE(u.ok()) << u.status();
    worst_unweighted = std::max(worst_unweighted, std::hypot(u->x[0] - 0.37, u->x[1] - 0.61));
  }
  std::printf("worst distance from the truth over 8 seeds: weighted %.4f, unweighted %.4f\n", worst,
              worst_unweighted);
  EXPECT_LT(worst, 0.04);            // 0.023
  EXPECT_GT(worst_unweighted, 0.2);  // 0.74
}

TEST(MinimiseSurface, RefusesTooSmallAGrid) {
  design::SurfaceOptions options;
  options.grid_points = 2;
  EXPECT_THAT(design::MinimiseSurface({{"a", 0, 1}}, nullptr, {}, options).status().message(),
              HasSubstr("at least 3"));
}

}  // namespace
}  // namespace gonio
