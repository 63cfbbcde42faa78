#include "export_util.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "tbb/parallel_for.h"

namespace gonio::exports::internal {
namespace {

std::vector<proto::WavelengthBin> BinsOf(const proto::BrdfSphere& sphere) {
  const int n = sphere.wavelength_nm_size();
  std::vector<proto::WavelengthBin> bins(n);
  const double width = (sphere.max_nm() - sphere.min_nm()) / n;
  for (int b = 0; b < n; ++b) {
    bins[b].lo_nm = sphere.min_nm() + b * width;
    bins[b].hi_nm = bins[b].lo_nm + width;
    bins[b].center_nm = bins[b].lo_nm + 0.5 * width;
  }
  return bins;
}

absl::Status CheckBins(const proto::BrdfSphere& sphere) {
  if (sphere.wavelength_nm_size() == 0 || !(sphere.max_nm() > sphere.min_nm())) {
    return absl::InvalidArgumentError("the database states no wavelength bins");
  }
  return absl::OkStatus();
}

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
  if (absl::Status s = CheckBins(sphere); !s.ok()) return s;
  return client::XyzWeightsD65(BinsOf(sphere));
}

absl::StatusOr<std::vector<client::Xyz>> WhiteNormalisedXyzWeights(
    const proto::BrdfSphere& sphere) {
  absl::StatusOr<std::vector<client::Xyz>> w = XyzWeights(sphere);
  if (!w.ok()) return w.status();
  client::Xyz white;
  for (const client::Xyz& c : *w) {
    white.x += c.x;
    white.y += c.y;
    white.z += c.z;
  }
  if (!(white.x > 0 && white.y > 0 && white.z > 0)) {
    return absl::InvalidArgumentError("the database's bins see no light through X, Y or Z");
  }
  for (client::Xyz& c : *w) c = {c.x / white.x, c.y / white.y, c.z / white.z};
  return w;
}

absl::StatusOr<std::vector<client::Rgb>> LinearSrgbWeights(const proto::BrdfSphere& sphere) {
  absl::StatusOr<std::vector<client::Xyz>> xyz = XyzWeights(sphere);
  if (!xyz.ok()) return xyz.status();
  std::vector<client::Rgb> w;
  client::Rgb white;
  for (const client::Xyz& c : *xyz) {
    w.push_back(client::XyzToLinearSrgb(c));  // linear: weights map to weights
    white.r += w.back().r;
    white.g += w.back().g;
    white.b += w.back().b;
  }
  if (!(white.r > 0 && white.g > 0 && white.b > 0)) {
    return absl::InvalidArgumentError("the database's bins give no sRGB white");
  }
  for (client::Rgb& c : w) c = {c.r / white.r, c.g / white.g, c.b / white.b};
  return w;
}

client::Rgb ToRgb(const std::vector<client::Rgb>& w, const double* spectrum) {
  client::Rgb c;
  for (size_t b = 0; b < w.size(); ++b) {
    c.r += w[b].r * spectrum[b];
    c.g += w[b].g * spectrum[b];
    c.b += w[b].b * spectrum[b];
  }
  return c;
}

absl::StatusOr<std::vector<double>> D65MeanWeights(const proto::BrdfSphere& sphere) {
  if (absl::Status s = CheckBins(sphere); !s.ok()) return s;
  std::vector<double> w;
  double total = 0;
  for (const proto::WavelengthBin& bin : BinsOf(sphere)) {
    // The table is linear between its 5 nm nodes: the trapezoid rule between the bin's ends and
    // the nodes inside it is exact.
    std::vector<double> x = {bin.lo_nm};
    for (double nm = 5 * std::floor(bin.lo_nm / 5) + 5; nm < bin.hi_nm; nm += 5) x.push_back(nm);
    x.push_back(bin.hi_nm);
    double s = 0;
    for (size_t k = 0; k + 1 < x.size(); ++k) {
      s += 0.5 * (client::ColourMatchAt(x[k]).d65 + client::ColourMatchAt(x[k + 1]).d65) *
           (x[k + 1] - x[k]);
    }
    w.push_back(s);
    total += s;
  }
  if (!(total > 0))
    return absl::InvalidArgumentError("the database's bins lie outside D65's table");
  for (double& v : w) v /= total;
  return w;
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

namespace {
template <typename T>
void Put(std::string* out, T v) {  // little-endian: the machines gonio builds on are
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out->append(b, sizeof(T));
}

}  // namespace

TensorField F32Field(std::string name, std::vector<uint64_t> shape, const std::vector<float>& v) {
  TensorField f{std::move(name), kFloat32, std::move(shape), {}};
  f.bytes.assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  return f;
}

std::string TensorFile(const std::vector<TensorField>& fields) {
  size_t header = 12 + 2 + 4;
  for (const TensorField& f : fields) header += 2 + f.name.size() + 2 + 1 + 8 + 8 * f.shape.size();
  auto align = [](size_t n) { return (n + 7) / 8 * 8; };
  std::string out;
  out.append("tensor_file", 11);
  out.push_back('\0');
  Put<uint8_t>(&out, 1);
  Put<uint8_t>(&out, 0);
  Put<uint32_t>(&out, uint32_t(fields.size()));
  size_t offset = align(header);
  for (const TensorField& f : fields) {
    Put<uint16_t>(&out, uint16_t(f.name.size()));
    out += f.name;
    Put<uint16_t>(&out, uint16_t(f.shape.size()));
    Put<uint8_t>(&out, f.dtype);
    Put<uint64_t>(&out, offset);
    for (uint64_t s : f.shape) Put<uint64_t>(&out, s);
    offset = align(offset + f.bytes.size());
  }
  for (const TensorField& f : fields) {
    out.resize(align(out.size()), '\0');
    out += f.bytes;
  }
  return out;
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
