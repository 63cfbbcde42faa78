// GONIO_TEST_TIME_SCALE (deploy/sanitize.sh): the tests' helpers wait that many times longer.
#include "time_scale.h"

#include <stdlib.h>

#include <chrono>

#include "gtest/gtest.h"
#include "process.h"

namespace gonio::test_common {
namespace {

TEST(TimeScale, ParsesOnlyScalesOfAtLeastOne) {
  EXPECT_EQ(ParseTimeScale(nullptr), 1.0);
  EXPECT_EQ(ParseTimeScale(""), 1.0);
  EXPECT_EQ(ParseTimeScale("garbage"), 1.0);
  EXPECT_EQ(ParseTimeScale("nan"), 1.0);
  EXPECT_EQ(ParseTimeScale("0.25"), 1.0);
  EXPECT_EQ(ParseTimeScale("1"), 1.0);
  EXPECT_EQ(ParseTimeScale("2.5"), 2.5);
}

// The process's scale is read once, at the first use: set it before anything waits.
TEST(TimeScale, MultipliesTheDeadlinesOfTheProcessHelpers) {
  ASSERT_EQ(::setenv("GONIO_TEST_TIME_SCALE", "3", 1), 0);
  ASSERT_EQ(TimeScale(), 3.0);
  EXPECT_EQ(Scaled(0.5), 1.5);
  EXPECT_EQ(Scaled(std::chrono::seconds(2)), std::chrono::milliseconds(6000));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(WaitUntil([] { return false; }, 0.2));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(waited, 0.6) << "WaitUntil(0.2 s) at scale 3 gave up after " << waited << " s";
}

}  // namespace
}  // namespace gonio::test_common
