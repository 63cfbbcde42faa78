// Gaussian random rough interfaces (paper 4.1, DESIGN.md): a periodic height field on the square
// tile with height autocorrelation C(tau) = sigma^2 exp(-tau^2 / l^2), so its facet slopes have
// Beckmann roughness alpha = 2 sigma / l. Private to gonio_worker; no Embree here.
#ifndef GONIO_WORKER_HEIGHT_FIELD_H_
#define GONIO_WORKER_HEIGHT_FIELD_H_

#include <cstdint>
#include <vector>

#include "gonio/storage/vec3.h"

namespace gonio::worker {

// Grid points per tile side for correlation length l on a tile of width w: the smallest power of
// two (radix-2 FFT) with spacing w / n <= l / 8, at least 16.
int HeightFieldGridSize(double tile_um, double correlation_um);

// Heights h(i, j) at grid points (i w/n, j w/n), periodic in i and j with period n. The surface is
// the triangulation Embree's grid geometry uses: cell (i, j) is split along its (i+1, j)-(i, j+1)
// diagonal into triangles (v00, v10, v01) and (v10, v11, v01). Normals per triangle (faceted):
// each facet is an exact plane, so Fresnel at a facet conserves energy exactly.
class HeightField {
 public:
  // FFT-filtered white noise: complex Gaussian coefficients on the tile's reciprocal lattice
  // k = 2 pi (p, q) / w, weighted by the square root of the spectral density of C,
  // S(k) ~ exp(-k^2 l^2 / 4), inverse-transformed, real part kept. Filtering on the lattice
  // makes the field exactly periodic on the tile and costs O(n^2 log n) (a sum of M random
  // cosines would cost O(M n^2) and need M in the thousands for Gaussian statistics). The mean
  // is zero (the k = 0 coefficient is) and the heights are rescaled to an RMS of exactly
  // `rms_um`, so the realised sigma is the specified one; l is realised within sampling error
  // (~1% on a 100 l tile). Deterministic in `seed`.
  static HeightField Gaussian(double rms_um, double correlation_um, double tile_um, uint64_t seed);

  int n() const { return n_; }
  double spacing() const { return spacing_; }
  double tile() const { return tile_; }
  double min() const { return min_; }
  double max() const { return max_; }
  double at(int i, int j) const { return h_[Index(i) * n_ + Index(j)]; }
  const std::vector<double>& heights() const { return h_; }  // row-major: h[i * n + j]

  // The lowest and highest heights of the surface over the rectangle [x0, x1] x [y0, y1]
  // (periodic; may extend beyond the tile): min and max over the vertices of every cell that
  // meets it, which bound the piecewise-linear surface there.
  double MinOver(double x0, double x1, double y0, double y1) const;
  double MaxOver(double x0, double x1, double y0, double y1) const;

  // The corners v00, v10, v01, v11 of cell (i, j), i and j in any range (cells outside [0, n)
  // are periodic images, at their own positions), heights offset by z0. Its triangles are
  // (v[0], v[1], v[2]) and (v[1], v[3], v[2]).
  void Corners(int i, int j, double z0, Vec3 v[4]) const;

  // Height of the triangulated surface at (x, y) (periodic).
  double HeightAt(double x, double y) const;

 private:
  int Index(int i) const { return i & (n_ - 1); }  // n is a power of two: periodic, negatives too
  double Extreme(double x0, double x1, double y0, double y1, bool lowest) const;

  int n_ = 0;
  double spacing_ = 0.0, tile_ = 0.0, min_ = 0.0, max_ = 0.0;
  std::vector<double> h_;
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_HEIGHT_FIELD_H_
