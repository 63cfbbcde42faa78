#include "height_field.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "fields.h"

namespace gonio::worker {
namespace {

using Cx = std::complex<double>;

// In-place iterative radix-2 Cooley-Tukey FFT of `n` points with stride `stride` (n a power of
// two); inverse without the 1/n factor (the field is rescaled to its RMS afterwards anyway).
void Fft(Cx* a, int n, int stride, bool inverse) {
  for (int i = 1, j = 0; i < n; ++i) {  // bit reversal
    int bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i * stride], a[j * stride]);
  }
  for (int len = 2; len <= n; len <<= 1) {
    const double ang = 2.0 * kPi / len * (inverse ? 1.0 : -1.0);
    const Cx wlen(std::cos(ang), std::sin(ang));
    for (int i = 0; i < n; i += len) {
      Cx w(1.0, 0.0);
      for (int k = 0; k < len / 2; ++k) {
        Cx& u = a[(i + k) * stride];
        Cx& v = a[(i + k + len / 2) * stride];
        const Cx t = v * w;
        v = u - t;
        u += t;
        w *= wlen;
      }
    }
  }
}

}  // namespace

int HeightFieldGridSize(double tile_um, double correlation_um) {
  const double needed = 8.0 * tile_um / correlation_um;
  int n = 16;
  while (n < needed && n < (1 << 30)) n <<= 1;
  return n;
}

HeightField HeightField::Gaussian(double rms_um, double correlation_um, double tile_um,
                                  uint64_t seed) {
  HeightField f;
  const int n = HeightFieldGridSize(tile_um, correlation_um);
  f.n_ = n;
  f.tile_ = tile_um;
  f.spacing_ = tile_um / n;
  std::vector<Cx> a(static_cast<size_t>(n) * n);
  Rng rng(MixSeed(seed, 0x6a09e667f3bcc908ULL));
  const double dk = 2.0 * kPi / tile_um, l2 = correlation_um * correlation_um;
  for (int p = 0; p < n; ++p) {
    const double kx = dk * (p < n / 2 ? p : p - n);
    for (int q = 0; q < n; ++q) {
      const double ky = dk * (q < n / 2 ? q : q - n);
      // Amplitude sqrt(S(k)): the 2-D Fourier transform of exp(-tau^2/l^2) is
      // pi l^2 exp(-k^2 l^2 / 4).
      const double amp = std::exp(-(kx * kx + ky * ky) * l2 / 8.0);
      const double g1 = rng.Gaussian(), g2 = rng.Gaussian();  // drawn for every k: stable stream
      a[static_cast<size_t>(p) * n + q] = (p == 0 && q == 0) ? Cx(0.0, 0.0) : amp * Cx(g1, g2);
    }
  }
  for (int p = 0; p < n; ++p) Fft(&a[static_cast<size_t>(p) * n], n, 1, true);  // rows
  for (int q = 0; q < n; ++q) Fft(&a[q], n, n, true);                           // columns
  f.h_.resize(a.size());
  double sum2 = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    f.h_[i] = a[i].real();
    sum2 += f.h_[i] * f.h_[i];
  }
  const double rms = std::sqrt(sum2 / a.size());
  const double scale = rms > 0.0 ? rms_um / rms : 0.0;
  f.min_ = std::numeric_limits<double>::infinity();
  f.max_ = -f.min_;
  for (double& h : f.h_) {
    h *= scale;
    f.min_ = std::min(f.min_, h);
    f.max_ = std::max(f.max_, h);
  }
  return f;
}

double HeightField::Extreme(double x0, double x1, double y0, double y1, bool lowest) const {
  const int i0 = static_cast<int>(std::floor(x0 / spacing_));
  const int i1 = static_cast<int>(std::floor(x1 / spacing_)) + 1;
  const int j0 = static_cast<int>(std::floor(y0 / spacing_));
  const int j1 = static_cast<int>(std::floor(y1 / spacing_)) + 1;
  if (i1 - i0 >= n_ && j1 - j0 >= n_) return lowest ? min_ : max_;
  double e =
      lowest ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
  for (int i = i0; i <= i1; ++i) {
    const double* row = &h_[static_cast<size_t>(Index(i)) * n_];
    for (int j = j0; j <= j1; ++j) {
      const double h = row[Index(j)];
      e = lowest ? std::min(e, h) : std::max(e, h);
    }
  }
  return e;
}

double HeightField::MinOver(double x0, double x1, double y0, double y1) const {
  return Extreme(x0, x1, y0, y1, true);
}
double HeightField::MaxOver(double x0, double x1, double y0, double y1) const {
  return Extreme(x0, x1, y0, y1, false);
}

void HeightField::Corners(int i, int j, double z0, Vec3 v[4]) const {
  const double x = i * spacing_, y = j * spacing_, s = spacing_;
  v[0] = Vec3(x, y, z0 + at(i, j));
  v[1] = Vec3(x + s, y, z0 + at(i + 1, j));
  v[2] = Vec3(x, y + s, z0 + at(i, j + 1));
  v[3] = Vec3(x + s, y + s, z0 + at(i + 1, j + 1));
}

double HeightField::HeightAt(double x, double y) const {
  const double fx = x / spacing_, fy = y / spacing_;
  const int i = static_cast<int>(std::floor(fx)), j = static_cast<int>(std::floor(fy));
  const double u = fx - i, v = fy - j;
  const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  if (u + v <= 1.0) return h00 + u * (h10 - h00) + v * (h01 - h00);
  // Triangle (v10, v11, v01): barycentric from v11.
  return h11 + (1.0 - u) * (h01 - h11) + (1.0 - v) * (h10 - h11);
}

}  // namespace gonio::worker
