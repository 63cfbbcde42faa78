// Building one per-angle capture tree from exiting rays (paper section 3.2).
#ifndef GONIO_STORAGE_CAPTURE_TREE_H_
#define GONIO_STORAGE_CAPTURE_TREE_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/capture.pb.h"
#include "gonio/sampling.pb.h"
#include "gonio/storage/transform.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

// Exiting rays of one task, after coherent summation, in a flat layout (one allocation per
// array, not per ray). power[i * bins + b] is the power of exit i in bin b as a fraction of ONE
// incident ray's power; the ratio of eq. 8 is the sum over a cell divided by the incident ray
// count. `direction` points away from the surface (z < 0 for transmitted light); `source` is the
// index of the incident ray the exit came from.
struct ExitSamples {
  int bins = 0;
  std::vector<Vec3> direction;
  std::vector<uint8_t> transmitted;
  std::vector<uint64_t> source;
  std::vector<double> power;
  // Polarimetric samples only (all empty otherwise): exit i's Mueller matrices (storage/mueller.h)
  // start at mueller[mueller_at[i]]: with mueller_binned[i], 16 per bin (bin-major, element 0 of
  // bin b equal to power[i * bins + b]); without, one matrix normalised by its M00, the same in
  // every bin (bin b's is power[i * bins + b] times it) -- a lone exit's, 1/bins of the memory.
  std::vector<double> mueller;
  std::vector<size_t> mueller_at;
  std::vector<uint8_t> mueller_binned;
  // Above 1: these are the exits of one ray (every source 0) standing for `repeat` rays, sources
  // 0 .. repeat - 1, with exactly these exits each: a translation-invariant task's, whose rays
  // all give the same exits (worker/tracer.cpp). BuildCaptureRecords counts them `repeat` times
  // -- sums, ray counts, the split tests and the variance -- without holding the copies.
  // Append writes the copies out first (Expand).
  uint64_t repeat = 1;

  size_t size() const { return direction.size(); }
  void Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray, const double* spectrum);
  // The same with the exit's Mueller matrices (16 per bin when `binned`, else 16 normalised):
  // every exit of a set has them or none.
  void Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray, const double* spectrum,
           const double* mueller16, bool binned);
  // Keeps order (deterministic concatenation). Both must have the same `bins`; an empty
  // ExitSamples with bins == 0 takes other's.
  void Append(const ExitSamples& other);
  // Writes out the copies a repeated set stands for -- copy r of each exit from ray source + r
  // -- and sets repeat to 1: the same exits, held explicitly (repeat times the memory).
  void Expand();
};

