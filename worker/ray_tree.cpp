#include "ray_tree.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/worker/coherence.h"

namespace gonio::worker {
namespace {

// Exiting rays of one incident ray interfere when their unit directions differ by less than
// this (Euclidean distance); parallel exits of flat layers agree to ~1e-15.
constexpr double kSameDirection = 1e-9;
// A ray that wraps around the tile this often is travelling almost parallel to the layers; it is
// counted as lost rather than traced for ever.
constexpr uint32_t kMaxWraps = 100000;
// Incident rays start this far above the highest point of the top surface (um).
constexpr double kStartHeightUm = 1.0;
// Two rays of a level are one wave (and merge) when medium, direction, unwrapped position and
// optical path agree this well (um).
constexpr double kSameWave = 1e-9;
// Branches below this power (of an incident ray's 1) are cut in any case.
constexpr double kNegligiblePower = 1e-200;
// LatticeSum takes its lag sums by FFT from this many members (below it the direct pair loop is
// as fast), and its per-lag phase factors by recurrence, re-seeded exactly every kPhaseReseed
// lags (the recurrence's error grows by ~1e-16 per step).
constexpr size_t kFftMembers = 64;
constexpr size_t kPhaseReseed = 32;
// A coherent stack's bin averages settle within this (absolute, on every power): far below any
// Monte Carlo error, and the ledger balances whatever it is (R + T + A = 1 at every node), at
// half the nodes of the platelets' 1e-8 (a film on a spacer over a Lambertian: 2.7 s against
// 3.9 s for 5 x 10^4 rays).
constexpr double kStackTolerance = 1e-6;

// a * b without std::complex's NaN recovery (__muldc3), which keeps the loops below inlined.
inline Complex Mul(Complex a, Complex b) {
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}

// In-place radix-2 DFT of a[0, n), n a power of two: a_f = sum_k a_k exp(-+2 pi i k f / n)
// (minus forward, plus inverse; unnormalised). twiddle[k] = exp(-2 pi i k / n) for k < n / 2,
// each from std::polar, so the transform's rounding is ~1e-16 log2(n) of its input's norm.
void Fft(Complex* a, size_t n, const std::vector<Complex>& twiddle, bool inverse) {
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const size_t half = len / 2, stride = n / len;
    for (size_t i = 0; i < n; i += len) {
      for (size_t k = 0; k < half; ++k) {
        const Complex w = inverse ? std::conj(twiddle[k * stride]) : twiddle[k * stride];
        const Complex u = a[i + k], v = Mul(a[i + k + half], w);
        a[i + k] = u + v;
        a[i + k + half] = u - v;
      }
    }
  }
}

}  // namespace

