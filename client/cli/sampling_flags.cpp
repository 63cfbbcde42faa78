#include "sampling_flags.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gonio/client/theta_auto.h"
#include "gonio/proto/plan.h"

namespace gonio::client::internal {

absl::StatusOr<double> ParseNumber(const std::string& flag, absl::string_view text) {
  const std::string t(absl::StripAsciiWhitespace(text));
  double v = 0;
  if (t.empty() || !absl::SimpleAtod(t, &v)) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": '", t, "' is not a number"));
  }
  return v;
}

absl::StatusOr<uint64_t> ParseCount(const std::string& flag, const std::string& text) {
  const std::string t(absl::StripAsciiWhitespace(text));
  uint64_t v = 0;
  if (!t.empty() && t[0] != '-' && t[0] != '+' && absl::SimpleAtoi(t, &v)) return v;
  // Scientific notation for a whole number ("1e9", "2.5e5"): what a user types for many rays.
  double d = 0;
  if (!t.empty() && t[0] != '-' && absl::SimpleAtod(t, &d) && std::isfinite(d) && d >= 0 &&
      d == std::floor(d) && d < 18446744073709551616.0) {
    return static_cast<uint64_t>(d);
  }
  return absl::InvalidArgumentError(
      absl::StrCat(flag, ": '", t, "' is not a non-negative whole number (e.g. 20000 or 2e4)"));
}

absl::StatusOr<std::vector<double>> ParseList(const std::string& flag, const std::string& text) {
  std::vector<double> out;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    absl::StatusOr<double> v = ParseNumber(flag, part);
    if (!v.ok()) return v.status();
    out.push_back(*v);
  }
  return out;
}

absl::StatusOr<proto::Direction> ParseDirection(const std::string& flag, const std::string& text) {
  absl::StatusOr<std::vector<double>> v = ParseList(flag, text);
  if (!v.ok()) return v.status();
  if (v->size() != 2) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": expected THETA,PHI in degrees, got '", text, "'"));
  }
  proto::Direction d;
  d.set_theta_deg((*v)[0]);
  d.set_phi_deg((*v)[1]);
  return d;
}

void AddSamplingFlags(CLI::App* cmd, SamplingFlags* f) {
  f->theta_opt =
      cmd->add_option("--theta", f->theta,
                      "incident polar angles, degrees, comma separated (default 0); or auto "
                      "(with --target-error): from 0,30,60,85, halve the intervals whose "
                      "midpoint's interpolation error exceeds E, in passes (`gonio info` says "
                      "why each angle is there)")
          ->type_name("LIST|auto");
  f->theta_max_angles_opt =
      cmd->add_option("--theta-max-angles", f->theta_max_angles,
                      absl::StrCat("--theta auto: at most N incident angles in all (default ",
                                   kThetaAutoMaxAngles, ")"))
          ->type_name("N");
  f->theta_min_spacing_opt =
      cmd->add_option("--theta-min-spacing", f->theta_min_spacing,
                      absl::StrCat("--theta auto: no two angles closer than about DEG (an "
                                   "interval is halved only if its halves' midpoints stay DEG "
                                   "apart; default ",
                                   kThetaAutoMinSpacingDeg, ")"))
          ->type_name("DEG");
  f->phi_opt =
      cmd->add_option("--phi", f->phi, "incident azimuths, degrees, comma separated (default 0)")
          ->type_name("LIST");
  f->rays_opt = cmd->add_option("--rays", f->rays,
                                absl::StrCat("rays per incident direction (default ",
                                             proto::kDefaultRays, ")"))
                    ->type_name("N");
  f->target_error_opt =
      cmd->add_option("--target-error", f->target_error,
                      "trace each incident direction in rounds (--rays rounded up to a multiple of "
                      "1024, then doubled, at most 6 times) until the relative standard error of "
                      "its albedo per bin and of the records carrying half its flux is at most E "
                      "(e.g. 0.05); `gonio info` shows the error reached and the rays used")
          ->type_name("E");
  f->wavelengths_opt = cmd->add_option("--wavelengths", f->wavelengths,
                                       absl::StrCat("equal spectral bins over 380-780 nm (default ",
                                                    proto::kDefaultWavelengths, ")"))
                           ->type_name("N");
  f->seed_opt =
      cmd->add_option("--seed", f->seed, "random seed (default: a fixed seed, so two runs agree)")
          ->type_name("S");
  f->orientation_opt =
      cmd->add_option("--orientation", f->orientation,
                      "averaged: each ray meets the sample turned by a random azimuth, the BRDF "
                      "of the isotropic material (the default, whatever --phi); fixed: the tile as "
                      "placed, one realisation, which queries do not turn as if isotropic")
          ->type_name("averaged|fixed");
  f->branching_opt =
      cmd->add_option(
             "--branching", f->branching,
             "roulette (default): one path per ray inside the paint (Russian roulette, exact "
             "in expectation), splitting where light meets the surface from outside and once "
             "where a pigment sphere would absorb some bins far more than others; "
             "split: a scattered ray also splits at its first 8 events and first platelet "
             "(the tracer before issue 9) -- no less noise per CPU second in any bin, at 3 to "
             "20 times the cost per ray")
          ->type_name("roulette|split");
  cmd->add_flag("--polarimetric", f->polarimetric,
                "records also store each cell's Mueller matrix per bin (4x4, frames s/p of the "
                "planes of incidence and exit; `gonio eval --mueller`)");
}

