// TraceTask: the ray tree of section 2 on the geometry of geometry.h, the coherent summation of
// section 2.2, and the per-angle capture tree of section 3.2.
#include "gonio/worker/tracer.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "geometry.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/vec3.h"
#include "gonio/worker/optics.h"

namespace gonio::worker {
namespace {

// Rays per chunk. Fixed, so the grouping of sums (within a chunk in ray order, then chunks in
// order) and hence every bit of the result is independent of the thread count.
constexpr uint64_t kChunkRays = 1024;
// Exiting rays of one incident ray interfere when their unit directions differ by less than
// this (Euclidean distance); parallel exits of flat layers agree to ~1e-15.
constexpr double kSameDirection = 1e-9;
// A ray that wraps around the tile this often is travelling almost parallel to the layers; it is
// counted as lost rather than traced for ever.
constexpr uint32_t kMaxWraps = 100000;
// Incident rays start this far above the top surface (um).
constexpr double kStartHeightUm = 1.0;

// A complex Cartesian 3-vector. Fields are kept in the fixed lab frame rather than as 2-vectors
// in a transverse basis carried with the ray: the two are equivalent (E . d = 0 holds), but the
// lab frame needs no basis transport, re-expressing a field in the s/p basis of an interface is
// two dot products, and parallel exits are summed in one common basis for free.
struct CVec3 {
  Complex x, y, z;
};
inline CVec3 operator+(const CVec3& a, const CVec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline CVec3 Scaled(const Vec3& v, Complex c) { return {v.x * c, v.y * c, v.z * c}; }
inline Complex Project(const CVec3& e, const Vec3& u) { return e.x * u.x + e.y * u.y + e.z * u.z; }
inline Complex Hermitian(const CVec3& a, const CVec3& b) {  // a . conj(b)
  return a.x * std::conj(b.x) + a.y * std::conj(b.y) + a.z * std::conj(b.z);
}
inline double Norm2(const CVec3& a) { return std::norm(a.x) + std::norm(a.y) + std::norm(a.z); }

// SplitMix64 (Steele, Lea and Flood 2014): one 64-bit word of state seeded per ray, so seeding
// a million rays costs nothing (std::mt19937 carries 2.5 KB of state), and our own conversion
// to doubles keeps the stream identical across standard libraries (std distributions are not).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  uint64_t state_;
};

// Linear interpolation, constant beyond the ends (material.proto); `fallback` when empty.
double SpectrumAt(const proto::Spectrum& s, double nm, double fallback) {
  const int n = std::min(s.wavelength_nm_size(), s.value_size());
  if (n == 0) return fallback;
  if (nm <= s.wavelength_nm(0)) return s.value(0);
  if (nm >= s.wavelength_nm(n - 1)) return s.value(n - 1);
  int i = 1;
  while (s.wavelength_nm(i) < nm) ++i;
  const double w0 = s.wavelength_nm(i - 1), w1 = s.wavelength_nm(i);
  const double f = (nm - w0) / (w1 - w0);
  return s.value(i - 1) + f * (s.value(i) - s.value(i - 1));
}

// A fixed transverse basis of a direction (used where a ray is born: the incident ray and a
// Lambertian reflection, and for s at exactly normal incidence, where any s will do).
void TransverseBasis(const Vec3& d, Vec3* e1, Vec3* e2) {
  const Vec3 helper = std::abs(d.z) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
  *e1 = Normalize(Cross(helper, d));
  *e2 = Cross(d, *e1);
}

struct Medium {
  double index = 1.0;
  std::vector<double> alpha;  // per bin, 1/um of intensity; empty when clear
  bool black = false;         // an ideal absorber: whatever enters is absorbed
};

// Read-only state shared by every chunk of a task.
struct Task {
  const SampleGeometry* geometry;
  std::vector<Medium> media;
  int bins;
  std::vector<double> sigma_center, sigma_width;  // 1/nm
  std::vector<double> lambert_reflectance;        // per bin (LAMBERTIAN backing)
  double power_threshold;
  uint32_t max_depth;
  uint64_t task_seed;
  Vec3 incident_dir;  // propagation direction, z < 0
};

struct Ray {
  Vec3 pos;    // inside the tile
  Vec3 shift;  // accumulated lattice shift: the unwrapped position is pos + shift
  Vec3 dir;
  int medium = 0;
  uint32_t depth = 0;
  uint32_t group = 0;  // coherence group: rays of different groups never interfere
  uint32_t wraps = 0;
  double path = 0.0;  // optical path length P (um) from the incident wavefront through 0
  CVec3 e1, e2;       // the two incoherent fields of natural light, power-scaled
};

struct Exit {
  uint32_t group;
  Vec3 dir;
  double path_ref;  // P' (um): P referred to the far-field wavefront plane through the origin
  CVec3 e1, e2;
};

struct ChunkResult {
  storage::ExitSamples samples;
  std::vector<double> reflected, transmitted, absorbed, cut_off, lost;  // per bin, summed
  uint64_t segments = 0;