Task MakeTask(const SampleGeometry* geometry, const proto::Material& material,
              const proto::SamplingPlan& plan, uint32_t task_index,
              const proto::Direction& incident) {
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  Task task;
  task.geometry = geometry;
  task.bins = static_cast<int>(bins.size());
  for (const proto::WavelengthBin& b : bins) {
    task.sigma_center.push_back(b.sigma_center());
    task.sigma_width.push_back(b.sigma_width());
    task.sigma_bins.push_back({1.0 / b.hi_nm, 1.0 / b.lo_nm});
  }
  // Issue 28: the layers' and the backing half-space's RefractiveIndex, where it varies or
  // absorbs, per bin (geometry.h's medium numbering).
  const bool per_bin = HasPerBinOptics(material);
  const int layer_count = material.layers_size();
  const bool lambertian = material.backing().kind() == proto::Backing::LAMBERTIAN;
  const int backing_medium = lambertian ? -1 : layer_count + 1;
  std::vector<const proto::RefractiveIndex*> slot(geometry->media().size(), nullptr);
  if (per_bin) {
    for (int k = 0; k < layer_count; ++k) {
      if (material.layers(k).has_refractive_index()) {
        slot[k + 1] = &material.layers(k).refractive_index();
      }
    }
    if (!lambertian && material.backing().has_refractive_index()) {
      slot[backing_medium] = &material.backing().refractive_index();
    }
  }
  // Flakes' metal media (geometry.h): opaque in every bin.
  std::vector<char> flake_medium(geometry->media().size(), 0);
  std::vector<int> flake_matrix(geometry->media().size(), -1);
  for (const PlateletBody& body : geometry->platelets()) {
    if (body.flake < 0) continue;
    flake_medium[size_t(body.flake)] = 1;
    flake_matrix[size_t(body.flake)] = body.matrix;
    slot[size_t(body.flake)] = &material.layers(body.matrix - 1).flakes().refractive_index();
  }
  for (size_t i = 0; i < geometry->media().size(); ++i) {
    const MediumSpec& spec = geometry->media()[i];
    Medium m;
    m.index = spec.index;
    m.black = spec.black;
    if (spec.absorption) {
      for (const proto::WavelengthBin& b : bins) {
        m.alpha.push_back(SpectrumAt(*spec.absorption, b.center_nm, 0.0));
      }
    }
    if (slot[i] != nullptr) {
      const absl::StatusOr<std::vector<proto::OpticalConstant>> nk =
          proto::IndexPerBin(slot[i], spec.index, bins);
      if (nk.ok()) {  // a validated material's always is
        for (size_t b = 0; b < bins.size(); ++b) {
          const proto::OpticalConstant& c = (*nk)[b];
          m.nk.push_back(c.complex());
          m.dispersive |= c.n != (*nk)[0].n;
          if (flake_medium[i]) {
            m.opaque.push_back(1);
          } else if (static_cast<int>(i) == backing_medium) {
            m.opaque.push_back(c.k >= kClearK);
          } else if (c.k > 0.0) {
            // Bouguer's alpha of an extinction coefficient: 4 pi k / lambda (lambda in um).
            m.alpha.resize(bins.size(), 0.0);
            m.alpha[b] += 4.0 * kPi * c.k / (bins[b].center_nm * 1e-3);
          }
        }
      }
    }
    if (!m.alpha.empty()) {
      // Runs: extended while the next bin's alpha is the progression's within 1e-14 of the
      // largest alpha (the amplitude then errs by at most 1e-14 alpha s / 2 relative: 1e-13 at
      // alpha s = 20, where it is e^-10), so a run's factors stand for the bins' own.
      double top = 0.0;
      for (double a : m.alpha) top = std::max(top, std::abs(a));
      const double tolerance = 1e-14 * top;
      for (int b = 0; b < static_cast<int>(m.alpha.size());) {
        Medium::Run run{b, 1, m.alpha[b], 0.0};
        if (b + 1 < static_cast<int>(m.alpha.size())) {
          run.step = m.alpha[b + 1] - m.alpha[b];
          run.count = 2;
          while (b + run.count < static_cast<int>(m.alpha.size()) &&
                 std::abs(m.alpha[b + run.count] - (run.alpha0 + run.count * run.step)) <=
                     tolerance) {
            ++run.count;
          }
        }
        m.runs.push_back(run);
        b += run.count;
      }
    }
    task.media.push_back(std::move(m));
  }
  const proto::Backing& backing = material.backing();
  if (backing.kind() == proto::Backing::LAMBERTIAN) {
    for (const proto::WavelengthBin& b : bins) {
      task.lambert_reflectance.push_back(SpectrumAt(backing.reflectance(), b.center_nm, 0.0));
    }
  }
  task.power_threshold = plan.power_threshold();
  task.coherent_cut = std::min(plan.power_threshold(), kCoherentCut);
  task.platelet_cut = std::min(plan.power_threshold(), kPlateletCut);
  task.max_depth = plan.max_depth();
  if (plan.has_scatter_splits()) task.scatter_splits = static_cast<int>(plan.scatter_splits());
  if (plan.has_surface_splits()) task.surface_splits = plan.surface_splits();
  if (plan.has_platelet_splits()) task.platelet_splits = static_cast<int>(plan.platelet_splits());
  // sampling.proto: the default tree's, never the split tree's (nor a plan's before issue 31).
  task.spectral_splits = plan.has_spectral_splits()   ? static_cast<int>(plan.spectral_splits())
                         : plan.scatter_splits() == 0 ? kSpectralSplits
                                                      : 0;
  task.layer_thickness.assign(geometry->media().size(), 0.0);
  for (int k = 0; k < layer_count && k + 1 < static_cast<int>(geometry->surfaces().size()); ++k) {
    task.layer_thickness[size_t(k + 1)] =
        geometry->surfaces()[size_t(k)].z_um - geometry->surfaces()[size_t(k + 1)].z_um;
  }
  task.platelet_trees = plan.platelet_trees();
  task.task_seed = proto::TaskSeed(plan.seed(), task_index);
  task.incident_dir = -DirectionFromAngles(incident.theta_deg(), incident.phi_deg());
  bool flat = geometry->periodic() && geometry->spheres().empty() &&
              geometry->platelets().empty() && task.lambert_reflectance.empty();
  for (const Surface& s : geometry->surfaces()) {
    flat &= s.kind == Surface::Kind::kFresnel && s.rough == nullptr;
  }
  // One ray tree serves every ray of a flat stack whose media are the same in every bin: its
  // Fresnel splits are wavelength independent. Per-bin media take the coherent stacks' closed
  // form instead, whatever the stack's geometry.
  task.translation_invariant = flat && !per_bin;
  // Coherent flat stacks: maximal runs of coherent layers k0..k1, between surfaces k0 and k1 + 1
  // (geometry.h numbering: layer k is medium k + 1, below surface k).
  task.stack_of_surface.assign(geometry->surfaces().size(), -1);
  if (!task.translation_invariant) {
    const std::vector<LayerCoherence> layers = ClassifyLayers(material, bins);
    const int n = static_cast<int>(layers.size());
    for (int k0 = 0; k0 < n;) {
      if (layers[k0].trace != LayerCoherence::Trace::kCoherentStack) {
        ++k0;
        continue;
      }
      int k1 = k0;
      while (k1 + 1 < n && layers[k1 + 1].trace == LayerCoherence::Trace::kCoherentStack) ++k1;
      CoherentStack st;
      st.top_surface = k0;
      st.bottom_surface = k1 + 1;
      st.upper = geometry->surfaces()[k0].upper;
      st.lower = geometry->surfaces()[k1 + 1].lower;
      st.films = k1 - k0 + 1;
      for (size_t b = 0; b < bins.size(); ++b) {
        for (int k = k0; k <= k1; ++k) {
          // Bouguer's alpha (1/um of intensity) as an extinction coefficient: alpha = 4 pi k /
          // lambda, lambda in um; N = n - i k in stack_optics.h's convention.
          // A per-bin medium's k is in its alpha already (MakeTask's media above).
          const Medium& m = task.media[k + 1];
          const double alpha = m.alpha.empty() ? 0.0 : m.alpha[b];
          const double kappa = alpha * bins[b].center_nm * 1e-3 / (4.0 * kPi);
          const double n = m.nk.empty() ? m.index : m.nk[b].real();
          st.film.push_back(
              {Complex(n, -kappa), proto::LayerThicknessUm(material.layers(k)) * 1000.0});
        }
      }
      const int id = static_cast<int>(task.stacks.size());
      for (int sfc = k0; sfc <= k1 + 1; ++sfc) task.stack_of_surface[sfc] = id;
      task.stacks.push_back(std::move(st));
      k0 = k1 + 1;
    }
  }
  // Platelets' per-bin coating and mica.
  task.platelet_coating.assign(geometry->media().size(), {});
  task.platelet_mica.assign(geometry->media().size(), {});
  for (int k = 0; per_bin && k < layer_count; ++k) {
    const proto::Layer& l = material.layers(k);
    if (!l.has_platelets()) continue;
    auto fill = [&](bool has, const proto::RefractiveIndex& r, std::vector<Complex>* out) {
      if (!has || !PerBinIndex(r)) return;
      const absl::StatusOr<std::vector<proto::OpticalConstant>> nk =
          proto::IndexPerBin(&r, 1.0, bins);
      if (!nk.ok()) return;
      for (const proto::OpticalConstant& c : *nk) out->push_back(c.complex());
    };
    fill(l.platelets().has_coating_refractive_index(), l.platelets().coating_refractive_index(),
         &task.platelet_coating[size_t(k + 1)]);
    fill(l.platelets().has_mica_refractive_index(), l.platelets().mica_refractive_index(),
         &task.platelet_mica[size_t(k + 1)]);
  }
  // Flakes: their faces in the matrix, a stack of no films (its surfaces are never used: nothing
  // is transmitted).
  task.flake_stack.assign(geometry->media().size(), -1);
  for (size_t i = 0; i < flake_medium.size(); ++i) {
    if (!flake_medium[i]) continue;
    CoherentStack st;
    st.upper = flake_matrix[i];
    st.lower = static_cast<int>(i);
    st.films = 0;
    task.flake_stack[i] = static_cast<int>(task.stacks.size());
    task.stacks.push_back(std::move(st));
  }
  // Every other flat boundary of a per-bin medium: a stack of no films, complex Fresnel per bin.
  for (size_t sfc = 0; per_bin && sfc < geometry->surfaces().size(); ++sfc) {
    const Surface& s = geometry->surfaces()[sfc];
    if (task.stack_of_surface[sfc] >= 0 || s.kind != Surface::Kind::kFresnel || s.rough ||
        s.lower < 0 || (task.media[s.upper].nk.empty() && task.media[s.lower].nk.empty())) {
      continue;
    }
    CoherentStack st;
    st.top_surface = st.bottom_surface = static_cast<int>(sfc);
    st.upper = s.upper;
    st.lower = s.lower;
    st.films = 0;
    task.stack_of_surface[sfc] = static_cast<int>(task.stacks.size());
    task.stacks.push_back(std::move(st));
  }
  task.azimuth_average = !flat && PlanAveragesOrientation(plan);
  task.polarimetric = plan.polarimetric();
  task.incident_horizontal = {-std::cos(Radians(incident.phi_deg())),
                              -std::sin(Radians(incident.phi_deg())), 0.0};
  return task;
}

void ChunkResult::Reset(int bins) {
  samples = storage::ExitSamples();
  samples.bins = bins;
  for (auto* v : {&reflected, &transmitted, &absorbed, &cut_off, &lost}) v->assign(bins, 0.0);
  segments = 0;
}

RayTreeTracer::RayTreeTracer(const Task& task, ChunkResult* out, std::vector<float>* segments)
    : t_(task),
      out_(out),
      segments_(segments),
      bins_(task.bins),
      top_z_(task.geometry->top_z()),
      platelets_(task.sigma_bins, task.platelet_cut, task.platelet_trees) {}

double RayTreeTracer::Peak(const double* amp) const {
  double peak = 0.0;
  for (int b = 0; b < bins_; ++b) peak = std::max(peak, amp[b] * amp[b]);
  return peak;
}

void RayTreeTracer::AddPower(std::vector<double>& sink, const Ray& r, const double* amp) const {
  const double s = FieldPower(r.e1, r.e2);
  for (int b = 0; b < bins_; ++b) sink[b] += amp[b] * amp[b] * s;
}

void RayTreeTracer::Spawn(const Ray& child, const double* amp, double peak, double cut_below,
                          Rng* rng) {
  const uint32_t max_depth =
      child.scattered ? t_.max_depth * kScatterDepthFactor : t_.max_depth * kCoherentDepthFactor;
  const double power = peak * FieldPower(child.e1, child.e2);
  if (power == 0.0) return;  // e.g. the reflection off an index-matched backing
  // Below kNegligiblePower a branch is cut whatever the event: it cannot matter, and its fields
  // would run into denormals.
  if (child.depth >= max_depth || power < std::max(cut_below, kNegligiblePower)) {
    AddPower(out_->cut_off, child, amp);
    return;
  }
  if (child.scattered && rng != nullptr && power < kScatterRoulette) {
    // Termination roulette (ray_tree.h, kScatterRoulette): unbiased, and the ledger's deviation
    // from its expectation is booked as cut_off, bin by bin.
    const double q = power / kScatterRoulette;
    const double s = FieldPower(child.e1, child.e2);
    if (rng->Uniform() >= q) {
      AddPower(out_->cut_off, child, amp);
      return;
    }
    const double grow = 1.0 / std::sqrt(q);
    const size_t at = next_amp_.size();
    next_.push_back(child);
    next_.back().group = ++next_group_;  // rouletted: a new coherence group (see Interact)
    next_amp_.insert(next_amp_.end(), amp, amp + bins_);
    for (int b = 0; b < bins_; ++b) {
      const double before = amp[b] * amp[b] * s;
      next_amp_[at + b] = amp[b] * grow;
      out_->cut_off[b] -= before / q - before;
    }
    next_.back().peak = Peak(&next_amp_[at]);
    return;
  }
  next_.push_back(child);
  next_.back().peak = peak;
  next_amp_.insert(next_amp_.end(), amp, amp + bins_);
}

