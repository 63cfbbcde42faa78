// `gonio plot --sweep DIR` (issue 29): a sweep's readings against its first swept parameter and
// the CIELAB trajectory (a*, b*) of each multi-angle (or specular) reading, from DIR/sweep.json.
#ifndef GONIO_CLIENT_PLOT_SWEEP_PLOT_H_
#define GONIO_CLIENT_PLOT_SWEEP_PLOT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace gonio::client::plot {

struct SweepSeries {
  std::string label;          // "gloss 60", "L* 15", "L* specular 0"
  std::vector<double> value;  // one per run (NaN where a run lacks the reading)
};
struct SweepTrajectory {
  std::string label;            // "15" (aspecular) or "specular 0"
  std::vector<double> a, b, l;  // per run
};
struct SweepPlotData {
  std::string material, parameter;  // the first swept FIELD: the x axis
  std::vector<double> x;
  std::vector<SweepSeries> gloss, lightness;
  std::vector<SweepTrajectory> trajectories;
};

// Reads DIR/sweep.json as `gonio sweep` writes it. NOT_FOUND without the file; INVALID_ARGUMENT
// naming what is missing or not a number (a non-numeric first parameter cannot be an axis).
absl::StatusOr<SweepPlotData> ReadSweepPlotData(const std::string& dir);

// Left: gloss (GU) and L* against the parameter; right: the a*-b* plane with one polyline per
// angle through the runs in order. PNG or SVG by the extension; errors as DrawPlot's.
absl::Status DrawSweepPlot(const SweepPlotData& data, int width, int height,
                           const std::string& path);

}  // namespace gonio::client::plot

#endif  // GONIO_CLIENT_PLOT_SWEEP_PLOT_H_