  void Reset(int bins) {
    samples = storage::ExitSamples();
    samples.bins = bins;
    for (auto* v : {&reflected, &transmitted, &absorbed, &cut_off, &lost}) v->assign(bins, 0.0);
    segments = 0;
  }
};

// Per-chunk scratch: a ray stack and the exits of the current incident ray, with their spectral
// amplitude coefficients a(lambda) in flat arrays (row i holds ray/exit i's bins).
class Tracer {
 public:
  Tracer(const Task& task, ChunkResult* out)
      : t_(task), out_(out), bins_(task.bins), top_z_(task.geometry->surfaces().front().z_um) {}

  void TraceIncident(uint64_t ray_index);

 private:
  double FieldPower(const Ray& r) const { return 0.5 * (Norm2(r.e1) + Norm2(r.e2)); }
  void AddPower(std::vector<double>& sink, const Ray& r, const double* amp) const {
    const double s = FieldPower(r);
    for (int b = 0; b < bins_; ++b) sink[b] += amp[b] * amp[b] * s;
  }
  // Traces `child` later, or cuts it (counted) below the power threshold or depth bound.
  void Spawn(const Ray& child, const double* amp);
  void Interact(const Ray& r, const double* amp, int surface, Rng& rng);
  void Absorb(const Ray& r, double* amp, double distance) const;
  void Record(const Ray& r, const double* amp);
  void SumCoherently(uint64_t ray_index);