void RayTreeTracer::Kept(const Medium& m, double distance, double* kept) const {
  for (const Medium::Run& run : m.runs) {
    double* k = kept + run.first;
    if (run.alpha0 == 0.0 && run.step == 0.0) {
      std::fill(k, k + run.count, 1.0);
      continue;
    }
    k[0] = std::exp(-0.5 * run.alpha0 * distance);
    if (run.count == 1) continue;
    const double ratio = std::exp(-0.5 * run.step * distance);
    for (int i = 1; i < run.count; ++i) k[i] = k[i - 1] * ratio;
  }
}

// Bouguer's law: intensity falls as exp(-alpha s), the amplitude as exp(-alpha s / 2). A ray of a
// planar tree leaves a sink (its parallel partners absorb coherently); any other ray's absorbed
// power is booked at once.
double RayTreeTracer::Absorb(const Ray& r, double* amp, double distance) {
  const Medium& m = t_.media[r.medium];
  if (m.alpha.empty() || distance <= 0.0) return r.peak;
  const double s = FieldPower(r.e1, r.e2);
  scratch2_.resize(bins_);
  double* kept = scratch2_.data();  // amplitude factor per bin
  Kept(m, distance, kept);
  double peak = 0.0;
  if (r.scattered) {                   // booked at once, in one pass over the bins
    for (int b = 0; b < bins_; ++b) {  // branch-free (a clear bin books before - before = 0)
      const double before = amp[b] * amp[b] * s;
      amp[b] *= kept[b];
      const double after = amp[b] * amp[b];
      peak = std::max(peak, after);
      out_->absorbed[b] += before - after * s;
    }
    return peak;
  }
  scratch3_.resize(bins_);
  for (int b = 0; b < bins_; ++b) scratch3_[b] = 1.0 - kept[b] * kept[b];
  Sink(r, amp, scratch3_.data());
  for (int b = 0; b < bins_; ++b) amp[b] *= kept[b];
  return Peak(amp);
}

// `r` at the start of its segment (or where it enters a black backing), absorbing `fraction`.
void RayTreeTracer::Sink(const Ray& r, const double* amp, const double* fraction) {
  Exit e;
  e.group = r.group;
  e.medium = r.medium;
  e.dir = r.dir;
  e.path_ref = r.path - t_.media[r.medium].index * Dot(r.pos + r.shift - origin_, r.dir);
  e.e1 = r.e1;
  e.e2 = r.e2;
  sinks_.push_back(e);
  sink_amp_.insert(sink_amp_.end(), amp, amp + bins_);
  sink_fraction_.insert(sink_fraction_.end(), fraction, fraction + bins_);
}

// An opaque diffuse reflector: cosine-distributed, depolarised, reflectance rho(lambda) of the
// power and 1 - rho absorbed. It destroys coherence, so it starts a new coherence group.
void RayTreeTracer::Lambertian(const Ray& r, const double* amp, Rng& rng) {
  const double u1 = rng.Uniform(), u2 = rng.Uniform();
  const double rr = std::sqrt(u1), phi = 2.0 * kPi * u2;
  const Vec3 d = Normalize(Vec3(rr * std::cos(phi), rr * std::sin(phi), std::sqrt(1.0 - u1)));
  Ray c = r;
  if (t_.polarimetric) Depolarize(r, &c);
  c.dir = d;
  c.depth = r.depth + 1;
  c.group = ++next_group_;
  c.wraps = 0;
  c.scattered = true;
  const double s = FieldPower(r.e1, r.e2);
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
  Spawn(c, scratch_.data(), Peak(scratch_.data()), 0.0, &rng);
}

// Fresnel at a two-media surface (section 2.1). Planar surfaces met by a ray of a planar tree
// branch deterministically (their exits interfere; cut only far below the threshold). Anywhere
// else both children are traced while both carry at least the plan's power threshold and the
// incident ray has splits left; otherwise one child is chosen with probability proportional to
// its power and scaled so that it carries its parent's: power-conserving per event, so the
// energy ledger stays exact ray by ray (Fresnel is wavelength independent, so every bin agrees).
void RayTreeTracer::Interact(const Ray& r, const double* amp, double peak, const Event& ev,
                             Rng& rng) {
  if (ev.lambertian) {
    Lambertian(r, amp, rng);
    return;
  }
  if (ev.surface >= 0 && t_.stack_of_surface[ev.surface] >= 0) {
    InteractStack(r, amp, t_.stacks[t_.stack_of_surface[ev.surface]], ev, rng);
    return;
  }
  const bool from_upper = r.medium == ev.upper;
  const int other = from_upper ? ev.lower : ev.upper;
  const int other_instance = from_upper ? ev.lower_instance : ev.upper_instance;
  const Vec3 facing = Dot(r.dir, ev.normal) < 0.0 ? ev.normal : -ev.normal;
  InterfaceFrame& frame = frame_;  // a member: constructing one zeroes ~250 bytes per event
  ResolveAtInterface(r.dir, facing, t_.media[r.medium].index, t_.media[other].index, r.e1, r.e2,
                     &frame);
  const bool tir = frame.f.total_internal_reflection;
  // The children, formed only where they are traced: a roulette between them needs their
  // powers, from the frame, and the survivor's fields.
  auto reflected = [&] {
    Ray c = r;
    c.depth = r.depth + 1;
    c.wraps = 0;
    ReflectAtInterface(frame, &c.dir, &c.e1, &c.e2);
    // Off a sphere's outside: the reflection leaves it outwards.
    if (from_upper && r.instance < 0 && other_instance >= 0) c.left_sphere = other_instance;
    return c;
  };
  auto transmitted = [&] {
    Ray c = r;
    c.depth = r.depth + 1;
    c.wraps = 0;
    c.medium = other;
    c.instance = other_instance;
    TransmitAtInterface(frame, &c.dir, &c.e1, &c.e2);
    if (r.instance >= 0 && other_instance < 0) {
      // Out of a sphere, which the ray then skips -- unless it left an image beyond the tile and
      // is brought back into the tile, where that sphere is another image.
      const Vec3 shift = c.shift;
      t_.geometry->Wrap(&c.pos, &c.shift);
      if (c.shift.x == shift.x && c.shift.y == shift.y) c.left_sphere = r.instance;
    }
    return c;
  };
  bool has_trans = !tir;
  if (has_trans && t_.media[other].black) {
    const Ray trans = transmitted();
    if (r.scattered) {
      AddPower(out_->absorbed, trans, amp);
    } else {
      scratch2_.assign(bins_, 1.0);
      Sink(trans, amp, scratch2_.data());
    }
    has_trans = false;
  }
  // Planar trees are a translation-invariant task's (its one tree is exact); elsewhere coherence
  // lives in the coherent stacks (InteractStack), and a flat boundary outside them -- of a layer
  // too thick to be coherent, or of a single interface -- is a Fresnel event like any other.
  if (ev.planar && !r.scattered && t_.translation_invariant) {
    Spawn(reflected(), amp, peak, t_.coherent_cut);
    if (has_trans) Spawn(transmitted(), amp, peak, t_.coherent_cut);
    return;
  }
  if (!has_trans) {
    Ray refl = reflected();
    refl.scattered = true;
    Spawn(refl, amp, peak, 0.0, &rng);
    return;
  }
  const double fr = frame.ReflectedPower(), ft = frame.TransmittedPower();
  // plan.surface_splits: a ray met from the ambient (the incident ray at a rough top, or an exit
  // that meets the rough top again) splits whatever the budget. Its reflection stays in the
  // ambient and leaves in a segment or two, so the split costs almost nothing, while roulette
  // would draw the weak specular reflection (a few % of the power) once in ~30 rays at ~30x its
  // weight: the specular lobe's variance, for free. The reverse (from inside) is not split: there
  // the weak child is the internal reflection, a whole path through the paint for a few % of
  // the power, which roulette follows in proportion at no variance worth its cost.
  const bool surface = t_.surface_splits && r.medium == 0;
  // Issue 31: past the budget, a split where the transmitted child's medium would part the bins
  // (kSpectralSplits says why).
  const bool spectral = !surface && splits_left_ <= 0 && spectral_splits_left_ > 0 &&
                        SpectralDivergence(amp, peak, frame, other, other_instance);
  if ((surface || splits_left_ > 0 || spectral) && peak * fr >= t_.power_threshold &&
      peak * ft >= t_.power_threshold) {
    if (spectral) {
      --spectral_splits_left_;
    } else if (!surface) {
      --splits_left_;
    }
    Ray refl = reflected(), trans = transmitted();
    refl.scattered = trans.scattered = true;
    if (ev.planar) {
      // Children of a flat boundary may leave parallel to their relatives (a specular exit and
      // the light reflected below it), and across a layer too thick to be coherent they add in
      // power, as their relatives that meet a scatterer do: new groups keep the ledger's two
      // sides alike (issue 25).
      refl.group = ++next_group_;
      trans.group = ++next_group_;
    }
    Spawn(refl, amp, peak, 0.0, &rng);
    Spawn(trans, amp, peak, 0.0, &rng);
    return;
  }
  if (!(fr + ft > 0.0)) return;
  const bool pick_r = rng.Uniform() * (fr + ft) < fr;
  Ray c = pick_r ? reflected() : transmitted();
  c.scattered = true;
  const double scale = std::sqrt((fr + ft) / (pick_r ? fr : ft));
  c.e1 = c.e1 * scale;
  c.e2 = c.e2 * scale;
  // Issue 9 item 4: the survivor starts a new coherence group. Roulette is unbiased in power
  // only: with probability p the field becomes E / sqrt(p), so a cross term it entered would
  // have expectation sqrt(p) Re(E . conj(E')) instead of Re(E . conj(E')) -- biased in either
  // direction, and the more so the rarer the pick. Entering with the unscaled E would instead
  // give p Re(...) and need the self term rescaled apart. A new group keeps every exit's power
  // exactly unbiased and drops only the interference of a rouletted branch with its relatives;
  // these are scattered paths (rough facets, spheres, platelets already behind them), whose
  // relative phases vary across a bin, so that interference mostly averages out in any case.
  // When the other child carries nothing (an index-matched interface, r = 0) there was no
  // choice and no scaling, and the ray stays in its group.
  if (fr > 0.0 && ft > 0.0) c.group = ++next_group_;
  Spawn(c, amp, peak, 0.0, &rng);
}

