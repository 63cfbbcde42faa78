#include "gonio/storage/rounds.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/capture_error.h"
#include "gonio/storage/transform.h"

namespace gonio::storage {
namespace {

constexpr char kMagic[4] = {'G', 'X', 'S', '1'};

template <typename T>
void Put(std::string& out, const T* data, size_t n) {
  out.append(reinterpret_cast<const char*>(data), n * sizeof(T));
}

// Reads n values of T at *at, advancing it; false past the end.
template <typename T>
bool Get(std::string_view in, size_t* at, T* data, size_t n) {
  const size_t bytes = n * sizeof(T);
  if (n != 0 && (bytes / n != sizeof(T) || in.size() - *at < bytes)) return false;
  if (in.size() < *at) return false;
  std::memcpy(data, in.data() + *at, bytes);
  *at += bytes;
  return true;
}

absl::Status Bad(const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("piece.exits: ", what));
}

}  // namespace

bool RoundsAsTasks(const proto::SamplingPlan& plan) {
  return plan.target_error() > 0 && !plan.polarimetric();
}

absl::StatusOr<std::string> PackExits(const ExitSamples& s) {
  if (!s.mueller.empty()) {
    return absl::InvalidArgumentError("exits with Mueller matrices are not packed into pieces");
  }
  std::string out;
  const uint32_t bins = static_cast<uint32_t>(s.bins);
  const uint64_t n = s.size(), repeat = s.repeat;
  out.reserve(24 + n * (3 * 8 + 1 + 8 + size_t(bins) * 8));
  out.append(kMagic, 4);
  Put(out, &bins, 1);
  Put(out, &n, 1);
  Put(out, &repeat, 1);
  for (const Vec3& d : s.direction) {
    const double xyz[3] = {d.x, d.y, d.z};
    Put(out, xyz, 3);
  }
  Put(out, s.transmitted.data(), n);
  Put(out, s.source.data(), n);
  Put(out, s.power.data(), s.power.size());
  return out;
}

absl::StatusOr<ExitSamples> UnpackExits(std::string_view in, int bins, uint64_t first_ray,
                                        uint64_t end_ray) {
  size_t at = 0;
  char magic[4];
  uint32_t b = 0;
  uint64_t n = 0, repeat = 0;
  if (!Get(in, &at, magic, 4) || std::memcmp(magic, kMagic, 4) != 0) return Bad("not packed exits");
  if (!Get(in, &at, &b, 1) || !Get(in, &at, &n, 1) || !Get(in, &at, &repeat, 1)) {
    return Bad("truncated header");
  }
  if (int64_t(b) != bins) return Bad(absl::StrCat(b, " bins, the plan has ", bins));
  const size_t per = 3 * 8 + 1 + 8 + size_t(b) * 8;
  if (n > (in.size() - at) / per || in.size() - at != n * per) {
    return Bad(absl::StrCat(in.size(), " bytes do not hold ", n, " exits of ", b, " bins"));
  }
  // A repeated set (a flat stack's one tree) stands for every ray of a piece from ray 0.
  if (repeat != 1 && (repeat == 0 || first_ray != 0 || repeat != end_ray)) {
    return Bad(absl::StrCat("repeat ", repeat, " for rays [", first_ray, ", ", end_ray, ")"));
  }
  ExitSamples s;
  s.bins = bins;
  s.repeat = repeat;
  s.direction.resize(n);
  s.transmitted.resize(n);
  s.source.resize(n);
  s.power.resize(n * b);
  for (uint64_t i = 0; i < n; ++i) {
    double xyz[3];
    Get(in, &at, xyz, 3);
    if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) {
      return Bad(absl::StrCat("exit ", i, ": direction not finite"));
    }
    s.direction[i] = Vec3{xyz[0], xyz[1], xyz[2]};
  }
  Get(in, &at, s.transmitted.data(), n);
  Get(in, &at, s.source.data(), n);
  Get(in, &at, s.power.data(), s.power.size());
  const uint64_t lo = repeat != 1 ? 0 : first_ray, hi = repeat != 1 ? 1 : end_ray;
  for (uint64_t i = 0; i < n; ++i) {
    if (s.source[i] < lo || s.source[i] >= hi) {
      return Bad(
          absl::StrCat("exit ", i, ": source ray ", s.source[i], " outside [", lo, ", ", hi, ")"));
    }
    if (s.transmitted[i] > 1) return Bad(absl::StrCat("exit ", i, ": transmitted flag"));
    if (i > 0 && s.source[i] < s.source[i - 1]) {
      return Bad(absl::StrCat("exit ", i, ": source rays out of order"));
    }
  }
  for (size_t k = 0; k < s.power.size(); ++k) {
    if (!std::isfinite(s.power[k])) return Bad(absl::StrCat("exit ", k / b, ": power not finite"));
  }
  return s;
}

