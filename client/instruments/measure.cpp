#include "gonio/instruments/measure.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"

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
    absl::StatusOr<double> h = Haze(q);
    if (!h.ok()) return h.status();
    HazeReadings haze{*h, std::nullopt};
    if (r.gloss.count("20") && r.gloss.count("60")) haze.d4039 = r.gloss["60"] - r.gloss["20"];
    r.haze = haze;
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
    absl::StatusOr<storage::Albedo> albedo = q.AlbedoAt(in);
    if (!albedo.ok()) return albedo.status();
    absl::StatusOr<client::Lab> lab =
        client::ReflectanceToLab(bins, albedo->reflectance, options.observer);
    if (!lab.ok()) return lab.status();
    r.hemispherical = Hemispherical{kMultiAngleIncidenceDeg, *lab};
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

namespace {

using google::protobuf::Value;

absl::Status Bad(const std::string& field, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

absl::StatusOr<double> NumberAt(const Value& v, const std::string& field) {
  if (v.kind_case() != Value::kNumberValue) return Bad(field, "expected a number");
  return v.number_value();
}

absl::StatusOr<client::Lab> LabAt(const Value& v, const std::string& field) {
  if (v.kind_case() != Value::kListValue || v.list_value().values_size() != 3) {
    return Bad(field, "expected [L, a, b]");
  }
  double c[3];
  for (int k = 0; k < 3; ++k) {
    absl::StatusOr<double> x = NumberAt(v.list_value().values(k), field);
    if (!x.ok()) return Bad(field, "expected [L, a, b] of numbers");
    c[k] = *x;
  }
  return client::Lab{c[0], c[1], c[2]};
}

absl::Status CheckKeys(const google::protobuf::Struct& s, const std::string& field,
                       const std::vector<std::string>& known) {
  for (const auto& [key, value] : s.fields()) {
    if (std::find(known.begin(), known.end(), key) == known.end()) {
      return Bad(field,
                 absl::StrCat("unknown key '", key, "' (known: ", absl::StrJoin(known, ", "), ")"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Readings> ReadingsFromJson(const std::string& json) {
  Value root;
  if (auto st = google::protobuf::util::JsonStringToMessage(json, &root); !st.ok()) {
    return Bad("target", absl::StrCat("not JSON: ", std::string(st.message())));
  }
  if (root.kind_case() != Value::kStructValue) {
    return Bad("target", "expected a JSON object, as gonio measure --json prints");
  }
  const google::protobuf::Struct& top = root.struct_value();
  if (absl::Status s = CheckKeys(
          top, "target",
          {"gloss", "haze", "multiangle", "hemispherical", "flop_index", "specular", "compare"});
      !s.ok()) {
    return s;
  }
  auto present = [&top](const std::string& key) -> const Value* {
    auto it = top.fields().find(key);
    if (it == top.fields().end() || it->second.kind_case() == Value::kNullValue) return nullptr;
    return &it->second;
  };
  Readings r;
  if (const Value* g = present("gloss")) {
    if (g->kind_case() != Value::kStructValue) return Bad("target.gloss", "expected an object");
    std::vector<std::string> angles;
    for (const GlossGeometry& geometry : StandardGlossGeometries()) {
      angles.push_back(absl::StrCat(geometry.theta_deg));
    }
    if (absl::Status s = CheckKeys(g->struct_value(), "target.gloss", angles); !s.ok()) return s;
    for (const auto& [angle, value] : g->struct_value().fields()) {
      absl::StatusOr<double> gu = NumberAt(value, absl::StrCat("target.gloss.", angle));
      if (!gu.ok()) return gu.status();
      r.gloss[angle] = *gu;
    }
  }
  if (const Value* h = present("haze")) {
    if (h->kind_case() != Value::kStructValue) return Bad("target.haze", "expected an object");
    if (absl::Status s = CheckKeys(h->struct_value(), "target.haze", {"e430_20", "d4039"});
        !s.ok()) {
      return s;
    }
    HazeReadings haze;
    bool any = false;
    for (const auto& [key, value] : h->struct_value().fields()) {
      if (value.kind_case() == Value::kNullValue) continue;
      absl::StatusOr<double> x = NumberAt(value, absl::StrCat("target.haze.", key));
      if (!x.ok()) return x.status();
      if (key == "e430_20") {
        haze.e430_20 = *x;
        any = true;
      } else {
        haze.d4039 = *x;
      }
    }
    if (!any) return Bad("target.haze.e430_20", "expected a number");
    r.haze = haze;
  }
  if (const Value* m = present("multiangle")) {
    if (m->kind_case() != Value::kStructValue) {
      return Bad("target.multiangle", "expected an object");
    }
    const google::protobuf::Struct& ms = m->struct_value();
    if (absl::Status s =
            CheckKeys(ms, "target.multiangle",
                      {"incidence_deg", "aspecular_deg", "lab", "illuminant", "observer"});
        !s.ok()) {
      return s;
    }
    MultiAngle ma;
    auto field = [&ms](const std::string& key) -> const Value* {
      auto it = ms.fields().find(key);
      return it == ms.fields().end() ? nullptr : &it->second;
    };
    if (const Value* v = field("incidence_deg")) {
      absl::StatusOr<double> x = NumberAt(*v, "target.multiangle.incidence_deg");
      if (!x.ok()) return x.status();
      if (*x != kMultiAngleIncidenceDeg) {
        return Bad("target.multiangle.incidence_deg",
                   absl::StrCat(*x, " is not the instrument's ", kMultiAngleIncidenceDeg));
      }
    }
    const Value* asp = field("aspecular_deg");
    const Value* lab = field("lab");
    if (asp == nullptr || asp->kind_case() != Value::kListValue) {
      return Bad("target.multiangle.aspecular_deg", "expected a list of angles");
    }
    if (lab == nullptr || lab->kind_case() != Value::kListValue) {
      return Bad("target.multiangle.lab", "expected a list of [L, a, b]");
    }
    if (asp->list_value().values_size() != lab->list_value().values_size() ||
        asp->list_value().values_size() == 0) {
      return Bad("target.multiangle.lab",
                 absl::StrCat(lab->list_value().values_size(), " colours for ",
                              asp->list_value().values_size(), " aspecular angles"));
    }
    const std::vector<double>& standard = StandardAspecularAngles();
    for (int i = 0; i < asp->list_value().values_size(); ++i) {
      const std::string name = absl::StrCat("target.multiangle.aspecular_deg[", i, "]");
      absl::StatusOr<double> a = NumberAt(asp->list_value().values(i), name);
      if (!a.ok()) return a.status();
      if (std::find(standard.begin(), standard.end(), *a) == standard.end()) {
        return Bad(name, absl::StrCat(*a, " is not one of the instrument's (",
                                      absl::StrJoin(standard, ", "), ")"));
      }
      absl::StatusOr<client::Lab> c =
          LabAt(lab->list_value().values(i), absl::StrCat("target.multiangle.lab[", i, "]"));
      if (!c.ok()) return c.status();
      ma.aspecular_deg.push_back(*a);
      ma.lab.push_back(*c);
    }
    ma.observer = "10";
    if (const Value* v = field("observer")) {
      if (v->kind_case() != Value::kStringValue ||
          (v->string_value() != "10" && v->string_value() != "2")) {
        return Bad("target.multiangle.observer", "expected \"10\" or \"2\" (degrees)");
      }
      ma.observer = v->string_value();
    }
    if (const Value* v = field("illuminant")) {
      if (v->kind_case() != Value::kStringValue || v->string_value() != "D65") {
        return Bad("target.multiangle.illuminant", "only \"D65\" is tabulated");
      }
    }
    r.multiangle = ma;
  }
  if (const Value* h = present("hemispherical")) {
    if (h->kind_case() != Value::kStructValue) {
      return Bad("target.hemispherical", "expected an object");
    }
    const google::protobuf::Struct& hs = h->struct_value();
    if (absl::Status s = CheckKeys(hs, "target.hemispherical", {"incidence_deg", "lab"}); !s.ok()) {
      return s;
    }
    auto it = hs.fields().find("incidence_deg");
    if (it != hs.fields().end()) {
      absl::StatusOr<double> x = NumberAt(it->second, "target.hemispherical.incidence_deg");
      if (!x.ok()) return x.status();
      if (*x != kMultiAngleIncidenceDeg) {
        return Bad("target.hemispherical.incidence_deg",
                   absl::StrCat(*x, " is not the instrument's ", kMultiAngleIncidenceDeg));
      }
    }
    auto il = hs.fields().find("lab");
    if (il == hs.fields().end()) return Bad("target.hemispherical.lab", "expected [L, a, b]");
    absl::StatusOr<client::Lab> c = LabAt(il->second, "target.hemispherical.lab");
    if (!c.ok()) return c.status();
    r.hemispherical = Hemispherical{kMultiAngleIncidenceDeg, *c};
  }
  if (const Value* f = present("flop_index")) {
    absl::StatusOr<double> x = NumberAt(*f, "target.flop_index");
    if (!x.ok()) return x.status();
    r.flop_index = *x;
  }
  if (const Value* s = present("specular")) {
    if (s->kind_case() != Value::kListValue) return Bad("target.specular", "expected a list");
    for (int i = 0; i < s->list_value().values_size(); ++i) {
      const std::string name = absl::StrCat("target.specular[", i, "]");
      const Value& e = s->list_value().values(i);
      if (e.kind_case() != Value::kStructValue) return Bad(name, "expected an object");
      if (absl::Status st = CheckKeys(e.struct_value(), name, {"theta_deg", "lab"}); !st.ok()) {
        return st;
      }
      auto it = e.struct_value().fields().find("theta_deg");
      auto il = e.struct_value().fields().find("lab");
      if (it == e.struct_value().fields().end() || il == e.struct_value().fields().end()) {
        return Bad(name, "expected theta_deg and lab");
      }
      absl::StatusOr<double> t = NumberAt(it->second, name + ".theta_deg");
      if (!t.ok()) return t.status();
      absl::StatusOr<client::Lab> c = LabAt(il->second, name + ".lab");
      if (!c.ok()) return c.status();
      r.specular.push_back({*t, *c});
    }
  }
  if (r.gloss.empty() && !r.multiangle) {
    return Bad("target", "no readings: neither gloss nor multiangle is given");
  }
  return r;
}

}  // namespace gonio::instruments