bool RayTreeTracer::SpectralDivergence(const double* amp, double peak, const InterfaceFrame& frame,
                                       int medium, int instance) {
  const Medium& m = t_.media[size_t(medium)];
  if (m.alpha.empty() || !(peak > 0.0)) return false;
  // The refracted direction's cosine (Snell); a sphere's chord along it is 2 R cos(theta_t), a
  // layer's crossing its thickness / cos(theta_t).
  const double eta = frame.n1 / frame.n2;
  const double ct2 = 1.0 - eta * eta * (1.0 - frame.ci * frame.ci);
  if (!(ct2 > 0.0)) return false;
  const double ct = std::sqrt(ct2);
  double length = 0.0;
  if (instance >= 0) {
    length = 2.0 * t_.geometry->spheres()[size_t(instance)].shape.radius * ct;
  } else if (t_.layer_thickness[size_t(medium)] > 0.0) {
    length = t_.layer_thickness[size_t(medium)] / ct;
  } else {
    return false;
  }
  scratch3_.resize(bins_);
  double* kept = scratch3_.data();  // amplitude factors: K_b = kept_b^2
  Kept(m, length, kept);
  double top = 0.0;
  for (int b = 0; b < bins_; ++b) {
    if (amp[b] > 0.0) top = std::max(top, kept[b] * kept[b]);
  }
  if (!(top > 0.0)) return false;  // it takes every bin the ray carries alike
  for (int b = 0; b < bins_; ++b) {
    if (amp[b] * amp[b] * (1.0 - kept[b] * kept[b] / top) >= kSpectralContrast * peak) return true;
  }
  return false;
}

void RayTreeTracer::BookBeamResidual(const double* amp, double in_power,
                                     std::vector<double>& sink) {
  for (int b = 0; b < bins_; ++b) {
    if (!(amp[b] > 0.0)) continue;
    double out = 0.0;
    for (const PlateletBeam& beam : beams_) out += beam.power[b];
    sink[b] += amp[b] * amp[b] * in_power * (1.0 - out);
  }
}

bool RayTreeTracer::BeamsAbove(const double* amp, double in_power) const {
  for (const PlateletBeam& beam : beams_) {
    double p = 0.0;
    for (int b = 0; b < bins_; ++b) p = std::max(p, amp[b] * amp[b] * in_power * beam.power[b]);
    if (p < t_.power_threshold) return false;
  }
  return true;
}

RayTreeTracer::Ray RayTreeTracer::BeamChild(const Ray& r, const PlateletBeam& beam, double scale,
                                            int medium) const {
  Ray c = r;
  c.pos = beam.point;
  t_.geometry->Wrap(&c.pos, &c.shift);
  c.dir = beam.dir;
  c.e1 = beam.e1 * scale;
  c.e2 = beam.e2 * scale;
  c.depth = r.depth + 1;
  c.wraps = 0;
  c.instance = -1;
  c.left_sphere = -1;
  c.medium = medium;
  c.scattered = true;
  return c;
}

template <typename ChildOf>
void RayTreeTracer::SpawnBeams(const double* amp, bool split, Rng& rng, ChildOf child_of) {
  scratch_.resize(bins_);
  if (split) {
    for (const PlateletBeam& beam : beams_) {
      for (int b = 0; b < bins_; ++b) scratch_[b] = amp[b] * std::sqrt(beam.power[b]);
      Ray c = child_of(beam);
      c.group = ++next_group_;  // the beam's interference is summed already
      Spawn(c, scratch_.data(), Peak(scratch_.data()), 0.0, &rng);
    }
    return;
  }
  const double u = rng.Uniform();
  scratch2_.assign(bins_, -1.0);  // chosen beam per bin
  for (int b = 0; b < bins_; ++b) {
    double total = 0.0;
    for (const PlateletBeam& beam : beams_) total += beam.power[b];
    double acc = 0.0;
    for (size_t c = 0; c < beams_.size(); ++c) {
      acc += beams_[c].power[b];
      if (u * total < acc || c + 1 == beams_.size()) {
        scratch2_[b] = static_cast<double>(c);
        break;
      }
    }
    scratch_[b] = total;
  }
  for (size_t c = 0; c < beams_.size(); ++c) {
    std::vector<double>& a = scratch3_;
    a.assign(bins_, 0.0);
    bool any = false;
    for (int b = 0; b < bins_; ++b) {
      if (scratch2_[b] != static_cast<double>(c) || !(scratch_[b] > 0.0)) continue;
      a[b] = amp[b] * std::sqrt(scratch_[b]);
      any = true;
    }
    if (!any) continue;
    Ray child = child_of(beams_[c]);
    child.group = ++next_group_;
    Spawn(child, a.data(), Peak(a.data()), 0.0, &rng);
  }
}

