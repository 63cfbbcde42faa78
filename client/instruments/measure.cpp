#include "gonio/instruments/measure.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"

namespace gonio::instruments {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<proto::WavelengthBin> BinsOf(const storage::BrdfQuery& q) {
  proto::SamplingPlan p;
  p.set_wavelengths(uint32_t(q.bins()));
  p.set_min_nm(q.sphere().min_nm());
  p.set_max_nm(q.sphere().max_nm());
  return proto::WavelengthBins(p);
}

std::vector<double> SampledThetas(const storage::BrdfQuery& q) {
  std::vector<double> t;
  for (const proto::IncidentSample& s : q.sphere().incident()) {
    const double theta = s.incident().theta_deg();
    if (std::find(t.begin(), t.end(), theta) == t.end()) t.push_back(theta);
  }
  std::sort(t.begin(), t.end());
  return t;
}

// The outgoing direction at aspecular angle `a` for incidence theta_i in the plane phi 0:
// measured from the mirror (theta_i, phi 180) towards the source, so a = theta_i is the normal
// and a > theta_i lies on the source's side.
Vec3 AspecularDirection(double theta_i_deg, double a_deg) {
  const double polar = (theta_i_deg - a_deg) * kPi / 180.0;  // > 0: mirror side (phi 180)
  return {-std::sin(polar), 0.0, std::cos(polar)};
}

}  // namespace

const std::vector<double>& StandardAspecularAngles() {
  static const std::vector<double> kAngles = {-15, 15, 25, 45, 75, 110};
  return kAngles;
}

std::vector<double> NeededIncidentAngles(const MeasureOptions& options) {
  std::vector<double> t;
  if (options.gloss) {
    for (const GlossGeometry& g : StandardGlossGeometries()) t.push_back(g.theta_deg);
  }
  if (options.multiangle) t.push_back(kMultiAngleIncidenceDeg);
  std::sort(t.begin(), t.end());
  return t;
}

double FlopIndex(double l15, double l45, double l110) {
  if (!(l15 > l110) || !(l45 > 0)) return 0.0;
  return 2.69 * std::pow(l15 - l110, 1.11) / std::pow(l45, 0.86);
}

absl::StatusOr<Readings> Measure(const storage::BrdfQuery& q, const MeasureOptions& options) {
  std::vector<double> missing;
  for (double t : NeededIncidentAngles(options)) {
    if (!storage::FindIncident(q.sphere(), t, 0.0).ok()) missing.push_back(t);
  }
  if (!missing.empty()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the readings need incident theta ", absl::StrJoin(NeededIncidentAngles(options), ", "),
        " degrees at phi 0; the database lacks ", absl::StrJoin(missing, ", "), " (it has theta ",
        absl::StrJoin(SampledThetas(q), ", "), "): run it with --theta ",
        absl::StrJoin(NeededIncidentAngles(options), ",")));
  }
  const std::vector<proto::WavelengthBin> bins = BinsOf(q);
  Readings r;
  if (options.gloss) {
    for (const GlossGeometry& g : StandardGlossGeometries()) {
      absl::StatusOr<double> gu = Gloss(q, g, options.samples);
      if (!gu.ok()) return gu.status();
      r.gloss[absl::StrCat(g.theta_deg)] = *gu;
    }
  }
  if (options.multiangle) {
    MultiAngle m;
    m.observer = options.observer == client::Observer::kTenDegree ? "10" : "2";
    const double t = kMultiAngleIncidenceDeg * kPi / 180.0;
    const Vec3 in(std::sin(t), 0.0, std::cos(t));
    std::vector<double> f(q.bins());
    for (double a : StandardAspecularAngles()) {
      absl::Status s = q.Evaluate(in, AspecularDirection(kMultiAngleIncidenceDeg, a), f.data());
      if (!s.ok()) return s;
      for (double& v : f) v *= kPi;  // reflectance factor (ASTM E2194): pi f
      absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(bins, f, options.observer);
      if (!lab.ok()) return lab.status();
      m.aspecular_deg.push_back(a);
      m.lab.push_back(*lab);
    }
    auto l_at = [&m](double a) {
      const auto it = std::find(m.aspecular_deg.begin(), m.aspecular_deg.end(), a);
      return m.lab[it - m.aspecular_deg.begin()].l;
    };
    r.flop_index = FlopIndex(l_at(15), l_at(45), l_at(110));
    r.multiangle = m;
  }
  if (options.specular) {
    const GlossGeometry& g20 = StandardGlossGeometries()[0];
    for (double theta : SampledThetas(q)) {
      if (!(theta >= 0 && theta < 90) || !storage::FindIncident(q.sphere(), theta, 0).ok()) {
        continue;
      }
      GlossGeometry g = g20;
      g.theta_deg = theta;
      absl::StatusOr<std::vector<double>> spec = ApertureReflectance(q, g, options.samples);
      if (!spec.ok()) return spec.status();
      absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(bins, *spec, options.observer);
      if (!lab.ok()) return lab.status();
      r.specular.push_back({theta, *lab});
    }
  }
  return r;
}

absl::StatusOr<Comparison> Compare(const Readings& a, const Readings& b) {
  Comparison c;
  std::vector<double> all;
  if (a.multiangle && b.multiangle && a.multiangle->lab.size() == b.multiangle->lab.size()) {
    for (size_t i = 0; i < a.multiangle->lab.size(); ++i) {
      c.multiangle_delta_e.push_back(
          client::DeltaE2000(a.multiangle->lab[i], b.multiangle->lab[i]));
      all.push_back(c.multiangle_delta_e.back());
    }
  }
  for (const SpecularColour& sa : a.specular) {
    for (const SpecularColour& sb : b.specular) {
      if (sa.theta_deg != sb.theta_deg) continue;
      const double d = client::DeltaE2000(sa.lab, sb.lab);
      c.specular_pairs.push_back({sa.theta_deg, client::Lab{d, 0, 0}});
      all.push_back(d);
    }
  }
  if (all.empty()) {
    return absl::InvalidArgumentError(
        "--compare: the two databases share no multi-angle or specular colour reading");
  }
  for (double d : all) {
    c.mean_delta_e += d / all.size();
    c.max_delta_e = std::max(c.max_delta_e, d);
  }
  return c;
}

}  // namespace gonio::instruments
