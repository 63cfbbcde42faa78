#include "measure_command.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gonio/client/remote.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "json_output.h"
#include "json_writer.h"
#include "plot_command.h"

namespace gonio::client::internal {
namespace {

struct MeasureFlags {
  std::string db, job, compare, observer = "10", only;
  std::string coordinator = DefaultCoordinator();
  int samples = 1 << 16;
  bool json = false;
};

std::string LabJson(const Lab& c) { return JsonNumbers({c.l, c.a, c.b}); }

absl::StatusOr<instruments::Readings> ReadDatabase(const std::string& path,
                                                   const instruments::MeasureOptions& options) {
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(db->sphere);
  if (!q.ok())
    return absl::Status(q.status().code(), absl::StrCat(path, ": ", q.status().message()));
  absl::StatusOr<instruments::Readings> r = instruments::Measure(**q, options);
  if (!r.ok())
    return absl::Status(r.status().code(), absl::StrCat(path, ": ", r.status().message()));
  return r;
}

void PrintReadings(const std::string& name, const instruments::Readings& r) {
  std::printf("%s\n", name.c_str());
  if (!r.gloss.empty()) {
    std::printf("gloss (ISO 2813, GU)   ");
    for (const auto& [angle, gu] : r.gloss) std::printf("  %s deg %7.2f", angle.c_str(), gu);
    std::printf("\n");
  }
  if (r.haze) {
    std::printf("haze (ASTM E430 B, 20 deg) %.2f HU", r.haze->e430_20);
    if (r.haze->d4039) std::printf("   haze index (ASTM D4039: G60 - G20) %.2f", *r.haze->d4039);
    std::printf("\n");
  }
  if (r.multiangle) {
    std::printf("multi-angle CIELAB (D65, %s deg observer), incidence %g deg:\n",
                r.multiangle->observer.c_str(), r.multiangle->incidence_deg);
    std::printf("  %10s  %8s  %8s  %8s\n", "aspecular", "L*", "a*", "b*");
    for (size_t i = 0; i < r.multiangle->lab.size(); ++i) {
      const Lab& c = r.multiangle->lab[i];
      std::printf("  %10g  %8.2f  %8.2f  %8.2f\n", r.multiangle->aspecular_deg[i], c.l, c.a, c.b);
    }
  }
  if (r.hemispherical) {
    const Lab& c = r.hemispherical->lab;
    std::printf("hemispherical (SCI) CIELAB at %g deg   %8.2f  %8.2f  %8.2f\n",
                r.hemispherical->incidence_deg, c.l, c.a, c.b);
  }
  if (r.flop_index) std::printf("flop index             %.2f\n", *r.flop_index);
  if (!r.specular.empty()) {
    std::printf("specular colour (20 deg gloss receptor):\n");
    std::printf("  %10s  %8s  %8s  %8s\n", "theta", "L*", "a*", "b*");
    for (const instruments::SpecularColour& s : r.specular) {
      std::printf("  %10g  %8.2f  %8.2f  %8.2f\n", s.theta_deg, s.lab.l, s.lab.a, s.lab.b);
    }
  }
}

absl::Status RunMeasure(MeasureFlags f) {
  if (f.db.empty() == f.job.empty()) {
    return absl::InvalidArgumentError("measure: give either a database file DB or --job ID");
  }
  instruments::MeasureOptions options;
  if (f.observer == "10") {
    options.observer = Observer::kTenDegree;
  } else if (f.observer == "2") {
    options.observer = Observer::kTwoDegree;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--observer: '", f.observer, "' is not 10 or 2 (degrees)"));
  }
  if (f.samples < 1 || f.samples > (1 << 24)) {
    return absl::InvalidArgumentError("--samples: must be in [1, 16777216]");
  }
  options.samples = f.samples;
  if (!f.only.empty()) {
    options.gloss = options.multiangle = options.specular = false;
    for (absl::string_view part : absl::StrSplit(f.only, ',')) {
      if (part == "gloss") {
        options.gloss = true;
      } else if (part == "colour" || part == "color" || part == "multiangle") {
        options.multiangle = true;
      } else if (part == "specular") {
        options.specular = true;
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat("--only: '", part, "' is not one of gloss, multiangle, specular",
                         part == "haze" ? " (haze is read with the gloss: --only gloss)" : ""));
      }
    }
  }
  if (!f.job.empty()) {
    absl::StatusOr<std::string> fetched = FetchJobDatabase(f.coordinator, f.job);
    if (!fetched.ok()) return fetched.status();
    f.db = *fetched;
  }
  absl::StatusOr<instruments::Readings> r = ReadDatabase(f.db, options);
  if (!r.ok()) return r.status();
  std::optional<instruments::Comparison> cmp;
  if (!f.compare.empty()) {
    absl::StatusOr<instruments::Readings> other = ReadDatabase(f.compare, options);
    if (!other.ok()) return other.status();
    absl::StatusOr<instruments::Comparison> c = instruments::Compare(*r, *other);
    if (!c.ok()) return c.status();
    cmp = *c;
  }
  if (f.json) {
    std::string json = ReadingsJson(*r);
    if (cmp) {
      json.pop_back();  // the closing brace: append the comparison's keys
      json += absl::StrCat(", \"compare\": ",
                           JsonObject()
                               .String("database", f.compare)
                               .Number("mean_delta_e2000", cmp->mean_delta_e)
                               .Number("max_delta_e2000", cmp->max_delta_e)
                               .Numbers("multiangle_delta_e2000", cmp->multiangle_delta_e)
                               .str(),
                           "}");
    }
    EmitJson(json);
  } else {
    PrintReadings(f.db, *r);
    if (cmp) {
      std::printf("against %s: CIEDE2000 mean %.3f, max %.3f\n", f.compare.c_str(),
                  cmp->mean_delta_e, cmp->max_delta_e);
    }
  }
  return absl::OkStatus();
}

}  // namespace