// A platelet: its internal tree (platelet_optics.h) returns one beam per exit direction and
// polarization, each with its own spectrum. What the truncated tree did not return -- the power
// of its cut branches and the interference they would have added, so possibly a little negative
// -- is counted as cut off: the platelet is lossless, so in minus out is exactly what truncation
// took. Beams are traced deterministically for the first platelet an incident ray meets (if all
// carry at least the threshold); after that Russian roulette per bin (SpawnBeams).
void RayTreeTracer::InteractFlake(const Ray& r, const double* amp, const Event& ev,
                                  const PlateletBody& body, Rng& rng) {
  // The face met: axis 0, 1, 2 of the platelet's frame (u, v, n), outwards on `side`.
  const PlateletInclusion& p = body.shape;
  const Vec3 axis = ev.axis == 0 ? p.u : ev.axis == 1 ? p.v : p.n;
  Event face = ev;
  face.normal = axis * static_cast<double>(ev.side);
  InteractStack(r, amp, t_.stacks[size_t(t_.flake_stack[size_t(body.flake)])], face, rng);
}

void RayTreeTracer::InteractPlatelet(const Ray& r, const double* amp, const Event& ev, Rng& rng) {
  const PlateletBody& body = t_.geometry->platelets()[ev.platelet];
  if (body.flake >= 0) {
    InteractFlake(r, amp, ev, body, rng);
    return;
  }
  active_.resize(bins_);
  for (int b = 0; b < bins_; ++b) active_[b] = amp[b] > 0.0;
  PlateletIndices indices = body.indices;
  if (!t_.platelet_coating[size_t(body.matrix)].empty()) {
    indices.coating_bins = &t_.platelet_coating[size_t(body.matrix)];
  }
  if (!t_.platelet_mica[size_t(body.matrix)].empty()) {
    indices.mica_bins = &t_.platelet_mica[size_t(body.matrix)];
  }
  platelets_.Trace(body.shape, indices, ev.point, r.dir, r.e1, r.e2, ev.axis, ev.side, active_, rng,
                   &beams_);
  const double in_power = FieldPower(r.e1, r.e2);
  BookBeamResidual(amp, in_power, out_->cut_off);
  if (beams_.empty()) return;
  const double scale = std::sqrt(in_power);
  auto child_of = [&](const PlateletBeam& beam) { return BeamChild(r, beam, scale, body.matrix); };
  const bool all_above = BeamsAbove(amp, in_power);
  const bool split = platelet_splits_left_ > 0 && all_above;
  if (split) --platelet_splits_left_;
  SpawnBeams(amp, split, rng, child_of);
}

// A coherent flat stack met from outside (issue 25 item 1): the whole stack's Airy series in
// closed form per bin (stack_optics.h), for the ray's s and p powers in its plane of incidence,
// so whatever meets it -- the incident ray, light scattered below it, a ray refracted by a rough
// interface above it, split or rouletted -- sees its interference. It leaves as up to four beams,
// reflected and transmitted, s and p (item 2: each with its own spectrum, so the next Fresnel
// event sees every bin's split), each a new coherence group; the films' absorption is booked at
// once, and so is what a black half-space below takes. The beams split as a Fresnel event does
// (Interact): every one from the ambient (plan.surface_splits) or within the incident ray's
// split budget, else Russian roulette per bin (SpawnBeams).
void RayTreeTracer::InteractStack(const Ray& r, const double* amp, const CoherentStack& st,
                                  const Event& ev, Rng& rng) {
  const bool down = r.medium == st.upper;
  const int exit_medium = down ? st.lower : st.upper;
  const Vec3 facing = Dot(r.dir, ev.normal) < 0.0 ? ev.normal : -ev.normal;
  const double ci = std::clamp(-Dot(r.dir, facing), 0.0, 1.0);
  const Vec3 s = SDirection(r.dir, facing);
  const Vec3 p_i = Cross(s, r.dir);
  const double in_power = FieldPower(r.e1, r.e2);
  if (!(in_power > 0.0)) return;
  const Complex es[2] = {Project(r.e1, s), Project(r.e2, s)};
  const Complex ep[2] = {Project(r.e1, p_i), Project(r.e2, p_i)};
  const double ws = 0.5 * (std::norm(es[0]) + std::norm(es[1])) / in_power;
  const double wp = 0.5 * (std::norm(ep[0]) + std::norm(ep[1])) / in_power;
  const Medium& in_medium = t_.media[r.medium];
  const Medium& ex_medium = t_.media[exit_medium];
  const double n0 = in_medium.index, ne = ex_medium.index;
  const bool black = ex_medium.black;
  // Per bin: <R_s>, <R_p>, <T_s>, <T_p>, with the films in the order the ray meets them.
  static_assert(kMaxStackFilms >= proto::kMaxLayers, "a stack may hold every layer");
  const int count = st.films;
  stack_films_.resize(count);
  StackFilm* films = stack_films_.data();
  std::vector<double>& sums = power_;
  sums.assign(4 * bins_, 0.0);
  for (int b = 0; b < bins_; ++b) {
    if (!(amp[b] > 0.0)) continue;
    for (int j = 0; j < count; ++j) {
      films[j] = st.film[b * st.films + (down ? j : st.films - 1 - j)];
    }
    // Per-bin media (issue 28): the bin's N; an absorbing incident medium meets the stack with
    // its real part (its k attenuates along the path, Propagate).
    const double n0_b = in_medium.nk.empty() ? n0 : in_medium.nk[b].real();
    const Complex ne_b = ex_medium.nk.empty() ? Complex(ne) : ex_medium.nk[b];
    const StackPowers pw = stack_.Average(n0_b, ne_b, ci, films, count, t_.sigma_bins[b].lo,
                                          t_.sigma_bins[b].hi, kStackTolerance);
    double* o = &sums[4 * b];
    o[0] = pw.rs, o[1] = pw.rp, o[2] = pw.ts, o[3] = pw.tp;
    if (!ex_medium.opaque.empty() && ex_medium.opaque[b]) o[2] = o[3] = 0.0;  // absorbed in it
  }
  // The transmitted direction (Snell between the outer media) and where it leaves the stack:
  // the far surface, shifted by the refracted walk through the films.
  const double eta = n0 / ne, sin2t = eta * eta * (1.0 - ci * ci);
  const bool through = sin2t < 1.0;
  Vec3 t_dir, t_point = ev.point;
  if (through) {
    const double ct = std::sqrt(1.0 - sin2t);
    t_dir = Unit(r.dir * eta + facing * (eta * ci - ct));
    const double h = std::sqrt(r.dir.x * r.dir.x + r.dir.y * r.dir.y);
    const double walk = StackWalkUm(n0, ci, films, count);
    if (h > 0.0) t_point = t_point + Vec3(r.dir.x / h, r.dir.y / h, 0.0) * walk;
    t_point.z = t_.geometry->surfaces()[down ? st.bottom_surface : st.top_surface].z_um;
  }
  const Vec3 r_dir = Unit(r.dir + facing * (2.0 * ci));
  beams_.clear();
  // A beam of bins [first, last) of power `which` (R_s, R_p, T_s, T_p) along dir from point.
  auto emit = [&](int which, const Vec3& dir, const Vec3& point, int first, int last) {
    const bool refl = which < 2, is_s = which % 2 == 0;
    const double w = is_s ? ws : wp;
    PlateletBeam beam;
    beam.power.assign(bins_, 0.0);
    bool any = false;
    for (int b = first; b < last; ++b) {
      beam.power[b] = w * sums[4 * b + which];
      any |= beam.power[b] > 0.0;
    }
    if (!any) return;
    const Vec3 basis = is_s ? s : Cross(s, dir);
    const Complex* c = is_s ? es : ep;
    const double norm = 1.0 / std::sqrt(w * in_power);  // FieldPower 1
    beam.point = point;
    beam.dir = dir;
    beam.e1 = Scaled(basis, c[0] * norm);
    beam.e2 = Scaled(basis, c[1] * norm);
    beam.transmitted = !refl;
    beams_.push_back(std::move(beam));
  };
  // Dispersion (issue 28): where n varies across the spectrum on either side, the transmitted
  // light leaves in one direction per run of bins of equal indices (per bin, for a table or a
  // formula), each run its own beam; the reflection keeps the mirror direction for all.
  const bool dispersive = in_medium.dispersive || ex_medium.dispersive;
  for (int which = 0; which < 4; ++which) {
    const bool refl = which < 2;
    const double w = which % 2 == 0 ? ws : wp;
    if (!(w > 1e-15) || (!refl && black)) continue;
    if (refl) {
      emit(which, r_dir, ev.point, 0, bins_);
    } else if (!dispersive) {
      if (through) emit(which, t_dir, t_point, 0, bins_);
    } else {
      for (int first = 0; first < bins_;) {
        const double n0_b = in_medium.nk.empty() ? n0 : in_medium.nk[first].real();
        const double ne_b = ex_medium.nk.empty() ? ne : ex_medium.nk[first].real();
        int last = first + 1;
        while (last < bins_ && (in_medium.nk.empty() ? n0 : in_medium.nk[last].real()) == n0_b &&
               (ex_medium.nk.empty() ? ne : ex_medium.nk[last].real()) == ne_b) {
          ++last;
        }
        const double eta_b = n0_b / ne_b, sin2t_b = eta_b * eta_b * (1.0 - ci * ci);
        if (sin2t_b < 1.0) {
          const double ct = std::sqrt(1.0 - sin2t_b);
          const Vec3 dir = Unit(r.dir * eta_b + facing * (eta_b * ci - ct));
          for (int j = 0; j < count; ++j) {
            films[j] = st.film[first * st.films + (down ? j : st.films - 1 - j)];
          }
          Vec3 point = ev.point;
          const double h = std::sqrt(r.dir.x * r.dir.x + r.dir.y * r.dir.y);
          const double walk = StackWalkUm(n0_b, ci, films, count);
          if (h > 0.0) point = point + Vec3(r.dir.x / h, r.dir.y / h, 0.0) * walk;
          point.z = t_.geometry->surfaces()[down ? st.bottom_surface : st.top_surface].z_um;
          emit(which, dir, point, first, last);
        }
        first = last;
      }
    }
  }
  // The ledger: the films' absorption, what the black half-space takes, and the rounding of a
  // polarization too weak to form a beam -- in minus the beams' power, bin by bin.
  BookBeamResidual(amp, in_power, out_->absorbed);
  if (beams_.empty()) return;
  const double scale = std::sqrt(in_power);
  auto child_of = [&](const PlateletBeam& beam) {
    return BeamChild(r, beam, scale, beam.transmitted ? exit_medium : r.medium);
  };
  const bool surface = t_.surface_splits && r.medium == 0;
  const bool all_above = BeamsAbove(amp, in_power);
  const bool split = (surface || splits_left_ > 0) && all_above;
  if (split && !surface) --splits_left_;
  SpawnBeams(amp, split, rng, child_of);
}

