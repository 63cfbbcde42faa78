// How much longer than usual a test may wait: GONIO_TEST_TIME_SCALE (a number >= 1, default 1),
// set by deploy/sanitize.sh because ASan + UBSan binaries run several times slower. Deadlines
// of polls and RPCs in tests are multiplied by it; assertions on results never are.
#ifndef GONIO_TESTS_COMMON_TIME_SCALE_H_
#define GONIO_TESTS_COMMON_TIME_SCALE_H_

#include <chrono>
#include <cstdlib>

namespace gonio::test_common {

// The value of GONIO_TEST_TIME_SCALE as a scale: 1 when unset, below 1, or not a number (a
// sanitizer run may wait longer than the plain build, never shorter).
inline double ParseTimeScale(const char* value) {
  const double s = value != nullptr ? std::strtod(value, nullptr) : 1.0;
  return s >= 1.0 ? s : 1.0;  // NaN compares false
}

// GONIO_TEST_TIME_SCALE of this process, read once.
inline double TimeScale() {
  static const double scale = ParseTimeScale(std::getenv("GONIO_TEST_TIME_SCALE"));
  return scale;
}

// `seconds` of the plain build, scaled.
inline double Scaled(double seconds) { return seconds * TimeScale(); }

// A std::chrono duration of the plain build, scaled (to milliseconds).
template <class Rep, class Period>
std::chrono::milliseconds Scaled(std::chrono::duration<Rep, Period> d) {
  const auto ms = std::chrono::duration_cast<std::chrono::duration<double, std::milli>>(d);
  return std::chrono::milliseconds(int64_t(ms.count() * TimeScale()));
}

}  // namespace gonio::test_common

#endif  // GONIO_TESTS_COMMON_TIME_SCALE_H_
