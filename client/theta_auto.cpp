#include "gonio/client/theta_auto.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/interpolation_error.h"
#include "gonio/storage/query.h"

namespace gonio::client {
namespace {

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("plan.theta_auto.", field, ": ", what));
}

struct Interval {
  double lo, hi;
  double parent_error;  // of the midpoint that asked for it (sorts the budget's cuts)
};

// A sphere of the samples in `samples` (pointers into the passes' spheres), theta order.
proto::BrdfSphere SphereOf(const proto::BrdfSphere& like,
                           const std::vector<const proto::IncidentSample*>& samples) {
  proto::BrdfSphere s = like;
  s.clear_incident();
  std::vector<const proto::IncidentSample*> sorted = samples;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto* a, const auto* b) {
    return a->incident().theta_deg() < b->incident().theta_deg();
  });
  for (const proto::IncidentSample* p : sorted) *s.add_incident() = *p;
  return s;
}

}  // namespace

proto::ThetaAuto DefaultThetaAuto() {
  proto::ThetaAuto a;
  for (double t : kThetaAutoStart) a.add_start_deg(t);
  a.set_max_angles(kThetaAutoMaxAngles);
  a.set_min_spacing_deg(kThetaAutoMinSpacingDeg);
  return a;
}

absl::Status ValidateThetaAuto(const proto::SamplingPlan& plan) {
  const proto::ThetaAuto& a = plan.theta_auto();
  if (!(plan.target_error() > 0)) {
    return absl::InvalidArgumentError(
        "plan.target_error: --theta auto needs a target error (--target-error E): it adds "
        "angles where the interpolation error exceeds it");
  }
  if (plan.phi_deg_size() > 1) {
    return absl::InvalidArgumentError(
        "plan.phi_deg: --theta auto chooses thetas for one incident azimuth; give at most one "
        "--phi");
  }
  if (a.start_deg_size() < 2) return Invalid("start_deg", "needs at least two angles");
  for (int i = 0; i < a.start_deg_size(); ++i) {
    const double t = a.start_deg(i);
    if (!std::isfinite(t) || t < 0 || t >= 90 || (i > 0 && !(t > a.start_deg(i - 1)))) {
      return Invalid(absl::StrCat("start_deg[", i, "]"),
                     absl::StrCat("need increasing angles in [0, 90), got ", t));
    }
  }
  if (a.max_angles() < uint32_t(a.start_deg_size()) || a.max_angles() > 90) {
    return Invalid("max_angles",
                   absl::StrCat("must be in [", a.start_deg_size(),
                                ", 90] (the start angles to 90), got ", a.max_angles()));
  }
  if (!(a.min_spacing_deg() >= 0.1 && a.min_spacing_deg() <= 45)) {
    return Invalid("min_spacing_deg",
                   absl::StrCat("must be in [0.1, 45] degrees, got ", a.min_spacing_deg()));
  }
  return absl::OkStatus();
}