void RayTreeTracer::Record(const Ray& r, const double* amp) {
  Exit e;
  e.group = r.group;
  e.medium = -1;
  e.dir = r.dir;
  // Far-field reference (2.2): subtract the projection of the unwrapped exit point onto the
  // direction, times the outside index, so parallel exits are compared on one wavefront plane.
  e.path_ref = r.path - t_.media[r.medium].index * Dot(r.pos + r.shift - origin_, r.dir);
  e.e1 = r.e1;
  e.e2 = r.e2;
  e.depolarized = r.depolarized;
  std::copy(r.row, r.row + 4, e.row);
  exits_.push_back(e);
  exit_amp_.insert(exit_amp_.end(), amp, amp + bins_);
}

// One traversal of a medium, from the ray's last interaction to its next (through any number of
// side walls), then the interaction. Absorption is applied once for the whole traversal, so the
// parallel members of a planar tree absorb equal fractions and their sinks can interfere.
void RayTreeTracer::Propagate(const Ray& start, double* amp, Rng& rng) {
  Ray ray = start;
  double travelled = 0.0;
  for (;;) {
    const Event ev = t_.geometry->Next(ray.pos, ray.dir, ray.medium, ray.instance, ray.left_sphere);
    ray.left_sphere = -1;  // past its first query (or wrapped): the children set their own
    ++out_->segments;
    if (segments_) {
      const float seg[6] = {static_cast<float>(ray.pos.x), static_cast<float>(ray.pos.y),
                            static_cast<float>(ray.pos.z), static_cast<float>(ray.dir.x),
                            static_cast<float>(ray.dir.y), static_cast<float>(ray.dir.z)};
      segments_->insert(segments_->end(), seg, seg + 6);
    }
    if (ev.kind == Event::Kind::kMiss) {
      Absorb(start, amp, travelled);
      AddPower(out_->lost, ray, amp);
      return;
    }
    travelled += ev.distance;
    ray.path += t_.media[ray.medium].index * ev.distance;
    ray.pos = ev.point;
    ray.shift += ev.lattice_shift;
    if (ev.kind == Event::Kind::kSide) {
      // The empty ambient above the sample has no sides; DISCARD loses rays that leave the
      // sample itself (the paper's 2 mm section).
      const bool above_sample = ray.medium == 0 && ray.pos.z >= top_z_;
      if ((!t_.geometry->periodic() && !above_sample) || ++ray.wraps > kMaxWraps) {
        Absorb(start, amp, travelled);
        AddPower(out_->lost, ray, amp);
        return;
      }
      continue;
    }
    const double peak = Absorb(start, amp, travelled);
    switch (ev.kind) {
      case Event::Kind::kEscape:
        Record(ray, amp);
        return;
      case Event::Kind::kPlatelet:
        InteractPlatelet(ray, amp, ev, rng);
        return;
      default:
        Interact(ray, amp, peak, ev, rng);
        return;
    }
  }
}

// Waves of one level that coincide (paths through the same films in another order) are one
// wave: their fields add. Only rays of planar trees can coincide.
void RayTreeTracer::MergeLevel() {
  const size_t n = next_.size();
  if (n < 2) return;
  order_.clear();
  for (size_t i = 0; i < n; ++i) {
    if (!next_[i].scattered) order_.push_back(i);
  }
  if (order_.size() < 2) return;
  std::sort(order_.begin(), order_.end(), [&](size_t a, size_t b) {
    if (next_[a].path != next_[b].path) return next_[a].path < next_[b].path;
    return a < b;
  });
  dead_.assign(n, 0);
  bool merged = false;
  for (size_t i = 0; i < order_.size(); ++i) {
    if (dead_[order_[i]]) continue;
    Ray& a = next_[order_[i]];
    const double* aa = &next_amp_[order_[i] * bins_];
    for (size_t j = i + 1; j < order_.size(); ++j) {
      Ray& b = next_[order_[j]];
      if (b.path - a.path > kSameWave) break;
      if (dead_[order_[j]] || b.medium != a.medium || b.instance != a.instance ||
          b.group != a.group || Length(b.dir - a.dir) > 1e-12 ||
          Length((b.pos + b.shift) - (a.pos + a.shift)) > kSameWave) {
        continue;
      }
      const double* ba = &next_amp_[order_[j] * bins_];
      bool same_amp = true;
      for (int k = 0; k < bins_ && same_amp; ++k) {
        same_amp = std::abs(aa[k] - ba[k]) <= 1e-12 * std::max(aa[k], ba[k]);
      }
      if (!same_amp) continue;
      a.e1 = a.e1 + b.e1;
      a.e2 = a.e2 + b.e2;
      dead_[order_[j]] = 1;
      merged = true;
    }
  }
  if (!merged) return;
  size_t w = 0;
  for (size_t i = 0; i < n; ++i) {
    if (dead_[i]) continue;
    if (w != i) {
      next_[w] = next_[i];
      std::copy(next_amp_.begin() + i * bins_, next_amp_.begin() + (i + 1) * bins_,
                next_amp_.begin() + w * bins_);
    }
    ++w;
  }
  next_.resize(w);
  next_amp_.resize(w * bins_);
}