  const Task& t_;
  ChunkResult* out_;
  int bins_;
  double top_z_;  // flat top surface: above it lies only the ambient
  std::vector<Ray> stack_;
  std::vector<double> stack_amp_;
  std::vector<Exit> exits_;
  std::vector<double> exit_amp_;
  uint32_t next_group_ = 0;
  std::vector<double> scratch_;
  // SumCoherently's buffers, kept to avoid allocations per incident ray.
  std::vector<int> cluster_;
  std::vector<size_t> heads_, members_;
  std::vector<double> power_;
};

void Tracer::Spawn(const Ray& child, const double* amp) {
  const double s = FieldPower(child);
  double power = 0.0;
  for (int b = 0; b < bins_; ++b) power = std::max(power, amp[b] * amp[b] * s);
  if (power < t_.power_threshold || child.depth >= t_.max_depth) {
    AddPower(out_->cut_off, child, amp);
    return;
  }
  stack_.push_back(child);
  stack_amp_.insert(stack_amp_.end(), amp, amp + bins_);
}

// Bouguer's law: intensity falls as exp(-alpha s), the amplitude as exp(-alpha s / 2).
void Tracer::Absorb(const Ray& r, double* amp, double distance) const {
  const Medium& m = t_.media[r.medium];
  if (m.alpha.empty() || distance <= 0.0) return;
  const double s = FieldPower(r);
  for (int b = 0; b < bins_; ++b) {
    if (m.alpha[b] == 0.0) continue;
    const double before = amp[b] * amp[b] * s;
    amp[b] *= std::exp(-0.5 * m.alpha[b] * distance);
    out_->absorbed[b] += before - amp[b] * amp[b] * s;
  }
}

void Tracer::Interact(const Ray& r, const double* amp, int surface, Rng& rng) {
  const Surface& sf = t_.geometry->surfaces()[surface];
  const Vec3 normal = t_.geometry->Normal(surface, r.pos);
  if (sf.kind == Surface::Kind::kLambertian) {
    // An opaque diffuse reflector: cosine-distributed, depolarised, reflectance rho(lambda) of the
    // power and 1 - rho absorbed. It destroys coherence, so it starts a new coherence group.
    const double u1 = rng.Uniform(), u2 = rng.Uniform();
    const double rr = std::sqrt(u1), phi = 2.0 * kPi * u2;
    const Vec3 d = Normalize(Vec3(rr * std::cos(phi), rr * std::sin(phi), std::sqrt(1.0 - u1)));
    Ray c = r;
    c.dir = d;
    c.depth = r.depth + 1;
    c.group = ++next_group_;
    c.wraps = 0;
    const double s = FieldPower(r);
    Vec3 b1, b2;
    TransverseBasis(d, &b1, &b2);
    c.e1 = Scaled(b1, Complex(std::sqrt(s), 0.0));
    c.e2 = Scaled(b2, Complex(std::sqrt(s), 0.0));
    scratch_.assign(amp, amp + bins_);
    for (int b = 0; b < bins_; ++b) {
      const double rho = t_.lambert_reflectance[b];
      out_->absorbed[b] += amp[b] * amp[b] * s * (1.0 - rho);
      scratch_[b] = amp[b] * std::sqrt(rho);
    }
    Spawn(c, scratch_.data());
    return;
  }

  const int other = r.medium == sf.upper ? sf.lower : sf.upper;
  const double n1 = t_.media[r.medium].index, n2 = t_.media[other].index;
  const Vec3& d = r.dir;
  const Vec3 nf = Dot(d, normal) < 0.0 ? normal : -normal;  // faces the incoming ray
  const double ci = std::clamp(-Dot(d, nf), 1e-300, 1.0);
  const Fresnel f = FresnelCoefficients(n1, n2, ci);

  // The s/p basis of the plane of incidence (section 2.1, Figure 1), as optics.h defines it.
  Vec3 s = Cross(d, nf);
  const double sl = Length(s);
  if (sl < 1e-12) {
    Vec3 unused;
    TransverseBasis(d, &s, &unused);
  } else {
    s = s / sl;
  }
  const Vec3 p_i = Cross(s, d);
  const Complex e1s = Project(r.e1, s), e1p = Project(r.e1, p_i);
  const Complex e2s = Project(r.e2, s), e2p = Project(r.e2, p_i);

  // Reflected child.
  Ray c = r;
  c.depth = r.depth + 1;
  c.wraps = 0;
  c.dir = Normalize(d + 2.0 * ci * nf);
  {
    const Vec3 p_r = Cross(s, c.dir);
    c.e1 = Scaled(s, f.rs * e1s) + Scaled(p_r, f.rp * e1p);
    c.e2 = Scaled(s, f.rs * e2s) + Scaled(p_r, f.rp * e2p);
  }
  Spawn(c, amp);
  if (f.total_internal_reflection) return;

  // Transmitted child, with the power-scaled t so |E|^2 stays the power it carries.
  const double eta = n1 / n2, ct = f.cos_t.real();
  c.medium = other;
  c.dir = Normalize(eta * d + (eta * ci - ct) * nf);
  {
    const Vec3 p_t = Cross(s, c.dir);
    c.e1 = Scaled(s, f.ts_power * e1s) + Scaled(p_t, f.tp_power * e1p);
    c.e2 = Scaled(s, f.ts_power * e2s) + Scaled(p_t, f.tp_power * e2p);
  }
  if (t_.media[other].black) {
    AddPower(out_->absorbed, c, amp);
    return;
  }
  Spawn(c, amp);
}

void Tracer::Record(const Ray& r, const double* amp) {
  Exit e;
  e.group = r.group;
  e.dir = r.dir;
  // Far-field reference (2.2): subtract the projection of the unwrapped exit point onto the
  // direction, times the outside index, so parallel exits are compared on one wavefront plane.
  e.path_ref = r.path - t_.media[r.medium].index * Dot(r.pos + r.shift, r.dir);
  e.e1 = r.e1;
  e.e2 = r.e2;
  exits_.push_back(e);
  exit_amp_.insert(exit_amp_.end(), amp, amp + bins_);
}

void Tracer::TraceIncident(uint64_t ray_index) {
  Rng rng(proto::RaySeed(t_.task_seed, ray_index));
  const double w = t_.geometry->tile_width_um();
  Ray r;
  r.pos = {w * rng.Uniform(), w * rng.Uniform(), top_z_ + kStartHeightUm};
  r.dir = t_.incident_dir;
  r.medium = 0;
  // P is referenced to the incident wavefront plane through the origin.
  r.path = t_.media[0].index * Dot(r.pos, r.dir);
  Vec3 b1, b2;
  TransverseBasis(r.dir, &b1, &b2);
  r.e1 = Scaled(b1, Complex(1.0, 0.0));  // natural light: two orthogonal fields of amplitude 1
  r.e2 = Scaled(b2, Complex(1.0, 0.0));
  next_group_ = 0;
  exits_.clear();
  exit_amp_.clear();
  stack_.clear();
  stack_amp_.clear();
  stack_.push_back(r);
  stack_amp_.assign(bins_, 1.0);

  std::vector<double> amp(bins_);
  while (!stack_.empty()) {
    Ray ray = stack_.back();
    stack_.pop_back();
    std::copy(stack_amp_.end() - bins_, stack_amp_.end(), amp.begin());
    stack_amp_.resize(stack_amp_.size() - bins_);
    for (;;) {
      const Event ev = t_.geometry->Next(ray.pos, ray.dir, ray.medium);
      ++out_->segments;
      if (ev.kind == Event::Kind::kMiss) {
        AddPower(out_->lost, ray, amp.data());
        break;
      }
      ray.path += t_.media[ray.medium].index * ev.distance;
      Absorb(ray, amp.data(), ev.distance);
      ray.pos = ev.point;
      if (ev.kind == Event::Kind::kEscape) {
        Record(ray, amp.data());
        break;
      }
      if (ev.kind == Event::Kind::kSide) {
        ray.shift += ev.lattice_shift;
        // The empty ambient above the sample has no sides; DISCARD loses rays that leave the
        // sample itself (the paper's 2 mm section).
        const bool above_sample = ray.medium == 0 && ray.pos.z >= top_z_;
        if ((!t_.geometry->periodic() && !above_sample) || ++ray.wraps > kMaxWraps) {
          AddPower(out_->lost, ray, amp.data());
          break;
        }
        continue;
      }
      Interact(ray, amp.data(), ev.surface, rng);
      break;
    }
  }
  SumCoherently(ray_index);
}

inline double Sinc(double x) { return std::abs(x) < 1e-8 ? 1.0 - x * x / 6.0 : std::sin(x) / x; }

// Section 2.2: exits of one incident ray with the same direction (within kSameDirection) and
// coherence group add field by field (E1 with E1, E2 with E2), with phase 2 pi sigma P'. Averaged
// over a bin of width d_sigma around sigma_c, the cross term of a pair with path difference dP
// becomes Re(E_j . conj(E_k) exp(i 2 pi sigma_c dP)) sinc(pi dP d_sigma) (DESIGN.md).
void Tracer::SumCoherently(uint64_t ray_index) {
  const size_t n = exits_.size();
  std::vector<int>& cluster = cluster_;
  std::vector<size_t>& heads = heads_;  // first member of each cluster, in order of appearance
  cluster.assign(n, -1);
  heads.clear();
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < heads.size(); ++c) {
      const Exit& h = exits_[heads[c]];
      if (h.group == exits_[i].group && Length(h.dir - exits_[i].dir) < kSameDirection) {
        cluster[i] = static_cast<int>(c);
        break;
      }
    }
    if (cluster[i] < 0) {
      cluster[i] = static_cast<int>(heads.size());
      heads.push_back(i);
    }
  }
  std::vector<double>& power = power_;
  std::vector<size_t>& members = members_;
  power.resize(bins_);
  for (size_t c = 0; c < heads.size(); ++c) {
    members.clear();
    for (size_t i = heads[c]; i < n; ++i) {
      if (cluster[i] == static_cast<int>(c)) members.push_back(i);
    }
    std::fill(power.begin(), power.end(), 0.0);
    for (size_t jj = 0; jj < members.size(); ++jj) {
      const Exit& ej = exits_[members[jj]];
      const double* aj = &exit_amp_[members[jj] * bins_];
      const double self = Norm2(ej.e1) + Norm2(ej.e2);
      for (int b = 0; b < bins_; ++b) power[b] += 0.5 * aj[b] * aj[b] * self;
      for (size_t kk = jj + 1; kk < members.size(); ++kk) {
        const Exit& ek = exits_[members[kk]];
        const double* ak = &exit_amp_[members[kk] * bins_];
        const Complex cross = Hermitian(ej.e1, ek.e1) + Hermitian(ej.e2, ek.e2);
        const double dp_nm = (ej.path_ref - ek.path_ref) * 1000.0;  // sigma is in 1/nm
        for (int b = 0; b < bins_; ++b) {
          const double phase = 2.0 * kPi * t_.sigma_center[b] * dp_nm;
          const double re = cross.real() * std::cos(phase) - cross.imag() * std::sin(phase);
          // 2 x 1/2: the (j, k) and (k, j) terms together.
          power[b] += aj[b] * ak[b] * re * Sinc(kPi * dp_nm * t_.sigma_width[b]);
        }
      }
    }
    for (double& p : power) p = std::max(p, 0.0);  // rounding only: a bin mean of |sum|^2
    const Exit& h = exits_[heads[c]];
    const bool transmitted = h.dir.z < 0.0;
    out_->samples.Add(h.dir, transmitted, ray_index, power.data());
    std::vector<double>& sink = transmitted ? out_->transmitted : out_->reflected;
    for (int b = 0; b < bins_; ++b) sink[b] += power[b];
  }
}