uint64_t NextRoundRays(const proto::SamplingPlan& plan, uint64_t rays, double error) {
  const double target = plan.target_error();
  const uint64_t limit = proto::TargetErrorRays(plan, proto::kTargetErrorMaxDoublings);
  if (!(target > 0) || error <= target || rays >= limit) return 0;
  const uint64_t unit = proto::kTargetErrorRoundRays;
  const double ratio = std::isfinite(error) ? error / target : 2.0;
  const double want = std::min(4.0 * double(rays), double(rays) * ratio * ratio * 1.1);
  uint64_t next = (uint64_t(std::ceil(want / double(unit))) * unit);
  next = std::max(next, rays + unit);
  return std::min(next, limit);
}

std::vector<RayRange> RoundPieces(const proto::SamplingPlan& plan, uint64_t first_ray,
                                  uint64_t end_ray) {
  const uint64_t step = proto::TargetErrorRays(plan, 0);
  std::vector<RayRange> out;
  for (uint64_t r = first_ray; r < end_ray; r += step) {
    out.push_back(RayRange{r, std::min(end_ray, r + step)});
  }
  return out;
}

absl::StatusOr<RoundMerge> MergeRoundPieces(const proto::Material& material,
                                            const proto::SamplingPlan& plan_in, uint32_t task_index,
                                            const proto::Direction& incident,
                                            const std::vector<proto::RoundPiece>& pieces) {
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  const int nb = static_cast<int>(bins.size());
  ExitSamples samples;
  std::vector<double> sums[5];
  for (std::vector<double>& v : sums) v.assign(bins.size(), 0.0);
  uint64_t next = 0, segments = 0;
  double seconds = 0.0;
  for (const proto::RoundPiece& p : pieces) {
    if (p.first_ray() != next || p.end_ray() <= p.first_ray()) {
      return absl::InvalidArgumentError(absl::StrCat("pieces: rays [", p.first_ray(), ", ",
                                                     p.end_ray(), ") do not follow ray ", next));
    }
    next = p.end_ray();
    absl::StatusOr<ExitSamples> s = UnpackExits(p.exits(), nb, p.first_ray(), p.end_ray());
    if (!s.ok()) return s.status();
    if (pieces.size() == 1) {
      samples = *std::move(s);  // keeps a flat stack's repeated set as the whole task has it
    } else {
      samples.Append(*s);
    }
    // The whole task's order: per chunk in ray order (worker/tracer.cpp).
    for (const proto::EnergyBalance& e : p.chunk_energy()) {
      const google::protobuf::RepeatedField<double>* parts[5] = {
          &e.reflected(), &e.transmitted(), &e.absorbed(), &e.cut_off(), &e.lost()};
      for (int k = 0; k < 5; ++k) {
        if (parts[k]->size() != nb) {
          return absl::InvalidArgumentError(
              absl::StrCat("piece.chunk_energy: ", parts[k]->size(), " bins, the plan has ", nb));
        }
        for (int b = 0; b < nb; ++b) sums[k][b] += parts[k]->Get(b);
      }
    }
    segments += p.segments();
    seconds += p.trace_seconds();
  }
  if (next == 0) return absl::InvalidArgumentError("pieces: none");
  const uint64_t rays = next;
  RoundMerge m;
  proto::CaptureTree& tree = m.tree;
  tree.set_task_index(task_index);
  *tree.mutable_incident() = incident;
  tree.set_rays(rays);
  for (const proto::WavelengthBin& b : bins) tree.add_wavelength_nm(b.center_nm);
  for (proto::CellRecord& rec : BuildCaptureRecords(samples, rays, SubdivisionFromPlan(plan),
                                                    CaptureFrameFor(material, incident))) {
    *tree.add_records() = std::move(rec);
  }
  proto::EnergyBalance* e = tree.mutable_energy();
  const double inv = 1.0 / static_cast<double>(rays);
  for (int b = 0; b < nb; ++b) {
    e->add_reflected(sums[0][b] * inv);
    e->add_transmitted(sums[1][b] * inv);
    e->add_absorbed(sums[2][b] * inv);
    e->add_cut_off(sums[3][b] * inv);
    e->add_lost(sums[4][b] * inv);
  }
  tree.set_segments(segments);
  tree.set_trace_seconds(seconds);
  m.error = EstimateCaptureError(tree.records(), nb).worst();
  m.next_rays = NextRoundRays(plan, rays, m.error);
  return m;
}

}  // namespace gonio::storage
