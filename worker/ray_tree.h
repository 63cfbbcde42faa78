// The ray tree of one incident ray (paper section 2; DESIGN.md "The optics model"): polarized,
// phase-tracking rays through the geometry of geometry.h, Fresnel splits, Bouguer absorption,
// Russian roulette, the exits summed coherently (2.2), and the per-bin energy ledger. Private to
// gonio_worker; TraceTask (tracer.cpp) drives it chunk by chunk.
#ifndef GONIO_WORKER_RAY_TREE_H_
#define GONIO_WORKER_RAY_TREE_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "fields.h"
#include "geometry.h"
#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/proto/plan.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/capture_tree.h"
#include "platelet_optics.h"
#include "stack_optics.h"

namespace gonio::worker {

// Deterministic two-way splits at scattering (non-planar) events per incident ray, by default;
// beyond them every such event plays Russian roulette (section 2: "below that, choose one
// branch"). None by default since issue 9: one path per ray inside a paint, with the events met
// from the ambient split (kSurfaceSplits) -- the same BRDF noise per ray as 8 splits at a sixth
// to a twentieth of the cost (tests/bench/time_to_accuracy_bench.cpp), and 1.2 times less
// albedo noise per CPU second. The tracer before it split 8 times, and the first platelet hit.
inline constexpr int kScatterSplits = 0;
inline constexpr bool kSurfaceSplits = true;
// The same for platelets, whose every hit costs a whole thin-film tree: 1 would trace all the
// beams of an incident ray's first hit.
inline constexpr int kPlateletSplits = 0;
// Spectral splits (issue 31; plan.spectral_splits): past the scatter_splits budget, a Fresnel
// event whose transmitted child enters an absorbing sphere or layer traces both children when
// the medium would take at least kSpectralContrast of the ray's power in some bin more than it
// takes in the bin it spares most (SpectralDivergence), up to kSpectralSplits times per incident
// ray, for the default tree (no scatter_splits). Power-proportional roulette follows one child
// for every bin: right for bins the medium spares, where both children's futures are alike, but
// in the bins a pigment absorbs nearly all that comes back out went by the weak reflection off a
// sphere, which roulette picks in a few % of the rays at the parent's whole power
// (tests/bench/spectral_efficiency_bench.cpp: the albedo's variance x CPU 1.6-1.7x the split
// tree's in paint-rough-3's 550-770 nm bins without them, 0.35-0.8x with one; two cost more than
// they save, 0.43-1.03x). Events that carry a path across several spheres are not split again:
// by then the bins the pigment absorbs carry little.
inline constexpr int kSpectralSplits = 1;
inline constexpr double kSpectralContrast = 0.5;
// Planar (flat-layer and platelet) trees are cut at min(plan threshold, this), relative to the
// incident power: a cut branch drops the interference cross terms it would have added, which
// are of order 2 sqrt(cut), so the coherent sums balance to ~1e-7 (paths with the same film
// traversals are merged, which keeps these trees small).
inline constexpr double kCoherentCut = 1e-15;
// Planar trees, bounded by that cut already, may run this many times the plan's max_depth (a
// film at grazing incidence reflects most of its light at every bounce).
inline constexpr uint32_t kCoherentDepthFactor = 16;
// Scattered rays (issue 9 item 2): the splitting roulette of Interact conserves power, so a
// scattered ray ends only by absorption or escape, and light trapped by total internal
// reflection in a weakly absorbing band is still bright at plan.max_depth. A scattered ray is
// therefore never cut for its depth while bright: below kScatterRoulette of the incident power
// it plays Russian roulette for termination (survives with probability power /
// kScatterRoulette, scaled up to exactly kScatterRoulette), and only at kScatterDepthFactor x
// plan.max_depth interactions is it cut (a safety bound, not a physical one). Each roulette
// books its deviation from the expectation -- +P when the ray dies, -(P/q - P) when it survives --
// as cut_off, so the ledger stays exact ray by ray while cut_off is zero in expectation and at
// most kScatterRoulette per event in magnitude.
inline constexpr double kScatterRoulette = 1e-4;
inline constexpr uint32_t kScatterDepthFactor = 64;

// Platelet trees are cut at min(plan threshold, this) of the power entering the platelet. What
// the cut drops (its power and its interference, measured as in minus out) is counted as cut
// off; at this level it is ~1e-6 of the hit's power at most, typically 1e-8.
inline constexpr double kPlateletCut = 1e-10;

struct Medium {
  double index = 1.0;
  std::vector<double> alpha;  // per bin, 1/um of intensity; empty when clear
  // Issue 28: N = n - i k per bin when the medium's RefractiveIndex varies or absorbs (empty:
  // `index` in every bin). Its k is in `alpha` too (4 pi k / lambda), and its flat boundaries
  // are met through zero-film CoherentStacks, complex Fresnel per bin; `index` is n at
  // proto::kReferenceWavelengthNm, for what needs one value (optical paths, a clear medium's
  // directions), and a dispersive medium's directions are per bin.
  std::vector<Complex> nk;
  // Per bin (empty: none): a half-space that absorbs whatever enters it (k >= kClearK).
  std::vector<char> opaque;
  // Re(nk) differs between bins: light refracted into or out of it takes one direction per bin
  // (InteractStack).
  bool dispersive = false;
  bool black = false;  // an ideal absorber: whatever enters is absorbed
  // alpha as runs of bins over which it is an arithmetic progression (a spectrum is linear
  // between its knots, and bins are equal): Bouguer's factors exp(-alpha_b s / 2) of a run are
  // then a geometric progression, two exp calls instead of one per bin (Absorb).
  struct Run {
    int first = 0, count = 0;
    double alpha0 = 0.0, step = 0.0;
  };
  std::vector<Run> runs;
};

// A half-space whose k is below this in a bin is clear there (an absorption length of at least
// lambda / (4 pi 1e-6), 4 cm at 500 nm, longer than any sample): what it transmits leaves as BTDF
// (water's k ~ 1e-9). From k = kClearK on it is opaque, absorbing all it transmits (a metal).
inline constexpr double kClearK = 1e-6;

// A coherent flat stack of a material that is not translation invariant (issue 25;
// gonio/worker/coherence.h says which layers): a ray meeting its top from above or its bottom
// from below gets the closed-form reflection and transmission of the whole stack per bin and
// polarization (stack_optics.h), as one optical element; no ray is traced inside it. A stack of
// no films is a single flat boundary of a per-bin medium (Medium::nk): complex Fresnel per bin.
struct CoherentStack {
  int top_surface = 0, bottom_surface = 0;  // geometry surfaces
  int upper = 0, lower = 0;                 // the media outside it, above and below
  int films = 0;                            // layers in it
  std::vector<StackFilm> film;              // bin-major, top to bottom: film[b * films + j]
};

// Read-only state shared by every chunk of a task.
struct Task {
  const SampleGeometry* geometry = nullptr;
  std::vector<Medium> media;
  int bins = 0;
  std::vector<double> sigma_center, sigma_width;  // 1/nm
  std::vector<SigmaBin> sigma_bins;
  std::vector<double> lambert_reflectance;  // per bin (LAMBERTIAN backing)
  double power_threshold = 0.0;
  double coherent_cut = 0.0;
  double platelet_cut = 0.0;
  uint32_t max_depth = 0;
  // Deterministic splits at scattering events per incident ray (plan.scatter_splits, unset:
  // kScatterSplits), and whether events met from the ambient split outside that budget
  // (plan.surface_splits; Interact says why).
  int scatter_splits = kScatterSplits;
  bool surface_splits = kSurfaceSplits;
  int platelet_splits = kPlateletSplits;  // plan.platelet_splits, unset: kPlateletSplits
  bool platelet_trees = false;            // plan.platelet_trees (platelet_optics.h)
  // plan.spectral_splits (MakeTask gives its default), and per geometry medium its thickness
  // (um) when it is a layer, else 0 (SpectralDivergence).
  int spectral_splits = 0;
  std::vector<double> layer_thickness;
  uint64_t task_seed = 0;
  Vec3 incident_dir;  // propagation direction, z < 0
  // A periodic stack of flat Fresnel boundaries (thin films, glass): no spheres, platelets,
  // rough or Lambertian surfaces. Its ray trees are deterministic and translation invariant --
  // every incident ray gives the same exits with the same relative phases (Snell's law keeps
  // n d_t, so P' differs between rays by one constant shared by all exits) and the same energy
  // -- so TraceTask traces one tree and reuses it for every ray (issue 9 item 5).
  bool translation_invariant = false;
  // Each incident ray meets the tile turned by its own random azimuth psi (its direction turned
  // by +psi in tile coordinates, its exits turned back by -psi): the BRDF averaged over the
  // sample's orientations (SamplingPlan.azimuth_average). Never for a translation-invariant task.
  bool azimuth_average = false;
  // The coherent flat stacks (none in a translation-invariant task, whose single ray tree is
  // exact), and per geometry surface the stack it bounds, or -1.
  std::vector<CoherentStack> stacks;
  std::vector<int> stack_of_surface;
  // Per geometry medium, the zero-film stack of a flake medium's faces in its matrix, or -1.
  std::vector<int> flake_stack;
  // Per geometry medium (a layer holding platelets), its platelets' coating and mica N per bin
  // when they vary or absorb (PlateletIndices::coating_bins); empty otherwise.
  std::vector<std::vector<Complex>> platelet_coating, platelet_mica;
  // Issue 32 (SamplingPlan.polarimetric): each exit also gets its Mueller matrix per bin
  // (ray_tree_polar.cpp). `incident_horizontal` is the horizontal direction the incident light
  // travels in, (-cos phi_i, -sin phi_i, 0): the Stokes frame of light along the normal
  // (storage/mueller.h).
  bool polarimetric = false;
  Vec3 incident_horizontal;
};

// The task's media and bins for a validated material, plan (after WithDefaults) and incident
// direction on `geometry` (which must outlive the task).
Task MakeTask(const SampleGeometry* geometry, const proto::Material& material,
              const proto::SamplingPlan& plan, uint32_t task_index,
              const proto::Direction& incident);

struct ChunkResult {
  storage::ExitSamples samples;
  std::vector<double> reflected, transmitted, absorbed, cut_off, lost;  // per bin, summed
  uint64_t segments = 0;

