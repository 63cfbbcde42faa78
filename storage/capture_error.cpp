#include "gonio/storage/capture_error.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "gonio/storage/sphere.h"

namespace gonio::storage {

CaptureError EstimateCaptureError(
    const google::protobuf::RepeatedPtrField<proto::CellRecord>& records, int bins) {
  CaptureError e;
  const size_t nb = static_cast<size_t>(std::max(bins, 0));
  std::vector<double> sum(nb, 0.0), var(nb, 0.0);
  std::vector<double> flux, rel;  // per record: bin-averaged ratio, relative standard error
  for (const proto::CellRecord& r : records) {
    double f = 0.0, v = 0.0;
    for (size_t b = 0; b < nb; ++b) {
      const double ratio = int(b) < r.ratio_size() ? r.ratio(int(b)) : 0.0;
      const double variance = int(b) < r.variance_size() ? r.variance(int(b)) : 0.0;
      sum[b] += ratio;
      var[b] += variance;
      f += ratio;
      v += variance;
    }
    if (nb == 0) continue;
    f /= double(nb);
    v /= double(nb);
    flux.push_back(f);
    rel.push_back(f > 0.0 ? std::sqrt(v) / f : 0.0);
  }
  e.albedo.assign(nb, 0.0);
  const double top = nb ? *std::max_element(sum.begin(), sum.end()) : 0.0;
  for (size_t b = 0; b < nb; ++b) {
    if (!(sum[b] > 0.0)) continue;
    e.albedo[b] = std::sqrt(var[b]) / sum[b];
    if (sum[b] >= kErrorBinShare * top) e.albedo_worst = std::max(e.albedo_worst, e.albedo[b]);
  }
  std::vector<size_t> order(flux.size());
  std::iota(order.begin(), order.end(), size_t(0));
  // Largest first; ties by record order, so the result does not depend on the sort.
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return flux[a] > flux[b]; });
  const double total = std::accumulate(flux.begin(), flux.end(), 0.0);
  double held = 0.0, weight = 0.0, ss = 0.0;
  for (size_t i : order) {
    if (!(total > 0.0) || held >= 0.5 * total) break;
    held += flux[i];
    weight += flux[i];
    ss += flux[i] * rel[i] * rel[i];
  }
  e.records = weight > 0.0 ? std::sqrt(ss / weight) : 0.0;

  // The point values' error, per side: with g_c = ratio_c / omega_c a cell's flux density and
  // w_c = omega_c / 2 pi the share of the hemisphere's directions that read it, the relative
  // RMS of the point values' noise is sqrt(sum_c w_c Var(g_c)) / sum_c w_c g_c
  //   = sqrt(2 pi sum_c variance_c / omega_c) / sum_c ratio_c.
  for (int side = 0; side < 2; ++side) {
    std::vector<double> ratio(nb, 0.0), noise(nb, 0.0);
    for (const proto::CellRecord& r : records) {
      if (int(r.transmitted()) != side) continue;
      const double omega = CellSolidAngle(r.key());
      if (!(omega > 0.0)) continue;
      for (size_t b = 0; b < nb && int(b) < r.ratio_size(); ++b) {
        ratio[b] += r.ratio(int(b));
        if (int(b) < r.variance_size()) noise[b] += r.variance(int(b)) / omega;
      }
    }
    const double side_top = nb ? *std::max_element(ratio.begin(), ratio.end()) : 0.0;
    if (!(side_top > 0.0) || side_top < kErrorBinShare * top) continue;  // a dark side
    double sum = 0.0;
    int counted = 0;
    for (size_t b = 0; b < nb; ++b) {
      if (!(ratio[b] >= kErrorBinShare * side_top)) continue;
      sum += 2.0 * M_PI * noise[b] / (ratio[b] * ratio[b]);
      ++counted;
    }
    if (counted > 0) e.points = std::max(e.points, std::sqrt(sum / counted));
  }
  return e;
}

}  // namespace gonio::storage
