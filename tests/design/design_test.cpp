// client/design without the CLI: --vary parsing and the grid + BOBYQA minimiser.
#include "gonio/design/design.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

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

}  // namespace
}  // namespace gonio