// Subdivision (3.2). The root octants always split; below them a cell splits into its four
// children when all of these hold:
//  - it holds at least `min_rays` exits and lies above `max_level` (a level cap);
//  - the split is statistically significant: with p_i the power of exit i averaged over
//    wavelength, S_c the sum over child c, S over the cell, f_c = P_c / P the child's share of
//    the cell's projected solid angle (in the surface frame, on its side of the horizon: the
//    measure eq. 9 divides a ratio by; children with no measure take no part) and Q = sum p_i^2
//    over the cell, the weighted Pearson statistic
//      X^2 = sum_c (S_c - f_c S)^2 / (f_c Q)
//    exceeds the chi-square(3) quantile at 1 - `significance`, or the children holding no exit
//    have a share e of the measure that a uniform BRDF would leave empty only with probability
//    (1 - e)^(S^2 / Q) < `significance` (the exact tail that X^2 understates when the exits avoid
//    a large part of the cell, as a delta does), or the same statistic taken in any one bin b
//    (S_cb, S_b, Q_b in place of the wavelength means) exceeds the chi-square(3) quantile at
//    1 - `significance` / bins (Bonferroni over the bins: structure in hue alone, at constant
//    brightness, leaves the mean's X^2 at noise level). Under "the BRDF is uniform over the
//    cell" X^2 is chi-square with 3 degrees of freedom (for unit powers it is Pearson's), so
//    Monte Carlo noise splits a cell with probability at most 2 x `significance` (the mean's
//    test and the bins' together, whatever the bins' correlation), and a Lambertian's cosine
//    falloff is not mistaken for structure;
//  - the structure is worth a split (the paper's RMSD criterion): with, per wavelength bin, the
//    children's BRDFs g_c = S_c / (N P_c) and the cell's g = S / (N P), the mean square
//    deviation over the cell sum_c f_c (g_c - g)^2 less its expected Monte Carlo part
//    (parts - 1) Q_b / (N P)^2 (Q_b = sum of squared powers in bin b, parts the children with
//    measure), the root of its mean over the bins (clipped at 0) exceeds `tolerance` * g_ref or
//    `local_factor` * `tolerance` * (the cell's wavelength-mean g); g_ref is the tree's
//    wavelength-mean total ratio over pi, the BRDF of the same light spread evenly over a
//    hemisphere. Weighting by f_c keeps a sliver of a child (a cell cut by the horizon) from
//    dominating the deviations or, through its noise part, cancelling them. Without the noise
//    part the estimate converges to the true RMSD as rays are added instead of shrinking towards
//    it from above, so more rays do not make the tree deeper. The local test resolves a lobe's
//    flanks (issue 7).
// With significance >= 1 (the paper's criterion as printed) the measures are solid angles, the
// densities flux densities, the RMSD the plain one of the four children, g_ref the ratio over
// 2 pi, and there is no local test.
// N is the incident ray count; reflected and transmitted exits are separate trees. Defaults (what a
// plan's zero fields mean): tolerance 0.2, min_rays 64, max_level 10, significance 1e-3 (an X^2
// threshold of 16.27), local_factor 1.5 (API only: the local test's tolerance is 0.3).
// significance >= 1 turns the noise handling off: no X^2 test and the raw RMSD (the paper's
// criterion as printed). tolerance < 0 (API only; plans cannot say it) skips both tests: every
// cell holding at least min_rays exits splits down to max_level.
struct SubdivisionOptions {
  double tolerance = 0.2;
  uint32_t min_rays = 64;
  uint32_t max_level = 10;
  double significance = 1e-3;
  double local_factor = 1.5;
};
inline constexpr SubdivisionOptions kDefaultSubdivision{};

// `base` with the plan's subdivision fields applied where they are set (non-zero):
// subdivision_tolerance, min_rays_per_cell, max_level and subdivision_significance. A negative
// or non-finite significance is ignored.
SubdivisionOptions SubdivisionFromPlan(const proto::SamplingPlan& plan,
                                       const SubdivisionOptions& base = kDefaultSubdivision);

// Builds the records of one incident direction: exits rotated into `frame` (reflected ones by Tr,
// transmitted ones by Tt, via ToCaptureFrame of transform.h), then one record per non-empty leaf,
// reflected and transmitted exits in separate trees over the same key space, every record's `frame`
// set; records sorted by (transmitted, key). Deterministic: depends only on the samples, their
// order and the frame. `incident_rays` is the number of rays cast (the denominator of eq. 8); zero
// gives no records. ratio[b] = (sum of power) / incident_rays; variance[b] estimates Var(ratio)
// with the incident rays as independent trials (consecutive exits of one source ray are added
// first). Samples with Mueller matrices give records with `mueller` and `mueller_variance` (the
// same sums and variances, element by element); the tree is the same as without them.
std::vector<proto::CellRecord> BuildCaptureRecords(const ExitSamples& samples,
                                                   uint64_t incident_rays,
                                                   const SubdivisionOptions& options,
                                                   const CaptureFrame& frame);

// The chi-square(k) quantile: x with P(X^2 > x) = alpha, for 0 < alpha < 1 (exposed for tests).
double ChiSquareQuantile(int dof, double alpha);
// P(X^2 > x) for X^2 chi-square with k degrees of freedom (regularised upper gamma Q(k/2, x/2)).
double ChiSquareSurvival(int dof, double x);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_CAPTURE_TREE_H_
