// A stack of coherent flat films as one optical element (DESIGN.md, "A stack of flat coherent
// layers is one optical element"; issue 25): the complete Airy series of every wave inside it --
// summed to infinite depth, nothing cut -- in closed form by characteristic matrices (Born and
// Wolf 1.6.2, Macleod's sign convention, tilted admittances eta_s = N cos, eta_p = N / cos), per
// polarization, averaged over each spectral bin in wavenumber as the tracer averages interference
// (section 2.2). Used for a platelet's face hits (platelet_optics.cpp) and for the coherent stacks
// of a material's flat layers that a scattered ray meets (ray_tree.cpp). Private to gonio_worker.
#ifndef GONIO_WORKER_STACK_OPTICS_H_
#define GONIO_WORKER_STACK_OPTICS_H_

#include <vector>

#include "fields.h"

namespace gonio::worker {

// One film as a wave meets it: its complex index N = n - i k (Macleod's convention: k >= 0
// absorbs; from a Bouguer alpha in 1/um, k = alpha lambda / (4 pi)) and thickness in nm.
struct StackFilm {
  Complex index;
  double thickness_nm = 0.0;
};

// The most films a stack may have: a material's every layer (proto::kMaxLayers).
inline constexpr int kMaxStackFilms = 64;

// Bin-averaged reflectance and transmittance (power fractions) for s and p.
struct StackPowers {
  double rs = 0.0, rp = 0.0, ts = 0.0, tp = 0.0;
};

// Bin averages of stacks, with its buffers kept between calls (no allocation once warm). Not
// thread-safe; one per tracer.
class StackAverager {
 public:
  // A plane wave in the incident medium (real index n0) at cos(theta) = cos0 in (0, 1] on
  // `count` (at most kMaxStackFilms, possibly none) films, then the exit half-space (index ne,
  // N = n - i k: real, beyond its critical angle nothing is transmitted; absorbing, a metal, the
  // transmitted power is what enters it, all of it absorbed in a half-space). Averaged over
  // wavenumbers [lo, hi] (1/nm) by the trapezoid rule on nodes doubled until its Richardson
  // (Simpson) value settles within `tolerance` (absolute, on every power) or 1024 intervals: the
  // films' round-trip phase sets the first spacing. R + T = 1 - A at every node, so a lossless
  // stack conserves the power of every bin to rounding whatever the rule's accuracy.
  StackPowers Average(double n0, Complex ne, double cos0, const StackFilm* films, int count,
                      double lo, double hi, double tolerance = 1e-8);

 private:
  void Prepare(double n0, Complex ne, double cos0, const StackFilm* films, int count);
  void SumNodes(double start, double step, int count, double acc[4]);

  int films_ = 0;
  std::vector<Complex> d0_;  // i 2 pi N d cos (per 1/nm): exp(d0 sigma) is a film's exp(i delta)
  std::vector<Complex> eta_s_, eta_p_, inv_s_, inv_p_;  // tilted admittances, their inverses
  std::vector<Complex> z_, zi_, w_, wi_;                // SumNodes' recurrences
  Complex eta_e_s_, eta_e_p_;                           // the exit half-space's
  double eta0_s_ = 0.0, eta0_p_ = 0.0;
  double thickness_ = 0.0;  // sum of Re(N d cos), nm
  // The inputs Prepare last ran on (Average reuses them when a call repeats them).
  bool prepared_ = false;
  double last_n0_ = 0.0, last_cos0_ = 0.0;
  Complex last_ne_ = 0.0;
  std::vector<StackFilm> last_films_;
};

// The lateral walk (um) of the transmitted wave through the films, along the plane of incidence
// (real cosines only; an evanescent film adds none).
double StackWalkUm(double n0, double cos0, const StackFilm* films, int count);

}  // namespace gonio::worker

#endif  // GONIO_WORKER_STACK_OPTICS_H_