absl::Status ValidateIncident(const proto::Direction& incident) {
  const double t = incident.theta_deg(), p = incident.phi_deg();
  if (!std::isfinite(t) || t < 0.0 || t >= 90.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("incident.theta_deg: must be in [0, 90) degrees, got ", t));
  }
  if (!std::isfinite(p)) {
    return absl::InvalidArgumentError(absl::StrCat("incident.phi_deg: must be finite, got ", p));
  }
  return absl::OkStatus();
}

// Rays [c * kChunkRays, min(rays, (c + 1) * kChunkRays)), in ray order.
void TraceChunk(const Task& task, uint64_t c, uint64_t rays, ChunkResult* out) {
  out->Reset(task.bins);
  Tracer tracer(task, out);
  const uint64_t end = std::min(rays, (c + 1) * kChunkRays);
  for (uint64_t r = c * kChunkRays; r < end; ++r) tracer.TraceIncident(r);
}

void AddInto(std::vector<double>& total, const std::vector<double>& part) {
  for (size_t b = 0; b < total.size(); ++b) total[b] += part[b];
}

}  // namespace

absl::StatusOr<proto::CaptureTree> TraceTask(const proto::Material& material,
                                             const proto::SamplingPlan& plan_in,
                                             uint32_t task_index, const proto::Direction& incident,
                                             const TraceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status s = proto::ValidateMaterial(material); !s.ok()) return s;
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  if (absl::Status s = proto::ValidatePlan(plan); !s.ok()) return s;
  if (absl::Status s = ValidateIncident(incident); !s.ok()) return s;

  absl::StatusOr<std::unique_ptr<SampleGeometry>> geometry = SampleGeometry::FromLayers(material);
  if (!geometry.ok()) return geometry.status();

  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  Task task;
  task.geometry = geometry->get();
  task.bins = static_cast<int>(bins.size());
  for (const proto::WavelengthBin& b : bins) {
    task.sigma_center.push_back(b.sigma_center());
    task.sigma_width.push_back(b.sigma_width());
  }
  // Media in the numbering of geometry.h: ambient, layers, backing half-space.
  task.media.resize((*geometry)->media());
  task.media[0].index = proto::AmbientIndex(material);
  for (int k = 0; k < material.layers_size(); ++k) {
    const proto::Layer& layer = material.layers(k);
    Medium& m = task.media[k + 1];
    m.index = layer.index();
    if (layer.absorption().value_size() > 0) {
      for (const proto::WavelengthBin& b : bins) {
        m.alpha.push_back(SpectrumAt(layer.absorption(), b.center_nm, 0.0));
      }
    }
  }
  const proto::Backing& backing = material.backing();
  if (backing.kind() == proto::Backing::LAMBERTIAN) {
    for (const proto::WavelengthBin& b : bins) {
      task.lambert_reflectance.push_back(SpectrumAt(backing.reflectance(), b.center_nm, 0.0));
    }
  } else {
    Medium& m = task.media.back();
    m.index = proto::BackingIndex(material);
    m.black = backing.kind() == proto::Backing::BLACK;
  }
  task.power_threshold = plan.power_threshold();
  task.max_depth = plan.max_depth();
  task.task_seed = proto::TaskSeed(plan.seed(), task_index);
  task.incident_dir = -DirectionFromAngles(incident.theta_deg(), incident.phi_deg());

  const uint64_t rays = plan.rays();
  const uint64_t chunks = (rays + kChunkRays - 1) / kChunkRays;
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  const uint64_t wave = static_cast<uint64_t>(threads) * 4;  // chunks between progress calls

  ChunkResult total;
  total.Reset(task.bins);
  std::vector<ChunkResult> results;
  for (uint64_t first = 0; first < chunks; first += wave) {
    const uint64_t last = std::min(chunks, first + wave);
    results.assign(last - first, ChunkResult());
    try {
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<uint64_t>(first, last, 1),
                          [&](const tbb::blocked_range<uint64_t>& range) {
                            for (uint64_t c = range.begin(); c != range.end(); ++c) {
                              TraceChunk(task, c, rays, &results[c - first]);
                            }
                          });
      });
    } catch (const std::exception& e) {  // e.g. out of memory: fail the task, not the worker
      return absl::ResourceExhaustedError(absl::StrCat("task ", task_index, ": ", e.what()));
    }
    for (const ChunkResult& r : results) {  // chunk order: deterministic
      total.samples.Append(r.samples);
      AddInto(total.reflected, r.reflected);
      AddInto(total.transmitted, r.transmitted);
      AddInto(total.absorbed, r.absorbed);
      AddInto(total.cut_off, r.cut_off);
      AddInto(total.lost, r.lost);
      total.segments += r.segments;
    }
    results.clear();
    if (options.progress &&
        !options.progress(static_cast<double>(std::min(rays, last * kChunkRays)) / rays)) {
      return absl::CancelledError(absl::StrCat("task ", task_index, ": cancelled"));
    }
  }
  if (absl::Status s = (*geometry)->status(); !s.ok()) return s;

  storage::SubdivisionOptions sub = storage::kDefaultSubdivision;
  if (plan.subdivision_tolerance() > 0) sub.tolerance = plan.subdivision_tolerance();
  if (plan.min_rays_per_cell() > 0) sub.min_rays = plan.min_rays_per_cell();
  if (plan.max_level() > 0) sub.max_level = plan.max_level();

  proto::CaptureTree tree;
  tree.set_task_index(task_index);
  *tree.mutable_incident() = incident;
  tree.set_rays(rays);
  for (const proto::WavelengthBin& b : bins) tree.add_wavelength_nm(b.center_nm);
  for (proto::CellRecord& rec : storage::BuildCaptureRecords(total.samples, rays, sub)) {
    *tree.add_records() = std::move(rec);
  }
  proto::EnergyBalance* e = tree.mutable_energy();
  const double inv = 1.0 / static_cast<double>(rays);
  for (int b = 0; b < task.bins; ++b) {
    e->add_reflected(total.reflected[b] * inv);
    e->add_transmitted(total.transmitted[b] * inv);
    e->add_absorbed(total.absorbed[b] * inv);
    e->add_cut_off(total.cut_off[b] * inv);
    e->add_lost(total.lost[b] * inv);
  }
  tree.set_segments(total.segments);
  tree.set_trace_seconds(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return tree;
}

}  // namespace gonio::worker
