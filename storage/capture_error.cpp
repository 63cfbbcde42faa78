#include "gonio/storage/capture_error.h"

#include <algorithm>
#include <cmath>
#include <numeric>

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
  return e;
}

}  // namespace gonio::storage
