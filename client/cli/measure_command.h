// `gonio measure DB|--job ID [--compare DB2] [--observer 10|2] [--json]` (issue 29): instrument
// readings from client/instruments (gonio::instruments), printed as a table or as JSON.
// commands.cpp only registers it.
#ifndef GONIO_CLIENT_MEASURE_COMMAND_H_
#define GONIO_CLIENT_MEASURE_COMMAND_H_

#include <functional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "gonio/instruments/measure.h"

namespace gonio::client::internal {

// Adds the `measure` subcommand to `app` (the SelectCommand contract of AddFitCommand).
void AddMeasureCommand(CLI::App* app,
                       const std::function<void(std::function<absl::Status()>)>& select);

// The readings as measure's --json prints them: gloss {"20","60","85"}, haze (null: no haze
// geometry yet), multiangle {incidence_deg, aspecular_deg, lab, illuminant, observer},
// flop_index, specular [{theta_deg, lab}]; a reading not taken is null. Shared with sweep.
std::string ReadingsJson(const instruments::Readings& r);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_MEASURE_COMMAND_H_