std::string ReadingsJson(const instruments::Readings& r) {
  JsonObject o;
  if (r.gloss.empty()) {
    o.Raw("gloss", "null");
  } else {
    JsonObject g;
    for (const auto& [angle, gu] : r.gloss) g.Number(angle, gu);
    o.Raw("gloss", g.str());
  }
  if (r.haze) {
    o.Raw("haze", JsonObject()
                      .Number("e430_20", r.haze->e430_20)
                      .Raw("d4039", r.haze->d4039 ? JsonNumber(*r.haze->d4039) : "null")
                      .str());
  } else {
    o.Raw("haze", "null");
  }
  if (r.multiangle) {
    std::vector<std::string> labs;
    for (const Lab& c : r.multiangle->lab) labs.push_back(LabJson(c));
    o.Raw("multiangle", JsonObject()
                            .Number("incidence_deg", r.multiangle->incidence_deg)
                            .Numbers("aspecular_deg", r.multiangle->aspecular_deg)
                            .Raw("lab", JsonArray(labs))
                            .String("illuminant", r.multiangle->illuminant)
                            .String("observer", r.multiangle->observer)
                            .str());
  } else {
    o.Raw("multiangle", "null");
  }
  if (r.hemispherical) {
    o.Raw("hemispherical", JsonObject()
                               .Number("incidence_deg", r.hemispherical->incidence_deg)
                               .Raw("lab", LabJson(r.hemispherical->lab))
                               .str());
  } else {
    o.Raw("hemispherical", "null");
  }
  o.Raw("flop_index", r.flop_index ? JsonNumber(*r.flop_index) : "null");
  std::vector<std::string> spec;
  for (const instruments::SpecularColour& s : r.specular) {
    spec.push_back(JsonObject().Number("theta_deg", s.theta_deg).Raw("lab", LabJson(s.lab)).str());
  }
  o.Raw("specular", JsonArray(spec));
  return o.str();
}

void AddMeasureCommand(CLI::App* app,
                       const std::function<void(std::function<absl::Status()>)>& select) {
  auto f = std::make_shared<MeasureFlags>();
  CLI::App* cmd = app->add_subcommand(
      "measure",
      "instrument readings of a database, integrated over each instrument's apertures: specular "
      "gloss in GU at 20, 60 and 85 degrees (ISO 2813 / ASTM D523, relative to black glass of n "
      "1.567 by the same Fresnel code), reflection haze (ASTM E430 method B's windows 1.9 "
      "degrees either side of the 20 degree mirror direction, and ASTM D4039's G60 - G20), "
      "multi-angle CIELAB of pi f at 45 degrees incidence and "
      "aspecular -15, 15, 25, 45, 75, 110 (ASTM E2194; D65), the flop index, and the colour of "
      "the specular reflection at each sampled theta. Needs incident theta 20, 45, 60, 85 at phi "
      "0 (gonio run MATERIAL --theta 20,45,60,85)");
  cmd->add_option("DB", f->db, "BRDF database file (or --job)");
  cmd->add_option("--job", f->job,
                  "measure a finished job's database, fetched from the coordinator")
      ->type_name("ID");
  cmd->add_option("--coordinator", f->coordinator,
                  "coordinator address (default: $GONIO_COORDINATOR, then localhost:50051)")
      ->type_name("ADDR");
  cmd->add_option("--compare", f->compare,
                  "a second database: CIEDE2000 (Sharma et al. 2005) between the two, per "
                  "multi-angle reading and specular colour")
      ->type_name("DB2");
  cmd->add_option("--observer", f->observer, "CIE standard observer: 10 (default) or 2 degrees")
      ->type_name("10|2");
  cmd->add_option("--only", f->only,
                  "take only these readings: gloss (with the haze), multiangle, specular (comma "
                  "separated); "
                  "then only their angles are needed")
      ->type_name("LIST");
  cmd->add_option("--samples", f->samples, "importance samples per gloss aperture (default 65536)")
      ->type_name("N");
  cmd->add_flag(
      "--json", f->json,
      "print JSON: gloss {\"20\",\"60\",\"85\"}, haze {e430_20, d4039}, multiangle {incidence_deg, "
      "aspecular_deg, lab, illuminant, observer}, flop_index, specular");
  cmd->footer(
      "Examples:\n"
      "  gonio run paint-rough-3 --theta 20,45,60,85 -o paint.db && gonio measure paint.db\n"
      "  gonio measure paint.db --compare other.db --json   # CIEDE2000 per angle");
  cmd->callback([f, select] { select([f] { return RunMeasure(*f); }); });
}

}  // namespace gonio::client::internal
