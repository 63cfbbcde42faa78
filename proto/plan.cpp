#include "gonio/proto/plan.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"

namespace gonio::proto {
namespace {
constexpr double kMinWavelengthNm = 1.0;  // shortest min_nm
constexpr double kMinBinWidthNm = 1e-3;   // narrowest wavelength bin
absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("plan.", field, ": ", what));
}
uint64_t Mix(uint64_t z) {  // SplitMix64 finaliser (Steele, Lea and Flood 2014)
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

uint64_t TargetErrorRays(const SamplingPlan& plan, uint32_t doublings) {
  const uint64_t first =
      (plan.rays() + kTargetErrorRoundRays - 1) / kTargetErrorRoundRays * kTargetErrorRoundRays;
  return first << std::min<uint32_t>(doublings, 40);
}

bool AveragesOrientation(const SamplingPlan& plan) {
  return plan.has_azimuth_average() ? plan.azimuth_average() : true;
}

bool LegacyAveragesOrientation(const SamplingPlan& plan) {
  return plan.has_azimuth_average() ? plan.azimuth_average() : plan.phi_deg_size() <= 1;
}

Orientation OrientationOf(const Material& material, const SamplingPlan& plan) {
  if (IsFlatLayerStack(material)) return ORIENTATION_FLAT;
  return AveragesOrientation(plan) ? ORIENTATION_AVERAGED : ORIENTATION_FIXED;
}

SamplingPlan WithDefaults(const SamplingPlan& in) {
  SamplingPlan p = in;
  if (p.theta_deg_size() == 0) p.add_theta_deg(0.0);
  if (p.phi_deg_size() == 0) p.add_phi_deg(0.0);
  if (!p.has_rays()) p.set_rays(kDefaultRays);
  if (!p.has_wavelengths()) p.set_wavelengths(kDefaultWavelengths);
  if (!p.has_min_nm()) p.set_min_nm(kDefaultMinNm);
  if (!p.has_max_nm()) p.set_max_nm(kDefaultMaxNm);
  if (p.seed() == 0) p.set_seed(kDefaultSeed);
  if (p.power_threshold() == 0) p.set_power_threshold(kDefaultPowerThreshold);
  if (p.max_depth() == 0) p.set_max_depth(kDefaultMaxDepth);
  return p;
}

absl::Status ValidatePlan(const SamplingPlan& p, const PlanLimits& limits) {
  // In 64 bits: 32768 x 65536 wraps an int negative (issue 13, B1).
  const int64_t directions = int64_t(p.theta_deg_size()) * std::max<int64_t>(1, p.phi_deg_size());
  const int64_t max_directions = std::min<int64_t>(limits.max_directions, kMaxDirections);
  if (directions > max_directions) {
    return Invalid(
        "theta_deg",
        absl::StrCat("at most ", max_directions, " incident directions (theta x phi), got ",
                     p.theta_deg_size(), " x ", p.phi_deg_size(), " = ", directions));
  }
  for (int i = 0; i < p.theta_deg_size(); ++i) {
    const double t = p.theta_deg(i);
    if (!std::isfinite(t) || t < 0 || t >= 90) {
      return Invalid(absl::StrCat("theta_deg[", i, "]"),
                     absl::StrCat("incident theta must be in [0, 90) degrees, got ", t));
    }
    for (int j = 0; j < i; ++j) {
      if (p.theta_deg(j) == t) {
        return Invalid(absl::StrCat("theta_deg[", i, "]"), absl::StrCat("duplicate ", t));
      }
    }
  }
  for (int i = 0; i < p.phi_deg_size(); ++i) {
    const double f = p.phi_deg(i);
    if (!std::isfinite(f) || f < -360 || f > 360) {
      return Invalid(absl::StrCat("phi_deg[", i, "]"),
                     absl::StrCat("must be in [-360, 360] degrees, got ", f));
    }
    for (int j = 0; j < i; ++j) {
      if (p.phi_deg(j) == f) {
        return Invalid(absl::StrCat("phi_deg[", i, "]"), absl::StrCat("duplicate ", f));
      }
    }
  }
  const uint64_t max_rays = std::min<uint64_t>(limits.max_rays, kMaxRays);
  if (p.rays() < 1 || p.rays() > max_rays) {
    return Invalid("rays", absl::StrCat("must be in [1, ", max_rays, "], got ", p.rays()));
  }
  if (p.wavelengths() < 1 || p.wavelengths() > kMaxWavelengths) {
    return Invalid("wavelengths",
                   absl::StrCat("must be in [1, ", kMaxWavelengths, "], got ", p.wavelengths()));
  }
  // Found by the plan fuzzer (tests/fuzz, issue 13): 0 < min_nm let a 1e-320 nm band through,
  // whose bins have infinite wavenumbers, and a band a few ulps wide has bins with lo == hi.
  if (!(p.min_nm() >= kMinWavelengthNm && p.max_nm() > p.min_nm() && p.max_nm() < 1e5)) {
    return Invalid("min_nm",
                   absl::StrCat("need ", kMinWavelengthNm, " <= min_nm < max_nm < 100000 nm, got [",
                                p.min_nm(), ", ", p.max_nm(), "]"));
  }
  if (!((p.max_nm() - p.min_nm()) / p.wavelengths() >= kMinBinWidthNm)) {
    return Invalid("wavelengths",
                   absl::StrCat(p.wavelengths(), " bins over [", p.min_nm(), ", ", p.max_nm(),
                                "] nm are narrower than ", kMinBinWidthNm, " nm"));
  }
  if (!(p.subdivision_tolerance() >= 0 && std::isfinite(p.subdivision_tolerance()))) {
    return Invalid("subdivision_tolerance", "must be >= 0");
  }
  if (p.max_level() > kMaxLevelCap) {
    return Invalid("max_level", absl::StrCat("at most ", kMaxLevelCap, ", got ", p.max_level()));
  }
  if (!(p.power_threshold() > 0 && p.power_threshold() < 1)) {
    return Invalid("power_threshold", absl::StrCat("must be in (0, 1), got ", p.power_threshold()));
  }
  if (p.max_depth() > 10000) return Invalid("max_depth", "at most 10000");
  if (p.scatter_splits() > kMaxScatterSplits) {
    return Invalid("scatter_splits",
                   absl::StrCat("at most ", kMaxScatterSplits, ", got ", p.scatter_splits()));
  }
  if (!std::isfinite(p.target_error()) || p.target_error() < 0 || p.target_error() >= 1) {
    return Invalid(
        "target_error",
        absl::StrCat("must be in [0, 1) (a relative error; 0: off), got ", p.target_error()));
  }
  if (p.target_error() > 0 && TargetErrorRays(p, kTargetErrorMaxDoublings) > max_rays) {
    return Invalid("target_error",
                   absl::StrCat("rays ", p.rays(), " may double ", kTargetErrorMaxDoublings,
                                " times to ", TargetErrorRays(p, kTargetErrorMaxDoublings),
                                ", past the limit of ", max_rays));
  }
  if (p.spectral_splits() > kMaxScatterSplits) {
    return Invalid("spectral_splits",
                   absl::StrCat("at most ", kMaxScatterSplits, ", got ", p.spectral_splits()));
  }
  if (p.platelet_splits() > kMaxScatterSplits) {
    return Invalid("platelet_splits",
                   absl::StrCat("at most ", kMaxScatterSplits, ", got ", p.platelet_splits()));
  }
  return absl::OkStatus();
}

std::vector<Direction> IncidentDirections(const SamplingPlan& p) {
  std::vector<Direction> out;
  const int nphi = std::max(1, p.phi_deg_size());
  for (double t : p.theta_deg()) {
    for (int j = 0; j < nphi; ++j) {
      Direction d;
      d.set_theta_deg(t);
      d.set_phi_deg(p.phi_deg_size() ? p.phi_deg(j) : 0.0);
      out.push_back(d);
    }
  }
  return out;
}

uint64_t IncidentDirectionCount(const SamplingPlan& p) {
  return uint64_t(p.theta_deg_size()) * uint64_t(std::max(1, p.phi_deg_size()));
}

Direction IncidentDirection(const SamplingPlan& p, uint64_t i) {
  const uint64_t nphi = uint64_t(std::max(1, p.phi_deg_size()));
  Direction d;
  d.set_theta_deg(p.theta_deg(int(i / nphi)));
  d.set_phi_deg(p.phi_deg_size() ? p.phi_deg(int(i % nphi)) : 0.0);
  return d;
}

std::vector<WavelengthBin> WavelengthBins(const SamplingPlan& p) {
  std::vector<WavelengthBin> bins(p.wavelengths());
  const double w = (p.max_nm() - p.min_nm()) / p.wavelengths();
  for (uint32_t i = 0; i < p.wavelengths(); ++i) {
    bins[i].lo_nm = p.min_nm() + i * w;
    bins[i].hi_nm = p.min_nm() + (i + 1) * w;
    bins[i].center_nm = p.min_nm() + (i + 0.5) * w;
  }
  return bins;
}

uint64_t TaskSeed(uint64_t job_seed, uint32_t task_index) {
  return Mix(Mix(job_seed) ^ (0x9e3779b97f4a7c15ULL * (uint64_t(task_index) + 1)));
}
uint64_t RaySeed(uint64_t task_seed, uint64_t ray_index) {
  return Mix(task_seed ^ Mix(ray_index + 0x632be59bd9b4e019ULL));
}

}  // namespace gonio::proto