void RayTreeTracer::TraceIncident(uint64_t ray_index) {
  Rng rng(proto::RaySeed(t_.task_seed, ray_index));
  const double w = t_.geometry->tile_width_um();
  Ray r;
  r.pos = {w * rng.Uniform(), w * rng.Uniform(), top_z_ + kStartHeightUm};
  r.dir = t_.incident_dir;
  if (t_.azimuth_average) {  // the tile turned by -psi: the ray turned by +psi in its frame
    const double psi = 2.0 * kPi * rng.Uniform();
    turn_cos_ = std::cos(psi);
    turn_sin_ = std::sin(psi);
    r.dir = {turn_cos_ * r.dir.x - turn_sin_ * r.dir.y, turn_sin_ * r.dir.x + turn_cos_ * r.dir.y,
             r.dir.z};
  }
  r.medium = 0;
  // P is referenced to the incident wavefront plane through the ray's start, and P' to planes
  // through it too: only differences between the exits of one incident ray matter (2.2), and
  // positions relative to the start keep their rounding ~1e-16 um instead of ~1e-13 um of a
  // point a tile width away.
  origin_ = r.pos;
  r.path = 0.0;
  Vec3 b1, b2;
  TransverseBasis(r.dir, &b1, &b2);
  r.e1 = Scaled(b1, Complex(1.0, 0.0));  // natural light: two orthogonal fields of amplitude 1
  r.e2 = Scaled(b2, Complex(1.0, 0.0));
  if (t_.polarimetric) SetIncidentFrame(r.dir, b1, b2);
  next_group_ = 0;
  splits_left_ = t_.scatter_splits;
  platelet_splits_left_ = t_.platelet_splits;
  spectral_splits_left_ = t_.spectral_splits;
  exits_.clear();
  exit_amp_.clear();
  sinks_.clear();
  sink_amp_.clear();
  sink_fraction_.clear();
  level_.clear();
  level_amp_.clear();
  r.peak = 1.0;
  level_.push_back(r);
  level_amp_.assign(bins_, 1.0);
  const uint64_t platelet_segments = platelets_.segments();
  // Breadth first: a level holds every ray of one depth, so coinciding waves can merge.
  while (!level_.empty()) {
    next_.clear();
    next_amp_.clear();
    for (size_t i = 0; i < level_.size(); ++i) Propagate(level_[i], &level_amp_[i * bins_], rng);
    MergeLevel();
    std::swap(level_, next_);
    std::swap(level_amp_, next_amp_);
  }
  out_->segments += platelets_.segments() - platelet_segments;
  SumCoherently(ray_index);
}

// The cluster sum of Clusters when the members' paths lie on one lattice, P'_j = P'_0 + k_j D
// (within 1e-9 nm: a single flat film, whose members differ by whole round trips) and their
// amplitudes are the same in every bin (no absorption on the way): the pair terms then depend on
// the bins only through the lag l = k_j - k_k, so C_l = sum over pairs of a_j a_k E_j . conj(E_k)
// is summed once and each bin adds sum_l Re(C_l exp(i 2 pi sigma_c l D)) sinc(pi d_sigma l D):
// O(m^2) field products plus O(bins x lags) phases instead of O(m^2 x bins) (issue 9 item 5: a
// film near grazing incidence has hundreds of members); from kFftMembers members on a dense
// lattice the C_l come by FFT, O(lags log lags), and the phases by recurrence: a film at 89
// degrees then costs 3x, not 13x, what it costs at 30. Returns false (nothing written) when the
// members do not qualify.
bool RayTreeTracer::LatticeSum(const std::vector<Exit>& list, const std::vector<double>& amps,
                               const std::vector<size_t>& members, std::vector<double>& power) {
  const size_t nm = members.size();
  for (size_t jj = 0; jj < nm; ++jj) {
    const double* a = &amps[members[jj] * bins_];
    for (int b = 1; b < bins_; ++b) {
      if (a[b] != a[0]) return false;
    }
  }
  dpath_.resize(nm);
  double step = INFINITY;
  for (size_t jj = 0; jj < nm; ++jj) {
    dpath_[jj] = (list[members[jj]].path_ref - list[members[0]].path_ref) * 1000.0;
    const double ad = std::abs(dpath_[jj]);
    if (ad > 1e-6) step = std::min(step, ad);
  }
  if (!std::isfinite(step)) return false;
  lag_.resize(nm);
  double num = 0.0, den = 0.0;
  int64_t lo = 0, hi = 0;
  for (size_t jj = 0; jj < nm; ++jj) {
    const double k = std::round(dpath_[jj] / step);
    if (std::abs(k) > 1e6) return false;
    lag_[jj] = static_cast<int64_t>(k);
    num += k * dpath_[jj];
    den += k * k;
    lo = std::min(lo, lag_[jj]);
    hi = std::max(hi, lag_[jj]);
  }
  step = num / den;  // least squares over all members
  for (size_t jj = 0; jj < nm; ++jj) {
    if (std::abs(dpath_[jj] - static_cast<double>(lag_[jj]) * step) > 1e-7) return false;
  }
  const size_t lags = static_cast<size_t>(hi - lo) + 1;
  lagsum_.assign(lags, Complex(0.0, 0.0));
  double self = 0.0;
  // Dense: the members fill their lags (a film's round trips). A sparse lattice (members far
  // apart in path, up to 10^6 lags) keeps the pair loop and takes its phases one by one.
  const bool dense = lags <= 4 * nm;
  if (dense && nm >= kFftMembers) {
    // C_l is the autocorrelation of G_k = sum over members of lag k of a_j E_j (E1 and E2, three
    // components each: six sequences), sum_k G_{k+l} . conj(G_k), and the lag-0 term with the
    // self terms is |G|^2 / 2: zero-padded to n >= 2 lags (no wrap-around), it is the inverse
    // DFT of sum over the six sequences of |DFT(G)|^2. O(n log n) instead of O(m^2): a film near
    // grazing incidence has hundreds of members on one lattice.
    size_t n = 1;
    while (n < 2 * lags) n <<= 1;
    if (twiddle_.size() != n / 2) {
      twiddle_.resize(n / 2);
      for (size_t k = 0; k < n / 2; ++k) {
        twiddle_[k] = std::polar(1.0, -2.0 * kPi * static_cast<double>(k) / static_cast<double>(n));
      }
    }
    fft_.assign(6 * n, Complex(0.0, 0.0));
    for (size_t jj = 0; jj < nm; ++jj) {
      const Exit& e = list[members[jj]];
      const double a = amps[members[jj] * bins_];
      const size_t k = static_cast<size_t>(lag_[jj] - lo);
      const Complex c[6] = {e.e1.x, e.e1.y, e.e1.z, e.e2.x, e.e2.y, e.e2.z};
      for (int q = 0; q < 6; ++q) fft_[q * n + k] += c[q] * a;
    }
    for (int q = 0; q < 6; ++q) Fft(&fft_[q * n], n, twiddle_, false);
    for (size_t f = 0; f < n; ++f) {
      double s = 0.0;
      for (int q = 0; q < 6; ++q) s += std::norm(fft_[q * n + f]);
      fft_[f] = Complex(s, 0.0);
    }
    Fft(fft_.data(), n, twiddle_, true);
    const double inv = 1.0 / static_cast<double>(n);
    self = 0.5 * fft_[0].real() * inv;
    for (size_t l = 1; l < lags; ++l) lagsum_[l] = fft_[l] * inv;
  } else {
    for (size_t jj = 0; jj < nm; ++jj) {
      const Exit& ej = list[members[jj]];
      const double aj = amps[members[jj] * bins_];
      self += 0.5 * aj * aj * (Norm2(ej.e1) + Norm2(ej.e2));
      for (size_t kk = jj + 1; kk < nm; ++kk) {
        const Exit& ek = list[members[kk]];
        const double w = aj * amps[members[kk] * bins_];
        const Complex cross = (Hermitian(ej.e1, ek.e1) + Hermitian(ej.e2, ek.e2)) * w;
        const int64_t l = lag_[jj] - lag_[kk];
        if (l >= 0) {
          lagsum_[static_cast<size_t>(l)] += cross;
        } else {
          lagsum_[static_cast<size_t>(-l)] += std::conj(cross);
        }
      }
    }
  }
  for (int b = 0; b < bins_ && !dense; ++b) {
    double p = self + lagsum_[0].real();
    for (size_t l = 1; l < lags; ++l) {
      if (lagsum_[l] == Complex(0.0, 0.0)) continue;
      const double dp = static_cast<double>(l) * step;
      const Complex z = std::polar(1.0, 2.0 * kPi * t_.sigma_center[b] * dp);
      const double x = kPi * dp * t_.sigma_width[b];
      const double sinc =
          std::abs(x) < 1e-3 ? 1.0 - x * x / 6.0 + x * x * x * x / 120.0 : std::sin(x) / x;
      p += (lagsum_[l] * z).real() * sinc;
    }
    power[b] = p;
  }
  for (int b = 0; b < bins_ && dense; ++b) {
    double p = self + lagsum_[0].real();
    // exp(i 2 pi sigma_c l D) and exp(i pi d_sigma l D) by recurrence in l (re-seeded exactly
    // every kPhaseReseed lags): the sine of the latter over x is the sinc, with a relative error
    // of ~1e-16 / x_1 whatever l.
    const double x1 = kPi * step * t_.sigma_width[b];
    const double a1 = 2.0 * kPi * t_.sigma_center[b] * step;
    const Complex z1 = std::polar(1.0, a1), y1 = std::polar(1.0, x1);
    Complex z(1.0, 0.0), y(1.0, 0.0);
    for (size_t l = 1; l < lags; ++l) {
      if (l % kPhaseReseed == 0) {
        const double dl = static_cast<double>(l);
        z = std::polar(1.0, a1 * dl);
        y = std::polar(1.0, x1 * dl);
      } else {
        z = Mul(z, z1);
        y = Mul(y, y1);
      }
      const Complex c = lagsum_[l];
      if (c == Complex(0.0, 0.0)) continue;
      const double x = x1 * static_cast<double>(l);
      double sinc;
      if (x < 1e-3) {
        const double x2 = x * x;
        sinc = 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
      } else {
        sinc = y.imag() / x;
      }
      p += (c.real() * z.real() - c.imag() * z.imag()) * sinc;
    }
    power[b] = p;
  }
  return true;
}

