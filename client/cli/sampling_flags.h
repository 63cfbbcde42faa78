// Command-line values: numbers, lists, directions, and the sampling flags of run and submit.
#ifndef GONIO_CLIENT_SAMPLING_FLAGS_H_
#define GONIO_CLIENT_SAMPLING_FLAGS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/sampling.pb.h"

namespace gonio::client::internal {

// Each parser's INVALID_ARGUMENT names the flag: "--theta: 'x' is not a number".
absl::StatusOr<double> ParseNumber(const std::string& flag, absl::string_view text);
absl::StatusOr<uint64_t> ParseCount(const std::string& flag, const std::string& text);
// "0,30,60" -> {0, 30, 60}.
absl::StatusOr<std::vector<double>> ParseList(const std::string& flag, const std::string& text);
// "THETA,PHI" in degrees.
absl::StatusOr<proto::Direction> ParseDirection(const std::string& flag, const std::string& text);

// The sampling flags of one command. A flag that is not given leaves its plan field unset, so the
// coordinator's defaults (proto::WithDefaults) apply; a given one is set even when it is zero, so
// `--rays 0` is refused as plan.rays rather than silently defaulted. The CLI11 options record
// whether a flag was given, so each command needs its own SamplingFlags.
struct SamplingFlags {
  std::string theta, phi, rays, wavelengths, seed;  // parsed here: CLI11 would wrap "-5" around
  std::string orientation;                          // "averaged" or "fixed"
  std::string branching;                            // "split" or "roulette"
  bool polarimetric = false;                        // --polarimetric (issue 32)
  std::string target_error;                         // issue 31: a relative error
  std::string theta_max_angles, theta_min_spacing;  // --theta auto (issue 31 item 3)
  CLI::Option *theta_opt = nullptr, *phi_opt = nullptr, *rays_opt = nullptr,
              *wavelengths_opt = nullptr, *seed_opt = nullptr, *orientation_opt = nullptr,
              *branching_opt = nullptr, *target_error_opt = nullptr,
              *theta_max_angles_opt = nullptr, *theta_min_spacing_opt = nullptr;
};
// `f` must outlive the parse.
void AddSamplingFlags(CLI::App* cmd, SamplingFlags* f);

// The plan the flags describe, as sent (defaults left to the coordinator), after checking that
// WithDefaults of it passes ValidatePlan: a bad plan never leaves the machine ("plan.rays: ...").
absl::StatusOr<proto::SamplingPlan> BuildPlan(const SamplingFlags& f);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_SAMPLING_FLAGS_H_