absl::StatusOr<storage::BrdfDatabase> RunThetaAuto(const proto::SamplingPlan& plan,
                                                   const TracePass& trace,
                                                   const PassReport& report) {
  if (absl::Status s = ValidateThetaAuto(plan); !s.ok()) return s;
  const proto::ThetaAuto& config = plan.theta_auto();
  const double target = plan.target_error();
  const uint64_t seed = proto::WithDefaults(plan).seed();

  // Every pass's database is kept: the samples point into their spheres.
  std::vector<std::unique_ptr<storage::BrdfDatabase>> passes;
  std::vector<const proto::IncidentSample*> samples;
  std::vector<proto::ThetaChoice> choices;
  std::vector<double> thetas(config.start_deg().begin(), config.start_deg().end());
  std::vector<Interval> intervals;  // this pass's parents (pass > 0)

  for (int pass = 0; !thetas.empty(); ++pass) {
    proto::SamplingPlan pass_plan = plan;
    pass_plan.clear_theta_auto();
    pass_plan.clear_theta_choices();
    pass_plan.clear_theta_deg();
    for (double t : thetas) pass_plan.add_theta_deg(t);
    pass_plan.set_seed(pass == 0 ? seed : proto::TaskSeed(seed, 0x80000000u + uint32_t(pass)));
    absl::StatusOr<storage::BrdfDatabase> db = trace(pass_plan, pass);
    if (!db.ok()) return db.status();
    if (db->sphere.incident_size() != int(thetas.size())) {
      return absl::InternalError(absl::StrCat("pass ", pass, ": traced ",
                                              db->sphere.incident_size(), " directions of ",
                                              thetas.size()));
    }
    passes.push_back(std::make_unique<storage::BrdfDatabase>(std::move(*db)));
    const proto::BrdfSphere& traced = passes.back()->sphere;

    if (pass == 0) {
      for (int i = 0; i < traced.incident_size(); ++i) {
        samples.push_back(&traced.incident(i));
        proto::ThetaChoice c;
        c.set_theta_deg(traced.incident(i).incident().theta_deg());
        c.set_outcome("start");
        choices.push_back(c);
      }
      for (size_t i = 0; i + 1 < thetas.size(); ++i) {
        intervals.push_back({thetas[i], thetas[i + 1], 0.0});
      }
      if (report) {
        report(absl::StrCat("pass 0: traced theta ", absl::StrJoin(thetas, ", ")));
      }
    } else {
      // Each midpoint against the interpolation of the samples of the passes before this one.
      absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> before =
          storage::BrdfQuery::Create(SphereOf(traced, samples));
      if (!before.ok()) return before.status();
      std::vector<std::string> said;
      const size_t first_new = choices.size();
      for (size_t k = 0; k < thetas.size(); ++k) {
        const proto::IncidentSample& s = traced.incident(int(k));
        absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> alone =
            storage::BrdfQuery::Create(SphereOf(traced, {&s}));
        if (!alone.ok()) return alone.status();
        absl::StatusOr<storage::InterpolationError> err =
            storage::MeasureInterpolationError(**before, **alone, s.incident());
        if (!err.ok()) return err.status();
        proto::ThetaChoice c;
        c.set_theta_deg(s.incident().theta_deg());
        c.set_pass(uint32_t(pass));
        c.set_lo_deg(intervals[k].lo);
        c.set_hi_deg(intervals[k].hi);
        c.set_error(err->worst());
        c.set_albedo_error(err->albedo);
        c.set_lobe_error(err->lobe);
        // Linear interpolation's error goes as the interval squared: halves whose predicted
        // error, a quarter of this, meets the target are left untraced.
        c.set_outcome(err->worst() <= target                       ? "converged"
                      : err->worst() <= kThetaAutoHalving * target ? "added"
                                                                   : "refine");
        choices.push_back(c);
        said.push_back(absl::StrFormat("%g (%.3g)", c.theta_deg(), c.error()));
      }
      for (size_t k = 0; k < thetas.size(); ++k) samples.push_back(&traced.incident(int(k)));
      if (report) {
        report(absl::StrCat("pass ", pass, ": traced theta (interpolation error) ",
                            absl::StrJoin(said, ", ")));
      }
      // The next pass: both halves of every interval whose midpoint missed the target, the
      // worst first while angles remain; narrower than min_spacing_deg is not halved.
      std::vector<size_t> order;
      for (size_t j = first_new; j < choices.size(); ++j) {
        if (choices[j].outcome() == "refine") order.push_back(j);
      }
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return choices[a].error() > choices[b].error(); });
      intervals.clear();
      for (size_t j : order) {
        proto::ThetaChoice& c = choices[j];
        const double half = 0.5 * (c.hi_deg() - c.lo_deg());
        if (0.5 * half < config.min_spacing_deg() ||
            samples.size() + intervals.size() + 2 > config.max_angles()) {
          c.set_outcome("limit");
          continue;
        }
        intervals.push_back({c.lo_deg(), c.theta_deg(), c.error()});
        intervals.push_back({c.theta_deg(), c.hi_deg(), c.error()});
      }
      std::stable_sort(intervals.begin(), intervals.end(),
                       [](const Interval& a, const Interval& b) { return a.lo < b.lo; });
    }
    thetas.clear();
    for (const Interval& i : intervals) thetas.push_back(0.5 * (i.lo + i.hi));
  }

  storage::BrdfDatabase out;
  out.material = passes.front()->material;
  out.plan = plan;
  out.plan.clear_theta_deg();
  out.sphere = SphereOf(passes.front()->sphere, samples);
  for (const proto::IncidentSample& s : out.sphere.incident()) {
    out.plan.add_theta_deg(s.incident().theta_deg());
  }
  for (const proto::ThetaChoice& c : choices) *out.plan.add_theta_choices() = c;
  return out;
}

}  // namespace gonio::client