// Section 2.2: exits of one incident ray with the same direction (within kSameDirection) and
// coherence group add field by field (E1 with E1, E2 with E2), with phase 2 pi sigma P'. Averaged
// over a bin of width d_sigma around sigma_c, the cross term of a pair with path difference dP
// becomes Re(E_j . conj(E_k) exp(i 2 pi sigma_c dP)) sinc(pi dP d_sigma) (DESIGN.md).
template <typename Emit>
void RayTreeTracer::Clusters(const std::vector<Exit>& list, const std::vector<double>& amps,
                             const std::vector<double>* fractions, Emit emit) {
  const size_t n = list.size();
  std::vector<int>& cluster = cluster_;
  std::vector<size_t>& heads = heads_;  // first member of each cluster, in order of appearance
  cluster.assign(n, -1);
  heads.clear();
  auto same_fraction = [&](size_t a, size_t b) {
    if (!fractions) return true;
    const double *fa = &(*fractions)[a * bins_], *fb = &(*fractions)[b * bins_];
    for (int k = 0; k < bins_; ++k) {
      if (std::abs(fa[k] - fb[k]) > 1e-12 * std::max(fa[k], fb[k])) return false;
    }
    return true;
  };
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < heads.size(); ++c) {
      const Exit& h = list[heads[c]];
      if (h.group == list[i].group && h.medium == list[i].medium &&
          Length(h.dir - list[i].dir) < kSameDirection && same_fraction(heads[c], i)) {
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
    // Per member and bin, exp(i 2 pi sigma_c d) and exp(i pi d_sigma d) (d: path relative to the
    // cluster's first member, nm): a pair's phase factor and its sinc's sine are then products
    // of these, so the m^2 pairs cost multiplications only instead of three transcendental
    // calls each (issue 9 item 5: near grazing a film's clusters hold hundreds of members).
    const size_t nm = members.size();
    if (nm >= 16 && LatticeSum(list, amps, members, power)) {
      for (double& p : power) p = std::max(p, 0.0);
      emit(heads[c], power);
      continue;
    }
    phase_.resize(nm * bins_);
    half_.resize(nm * bins_);
    dpath_.resize(nm);
    // A lone member (a scattered path's exit, most often) has no pair: no phase to compute.
    for (size_t jj = 0; jj < nm && nm > 1; ++jj) {
      const double d = (list[members[jj]].path_ref - list[members[0]].path_ref) * 1000.0;
      dpath_[jj] = d;
      for (int b = 0; b < bins_; ++b) {
        phase_[jj * bins_ + b] = std::polar(1.0, 2.0 * kPi * t_.sigma_center[b] * d);
        half_[jj * bins_ + b] = std::polar(1.0, kPi * t_.sigma_width[b] * d);
      }
    }
    for (size_t jj = 0; jj < nm; ++jj) {
      const Exit& ej = list[members[jj]];
      const double* aj = &amps[members[jj] * bins_];
      const double self = Norm2(ej.e1) + Norm2(ej.e2);
      for (int b = 0; b < bins_; ++b) power[b] += 0.5 * aj[b] * aj[b] * self;
      const Complex* zj = &phase_[jj * bins_];
      const Complex* yj = &half_[jj * bins_];
      for (size_t kk = jj + 1; kk < nm; ++kk) {
        const Exit& ek = list[members[kk]];
        const double* ak = &amps[members[kk] * bins_];
        const Complex cross = Hermitian(ej.e1, ek.e1) + Hermitian(ej.e2, ek.e2);
        const double dp_nm = dpath_[jj] - dpath_[kk];  // sigma is in 1/nm
        const Complex* zk = &phase_[kk * bins_];
        const Complex* yk = &half_[kk * bins_];
        for (int b = 0; b < bins_; ++b) {
          // exp(i 2 pi sigma_c dp) = z_j conj(z_k).
          const double c = zj[b].real() * zk[b].real() + zj[b].imag() * zk[b].imag();
          const double s = zj[b].imag() * zk[b].real() - zj[b].real() * zk[b].imag();
          const double re = cross.real() * c - cross.imag() * s;
          // sinc(pi dp d_sigma), its sine as Im(y_j conj(y_k)); the series where that
          // difference would lose digits.
          const double x = kPi * dp_nm * t_.sigma_width[b];
          double sinc;
          if (std::abs(x) < 1e-3) {
            const double x2 = x * x;
            sinc = 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
          } else {
            sinc = (yj[b].imag() * yk[b].real() - yj[b].real() * yk[b].imag()) / x;
          }
          // 2 x 1/2: the (j, k) and (k, j) terms together.
          power[b] += aj[b] * ak[b] * re * sinc;
        }
      }
    }
    for (double& p : power) p = std::max(p, 0.0);  // rounding only: a bin mean of |sum|^2
    emit(heads[c], power);
  }
}

void RayTreeTracer::SumCoherently(uint64_t ray_index) {
  Clusters(exits_, exit_amp_, nullptr, [&](size_t head, const std::vector<double>& power) {
    const Exit& h = exits_[head];
    const bool transmitted = h.dir.z < 0.0;
    Vec3 d = h.dir;
    if (t_.azimuth_average) {  // turned back by -psi into the sample's own frame
      d = {turn_cos_ * h.dir.x + turn_sin_ * h.dir.y, -turn_sin_ * h.dir.x + turn_cos_ * h.dir.y,
           h.dir.z};
    }
    if (t_.polarimetric) {
      const bool binned = ClusterMueller(members_, power.data());
      out_->samples.Add(d, transmitted, ray_index, power.data(), mueller_.data(), binned);
    } else {
      out_->samples.Add(d, transmitted, ray_index, power.data());
    }
    std::vector<double>& sink = transmitted ? out_->transmitted : out_->reflected;
    for (int b = 0; b < bins_; ++b) sink[b] += power[b];
  });
  if (sinks_.empty()) return;
  Clusters(sinks_, sink_amp_, &sink_fraction_, [&](size_t head, const std::vector<double>& power) {
    const double* f = &sink_fraction_[head * bins_];
    for (int b = 0; b < bins_; ++b) out_->absorbed[b] += power[b] * f[b];
  });
}

}  // namespace gonio::worker
