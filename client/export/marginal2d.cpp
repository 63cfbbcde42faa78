#include "marginal2d.h"

#include <algorithm>
#include <cmath>

namespace gonio::exports::internal {
namespace {

// t in [0, 1] with integral_0^t (a + (b - a) s) ds = target (a, b >= 0 the cell's end values).
double InvertLinear(double a, double b, double target) {
  const double sum = a + b;
  if (sum <= 0) return 0.5;
  double t;
  if (std::abs(a - b) < 1e-6 * sum) {
    t = 2 * target / sum;
  } else {
    t = (a - std::sqrt(std::max(0.0, a * a + 2 * target * (b - a)))) / (a - b);
  }
  return std::clamp(t, 0.0, 1.0);
}

// The last index i in [0, n - 2] with cdf[i] <= target.
int FindInterval(const double* cdf, int n, double target) {
  const double* it = std::upper_bound(cdf, cdf + n, target);
  return std::clamp(int(it - cdf) - 1, 0, n - 2);
}

}  // namespace

Marginal2D::Marginal2D(int w, int h, std::vector<double> data)
    : w_(w), h_(h), data_(std::move(data)) {
  // Integral of the bilinear interpolant over the unit square: the mean of each cell's four
  // corners times the cell's area.
  double integral = 0;
  for (int y = 0; y + 1 < h_; ++y) {
    for (int x = 0; x + 1 < w_; ++x) {
      integral += data_[y * w_ + x] + data_[y * w_ + x + 1] + data_[(y + 1) * w_ + x] +
                  data_[(y + 1) * w_ + x + 1];
    }
  }
  integral *= 0.25 / (double(w_ - 1) * double(h_ - 1));
  if (integral > 0) {
    for (double& v : data_) v /= integral;
  }
  // CDFs in units of one cell's width (a cell of end values a, b holds (a + b) / 2).
  cond_cdf_.assign(size_t(w_) * h_, 0.0);
  marg_cdf_.assign(h_, 0.0);
  for (int y = 0; y < h_; ++y) {
    for (int x = 1; x < w_; ++x) {
      cond_cdf_[y * w_ + x] =
          cond_cdf_[y * w_ + x - 1] + 0.5 * (data_[y * w_ + x - 1] + data_[y * w_ + x]);
    }
  }
  for (int y = 1; y < h_; ++y) {
    marg_cdf_[y] =
        marg_cdf_[y - 1] + 0.5 * (cond_cdf_[(y - 1) * w_ + w_ - 1] + cond_cdf_[y * w_ + w_ - 1]);
  }
}

std::pair<double, double> Marginal2D::Sample(double sx, double sy) const {
  // Marginal in y: the row integrals r(y), linear between rows.
  double target = std::clamp(sy, 0.0, 1.0) * marg_cdf_[h_ - 1];
  const int row = FindInterval(marg_cdf_.data(), h_, target);
  target -= marg_cdf_[row];
  const double r0 = cond_cdf_[row * w_ + w_ - 1], r1 = cond_cdf_[(row + 1) * w_ + w_ - 1];
  const double fy = InvertLinear(r0, r1, target);
  // Conditional in x at that y: the two rows blended.
  std::vector<double> cdf(w_);
  for (int x = 0; x < w_; ++x) {
    cdf[x] = (1 - fy) * cond_cdf_[row * w_ + x] + fy * cond_cdf_[(row + 1) * w_ + x];
  }
  target = std::clamp(sx, 0.0, 1.0) * cdf[w_ - 1];
  const int col = FindInterval(cdf.data(), w_, target);
  target -= cdf[col];
  const double c0 = (1 - fy) * data_[row * w_ + col] + fy * data_[(row + 1) * w_ + col];
  const double c1 = (1 - fy) * data_[row * w_ + col + 1] + fy * data_[(row + 1) * w_ + col + 1];
  const double fx = InvertLinear(c0, c1, target);
  return {(col + fx) / double(w_ - 1), (row + fy) / double(h_ - 1)};
}

}  // namespace gonio::exports::internal