  void Reset(int bins);
};

// Per-chunk scratch: the levels of the ray tree (breadth first, so identical waves meet and
// merge), the exits of the current incident ray, and the platelet tracer. Buffers are reused
// from ray to ray: no allocation per segment once warm. Not thread-safe.
class RayTreeTracer {
 public:
  // `segments`, when given, receives every segment (origin x, y, z, direction x, y, z
  // as floats) for the throughput benchmark.
  RayTreeTracer(const Task& task, ChunkResult* out, std::vector<float>* segments = nullptr);

  // Traces incident ray `ray_index` (random stream proto::RaySeed(task_seed, ray_index)) and adds
  // its exits and energy to the chunk result.
  void TraceIncident(uint64_t ray_index);

 private:
  struct Ray {
    Vec3 pos;    // inside the tile
    Vec3 shift;  // accumulated lattice shift: the unwrapped position is pos + shift
    Vec3 dir;
    int medium = 0;
    int instance = -1;  // the sphere the ray is inside, or -1
    uint32_t depth = 0;
    uint32_t group = 0;  // coherence group: rays of different groups never interfere
    uint32_t wraps = 0;
    bool scattered = false;  // met a non-planar event: no longer part of a planar coherent tree
    // The sphere this ray has just left outwards from its surface, in this frame, or -1: its next
    // query skips it (SampleGeometry::Next). Propagate clears it after that query.
    int left_sphere = -1;
    // Peak of its amplitudes as queued (Spawn), so Propagate need not scan them again.
    double peak = 0.0;
    double path = 0.0;  // optical path length P (um) from the incident wavefront through 0
    CVec3 e1, e2;       // the two incoherent fields of natural light, power-scaled
    // Polarimetric tasks: a path that met a depolarizer (a Lambertian reflection) has lost its
    // Jones matrix; `row` is then the first row of its Mueller matrix at the first depolarizer,
    // per unit power there, and its fields are natural light (ray_tree_polar.cpp).
    bool depolarized = false;
    double row[4] = {1.0, 0.0, 0.0, 0.0};
  };
  // An exit (leaves the sample) or, for rays of planar trees, a sink: a segment through an
  // absorbing medium, or a wave entering a black backing. Parallel sinks of one incident ray
  // interfere like exits do -- a thin film over a black or absorbing substrate changes what it
  // absorbs -- so their absorbed power is summed coherently too.
  struct Exit {
    uint32_t group;
    int medium;  // sinks: the absorbing medium (exits: -1)
    Vec3 dir;
    double path_ref;  // P' (um): P referred to the far-field wavefront plane through the origin
    CVec3 e1, e2;
    bool depolarized = false;  // Ray::depolarized and Ray::row (polarimetric tasks)
    double row[4] = {1.0, 0.0, 0.0, 0.0};
  };

