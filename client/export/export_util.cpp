#include "export_util.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "tbb/parallel_for.h"

namespace gonio::exports::internal {
namespace {

std::vector<double> Distinct(const proto::BrdfSphere& sphere, bool theta) {
  std::vector<double> t;
  for (const proto::IncidentSample& s : sphere.incident()) {
    const double v = theta ? s.incident().theta_deg() : s.incident().phi_deg();
    if (std::none_of(t.begin(), t.end(), [v](double x) { return std::abs(x - v) < 1e-6; })) {
      t.push_back(v);
    }
  }
  std::sort(t.begin(), t.end());
  return t;
}

}  // namespace

absl::StatusOr<std::vector<client::Xyz>> XyzWeights(const proto::BrdfSphere& sphere) {
  const int n = sphere.wavelength_nm_size();
  if (n == 0 || !(sphere.max_nm() > sphere.min_nm())) {
    return absl::InvalidArgumentError("the database states no wavelength bins");
  }
  std::vector<proto::WavelengthBin> bins(n);
  const double width = (sphere.max_nm() - sphere.min_nm()) / n;
  for (int b = 0; b < n; ++b) {
    bins[b].lo_nm = sphere.min_nm() + b * width;
    bins[b].hi_nm = bins[b].lo_nm + width;
    bins[b].center_nm = bins[b].lo_nm + 0.5 * width;
  }
  return client::XyzWeightsD65(bins);
}

client::Xyz ToXyz(const std::vector<client::Xyz>& w, const double* spectrum) {
  client::Xyz c;
  for (size_t b = 0; b < w.size(); ++b) {
    c.x += w[b].x * spectrum[b];
    c.y += w[b].y * spectrum[b];
    c.z += w[b].z * spectrum[b];
  }
  return c;
}

std::vector<double> SampledThetas(const proto::BrdfSphere& sphere) {
  return Distinct(sphere, true);
}
std::vector<double> SampledPhis(const proto::BrdfSphere& sphere) { return Distinct(sphere, false); }

void ParallelFor(int n, const std::function<void(int)>& fn) {
  tbb::parallel_for(0, n, [&fn](int i) { fn(i); });
}

absl::Status WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat(path, ": cannot open for writing"));
  out.write(bytes.data(), std::streamsize(bytes.size()));
  out.close();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace gonio::exports::internal
