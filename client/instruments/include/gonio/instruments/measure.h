// `gonio measure`: the readings an appearance lab takes (issue 29), computed from a BRDF database
// with each instrument's geometry -- gloss (gloss.h), multi-angle CIELAB at 45 degrees incidence
// (ASTM E2194, DIN 6175-2), the flop index, and the colour of the specular reflection at each
// sampled incidence (goniochromism of films and interference pigments, ASTM E2539).
#ifndef GONIO_INSTRUMENTS_MEASURE_H_
#define GONIO_INSTRUMENTS_MEASURE_H_

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "colour.h"
#include "gonio/instruments/gloss.h"
#include "gonio/storage/query.h"

namespace gonio::instruments {

// The multi-angle geometry: incidence 45 degrees, aspecular angles measured in the plane of
// incidence from the mirror direction towards the source (ASTM E2194: 15, 25, 45, 75, 110; -15
// past the mirror, as DIN 6175-2 adds).
inline constexpr double kMultiAngleIncidenceDeg = 45.0;
const std::vector<double>& StandardAspecularAngles();

struct MeasureOptions {
  bool gloss = true;       // needs incident theta 20, 60, 85 (and gives the haze)
  bool multiangle = true;  // needs incident theta 45
  bool specular = true;    // the specular colour at every sampled theta in (0, 90)
  client::Observer observer = client::Observer::kTenDegree;
  int samples = 1 << 16;  // per gloss aperture (ApertureReflectance)
};

// The sampled incident thetas (phi 0) that `options` needs, ascending.
std::vector<double> NeededIncidentAngles(const MeasureOptions& options);

struct MultiAngle {
  double incidence_deg = kMultiAngleIncidenceDeg;
  std::vector<double> aspecular_deg;
  std::vector<client::Lab> lab;  // of the reflectance factor pi f at each aspecular angle
  std::string illuminant = "D65";
  std::string observer;  // "10" or "2" (degrees)
};

// The colour an integrating-sphere spectrophotometer reads with the specular component included
// (SCI): CIELAB of the directional-hemispherical reflectance, the whole reflected flux per bin.
// A sphere instrument's di:8 equals 8:di by reciprocity; we read 45:di, at the multi-angle
// instrument's incidence, which the plan already samples. It is the body colour the multi-angle
// angles sample pointwise, integrated over the hemisphere, so a run of a few thousand rays reads it
// to a fraction of a CIELAB unit where the point values scatter by several (a cell holds few rays).
struct Hemispherical {
  double incidence_deg = kMultiAngleIncidenceDeg;
  client::Lab lab;
};

// CIELAB of the reflectance the 20 degree gloss receptor collects at incidence theta.
struct SpecularColour {
  double theta_deg = 0;
  client::Lab lab;
};

// Reflection haze, read with the gloss (it needs incident theta 20, and 60 for ASTM D4039).
struct HazeReadings {
  double e430_20 = 0;           // ASTM E430 Method B, haze units (gloss.h, Haze)
  std::optional<double> d4039;  // ASTM D4039's haze index: gloss at 60 minus gloss at 20, GU
};

struct Readings {
  std::map<std::string, double> gloss;  // "20", "60", "85" in GU
  std::optional<HazeReadings> haze;
  std::optional<MultiAngle> multiangle;
  std::optional<Hemispherical> hemispherical;  // read with the multi-angle colour
  std::optional<double> flop_index;
  std::vector<SpecularColour> specular;
};

// The flop index (X-Rite; ASTM E2194 appendix): 2.69 (L*15 - L*110)^1.11 / (L*45)^0.86, 0 when
// L*15 <= L*110.
double FlopIndex(double l15, double l45, double l110);

// The readings `options` asks for. FAILED_PRECONDITION naming the missing incident angles when
// the database lacks a needed one ("needs incident theta 20, 60 at phi 0, which it lacks (it has
// 0, 30)"); nothing is read then.
absl::StatusOr<Readings> Measure(const storage::BrdfQuery& q, const MeasureOptions& options);

// Mean CIEDE2000 difference over the multi-angle readings (and the specular colours at thetas
// both have), and the largest single one; INVALID_ARGUMENT when `a` and `b` share none.
struct Comparison {
  double mean_delta_e = 0, max_delta_e = 0;
  std::vector<double> multiangle_delta_e;      // per aspecular angle
  std::vector<SpecularColour> specular_pairs;  // theta and the difference (in lab.l)
};
absl::StatusOr<Comparison> Compare(const Readings& a, const Readings& b);

// The readings back from the JSON `gonio measure --json` prints (keys gloss, haze, multiangle,
// hemispherical, flop_index, specular, compare; a null one is absent): a design target.
// INVALID_ARGUMENT naming the field for what is not that format -- not JSON, an unknown key
// ("target: unknown key 'glos'"), a value of the wrong type ("target.multiangle.lab[2]: expected
// [L, a, b]"), lab and aspecular_deg of different lengths, an observer other than "10" or "2", an
// illuminant other than D65, or neither gloss nor multiangle readings ("target: no readings").
absl::StatusOr<Readings> ReadingsFromJson(const std::string& json);

}  // namespace gonio::instruments

#endif  // GONIO_INSTRUMENTS_MEASURE_H_