  // max over bins of amp^2: a ray's power in its brightest bin is Peak(amp) FieldPower(e1, e2)
  // (Fresnel splits are wavelength independent, so children inherit their parent's peak).
  double Peak(const double* amp) const;
  void AddPower(std::vector<double>& sink, const Ray& r, const double* amp) const;
  // Queues `child` for the next level, or cuts it (counted) at the depth bound or below
  // `cut_below`.
  // Scattered children may be terminated by Russian roulette (kScatterRoulette), drawing on `rng`.
  // `peak` is Peak(amp).
  void Spawn(const Ray& child, const double* amp, double peak, double cut_below,
             Rng* rng = nullptr);
  // `start` must stay put while it runs (it is a member of level_, and children go to next_).
  void Propagate(const Ray& start, double* amp, Rng& rng);
  void Interact(const Ray& r, const double* amp, double peak, const Event& ev, Rng& rng);
  // Whether the child transmitted at `frame` into `medium` (inside sphere `instance`, or -1) of a
  // ray of amplitudes `amp` (Peak(amp) = `peak`) diverges spectrally (kSpectralContrast):
  // crossing the medium once along that child's direction would take, in some bin b, at least
  // that share of the ray's peak power more than the bin it spares most -- max_b amp_b^2 (1 - K_b
  // / max K) >= kSpectralContrast peak, K_b the Bouguer factor over the sphere's chord or the
  // layer's thickness. Uses scratch3_.
  bool SpectralDivergence(const double* amp, double peak, const InterfaceFrame& frame, int medium,
                          int instance);
  void Lambertian(const Ray& r, const double* amp, Rng& rng);
  void InteractPlatelet(const Ray& r, const double* amp, const Event& ev, Rng& rng);
  // A metallic flake's face or edge (issue 28): complex Fresnel per bin, nothing transmitted.
  void InteractFlake(const Ray& r, const double* amp, const Event& ev, const PlateletBody& body,
                     Rng& rng);
  // A coherent flat stack met from outside (CoherentStack).
  void InteractStack(const Ray& r, const double* amp, const CoherentStack& st, const Event& ev,
                     Rng& rng);
  // The children of `r` along beams_ (powers per bin relative to its field power): every beam
  // when `split`, else Russian roulette per bin with one common random number -- bin b follows
  // beam c with probability P_cb / sum_c P_cb and carries all of the bin's power, so the ledger
  // stays exact in every bin and the bins follow one beam together wherever their spectra allow.
  // child_of(beam) forms a beam's ray (BeamChild); each child starts a new coherence group.
  template <typename ChildOf>
  void SpawnBeams(const double* amp, bool split, Rng& rng, ChildOf child_of);
  // For the bins the ray carries (amp > 0): its power minus the beams_', added to `sink`.
  void BookBeamResidual(const double* amp, double in_power, std::vector<double>& sink);
  // Whether every beam of beams_ carries at least the plan's power threshold in some bin.
  bool BeamsAbove(const double* amp, double in_power) const;
  // `r`'s child along `beam` (fields scaled by `scale`) in `medium`, scattered.
  Ray BeamChild(const Ray& r, const PlateletBeam& beam, double scale, int medium) const;
  // Returns Peak(amp) after it (the ray's own peak when nothing is absorbed).
  double Absorb(const Ray& r, double* amp, double distance);
  // exp(-alpha_b distance / 2) per bin of `m` into kept[0, bins).
  void Kept(const Medium& m, double distance, double* kept) const;
  void Record(const Ray& r, const double* amp);
  void MergeLevel();
  void SumCoherently(uint64_t ray_index);
  void Sink(const Ray& r, const double* amp, const double* fraction);
  // Groups `list` into clusters of coherent members (same group, medium and direction, and for
  // sinks the same absorbed fraction) and calls emit(head, power) with each cluster's
  // bin-averaged coherent power per bin.
  bool LatticeSum(const std::vector<Exit>& list, const std::vector<double>& amps,
                  const std::vector<size_t>& members, std::vector<double>& power);
  // Polarimetric tasks (ray_tree_polar.cpp): the incident ray's Stokes frame and field basis
  // (b1, b2, its two fields' directions); the first row of `r`'s Mueller matrix into `child`
  // as it meets a depolarizer; and the bin-averaged Mueller matrices of the coherent cluster
  // `members` of exits_ into mueller_: 16 per bin, element 0 of bin b set to power[b], and true;
  // or for a lone exit one matrix normalised by its M00 (bin b's is power[b] times it), false.
  void SetIncidentFrame(const Vec3& dir, const Vec3& b1, const Vec3& b2);
  void Depolarize(const Ray& r, Ray* child) const;
  bool ClusterMueller(const std::vector<size_t>& members, const double* power);
  // The 2x2 Jones matrix (row-major) of fields e1, e2 along `dir`, in the Stokes frames of the
  // incident light and of `dir`.
  void JonesOf(const CVec3& e1, const CVec3& e2, const Vec3& dir, Complex* j) const;
  template <typename Emit>
  void Clusters(const std::vector<Exit>& list, const std::vector<double>& amps,
                const std::vector<double>* fractions, Emit emit);