absl::StatusOr<proto::SamplingPlan> BuildPlan(const SamplingFlags& f) {
  proto::SamplingPlan plan;
  const bool theta_auto =
      f.theta_opt->count() && absl::AsciiStrToLower(absl::StripAsciiWhitespace(f.theta)) == "auto";
  if (theta_auto) {
    *plan.mutable_theta_auto() = DefaultThetaAuto();
    if (f.theta_max_angles_opt->count()) {
      absl::StatusOr<uint64_t> v = ParseCount("--theta-max-angles", f.theta_max_angles);
      if (!v.ok()) return v.status();
      plan.mutable_theta_auto()->set_max_angles(
          static_cast<uint32_t>(std::min<uint64_t>(*v, UINT32_MAX)));
    }
    if (f.theta_min_spacing_opt->count()) {
      absl::StatusOr<double> v = ParseNumber("--theta-min-spacing", f.theta_min_spacing);
      if (!v.ok()) return v.status();
      plan.mutable_theta_auto()->set_min_spacing_deg(*v);
    }
  } else if (f.theta_max_angles_opt->count() || f.theta_min_spacing_opt->count()) {
    return absl::InvalidArgumentError(
        absl::StrCat(f.theta_max_angles_opt->count() ? "--theta-max-angles" : "--theta-min-spacing",
                     ": only with --theta auto"));
  } else if (f.theta_opt->count()) {
    absl::StatusOr<std::vector<double>> v = ParseList("--theta", f.theta);
    if (!v.ok()) return v.status();
    for (double t : *v) plan.add_theta_deg(t);
  }
  if (f.phi_opt->count()) {
    absl::StatusOr<std::vector<double>> v = ParseList("--phi", f.phi);
    if (!v.ok()) return v.status();
    for (double p : *v) plan.add_phi_deg(p);
  }
  if (f.rays_opt->count()) {
    absl::StatusOr<uint64_t> v = ParseCount("--rays", f.rays);
    if (!v.ok()) return v.status();
    plan.set_rays(*v);
  }
  if (f.target_error_opt->count()) {
    absl::StatusOr<double> v = ParseNumber("--target-error", f.target_error);
    if (!v.ok()) return v.status();
    plan.set_target_error(*v);  // ValidatePlan below names plan.target_error when out of range
  }
  if (f.wavelengths_opt->count()) {
    absl::StatusOr<uint64_t> v = ParseCount("--wavelengths", f.wavelengths);
    if (!v.ok()) return v.status();
    // Larger than any valid count, so ValidatePlan names plan.wavelengths instead of wrapping.
    plan.set_wavelengths(static_cast<uint32_t>(std::min<uint64_t>(*v, UINT32_MAX)));
  }
  if (f.seed_opt->count()) {
    absl::StatusOr<uint64_t> v = ParseCount("--seed", f.seed);
    if (!v.ok()) return v.status();
    plan.set_seed(*v);
  }
  if (f.orientation_opt->count()) {
    const std::string o = absl::AsciiStrToLower(absl::StripAsciiWhitespace(f.orientation));
    if (o != "averaged" && o != "fixed") {
      return absl::InvalidArgumentError(
          absl::StrCat("--orientation: '", f.orientation, "' is neither averaged nor fixed"));
    }
    plan.set_azimuth_average(o == "averaged");
  }
  if (f.branching_opt->count()) {
    const std::string b = absl::AsciiStrToLower(absl::StripAsciiWhitespace(f.branching));
    if (b != "split" && b != "roulette") {
      return absl::InvalidArgumentError(
          absl::StrCat("--branching: '", f.branching, "' is neither split nor roulette"));
    }
    // sampling.proto, fields 15-17: roulette is the default tree, split the one before issue 9
    // (time_to_accuracy_bench's "today"). Both explicit, so a plan says which it ran.
    const bool split = b == "split";
    plan.set_scatter_splits(split ? 8 : 0);
    plan.set_surface_splits(!split);
    plan.set_platelet_splits(split ? 1 : 0);
    // Field 24 (issue 31): the split tree takes no spectral splits; roulette leaves it unset,
    // the default tree's (sampling.proto).
    if (split) plan.set_spectral_splits(0);
  }
  if (f.polarimetric) plan.set_polarimetric(true);
  if (theta_auto) {
    if (absl::Status s = ValidateThetaAuto(plan); !s.ok()) return s;
    // What each pass sends: the start angles stand for the thetas in the check below.
    proto::SamplingPlan first = plan;
    first.clear_theta_auto();
    for (double t : plan.theta_auto().start_deg()) first.add_theta_deg(t);
    if (absl::Status s = proto::ValidatePlan(proto::WithDefaults(first)); !s.ok()) return s;
    return plan;
  }
  // The coordinator checks again; this spares a round trip and names the flag's field.
  if (absl::Status s = proto::ValidatePlan(proto::WithDefaults(plan)); !s.ok()) return s;
  return plan;
}

}  // namespace gonio::client::internal
