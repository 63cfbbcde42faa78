// The 2D marginal/conditional warp of Dupuy & Jakob (2018), section 5 ("an adaptive
// parameterization"): a density on the unit square given by its values at the vertices of a
// W x H grid and interpolated bilinearly; a point of the square is sampled by inverting first
// the marginal CDF in y (the integral over x of each row, linear between rows), then the
// conditional CDF in x at that y. Inside a cell both CDFs are quadratics, inverted in closed
// form. Data layout: value(x, y) = data[y * W + x]. Hand-written because no Debian library has
// this warp; it is the parameterization the RGL format's `vndf` and `spectra` fields live in.
#ifndef GONIO_CLIENT_EXPORT_MARGINAL2D_H_
#define GONIO_CLIENT_EXPORT_MARGINAL2D_H_

#include <utility>
#include <vector>

namespace gonio::exports::internal {

class Marginal2D {
 public:
  // `data` (W x H values, W, H >= 2, non-negative, not all zero) is normalised so that its
  // bilinear interpolant integrates to 1 over the unit square.
  Marginal2D(int w, int h, std::vector<double> data);

  // The normalised vertex values (what the RGL `vndf` field stores).
  const std::vector<double>& data() const { return data_; }

  // The point of the square the primary sample `s` in [0, 1]^2 maps to.
  std::pair<double, double> Sample(double sx, double sy) const;

 private:
  int w_, h_;
  std::vector<double> data_, cond_cdf_, marg_cdf_;
};

}  // namespace gonio::exports::internal

#endif  // GONIO_CLIENT_EXPORT_MARGINAL2D_H_