  const Task& t_;
  ChunkResult* out_;
  std::vector<float>* segments_;
  int bins_;
  double top_z_;
  PlateletTracer platelets_;
  StackAverager stack_;  // InteractStack's closed form
  std::vector<StackFilm> stack_films_;
  Vec3 origin_;  // the current incident ray's start: the reference point of P and P'
  // The current ray's azimuth turn (Task::azimuth_average).
  double turn_cos_ = 1.0, turn_sin_ = 0.0;
  int splits_left_ = 0, platelet_splits_left_ = 0, spectral_splits_left_ = 0;
  uint32_t next_group_ = 0;
  std::vector<Ray> level_, next_;
  std::vector<double> level_amp_, next_amp_;
  std::vector<Exit> exits_, sinks_;
  std::vector<double> exit_amp_, sink_amp_, sink_fraction_;
  std::vector<double> scratch_, scratch2_, scratch3_;
  std::vector<PlateletBeam> beams_;
  InterfaceFrame frame_;  // Interact's
  std::vector<char> active_;
  // MergeLevel's and SumCoherently's buffers, kept to avoid allocations per incident ray.
  std::vector<size_t> order_;
  std::vector<char> dead_;
  std::vector<int> cluster_;
  std::vector<size_t> heads_, members_;
  std::vector<double> power_;
  std::vector<Complex> phase_, half_, lagsum_, fft_, twiddle_;
  std::vector<double> dpath_;
  std::vector<int64_t> lag_;
  // Polarimetric tasks: the incident Stokes frame's projections on the fields' basis,
  // in_basis_[c][m] = x_c . b_m, the turned fallback horizontal, and ClusterMueller's buffers.
  double in_basis_[2][2] = {{1.0, 0.0}, {0.0, 1.0}};
  Vec3 horizontal_;
  std::vector<double> mueller_;
  std::vector<Complex> jones_, kron_;
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_RAY_TREE_H_
