// Helpers of the polarimetric tests (issue 32): normalised Mueller matrices of records, the
// Cloude coherency matrix's eigenvalues, and the row bounds of physical realizability.
#ifndef GONIO_TESTS_WORKER_MUELLER_TEST_H_
#define GONIO_TESTS_WORKER_MUELLER_TEST_H_

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>

#include "gonio/storage/mueller.h"

namespace gonio::testing {

// The smallest eigenvalue of the Cloude coherency matrix H = 1/4 sum_ij M_ij (s_i kron conj(s_j))
// (Cloude 1986), with s = (I, sigma_z, sigma_x, sigma_y), the Pauli matrices of storage/mueller.h's
// Stokes map (S_i = tr(s_i E E^H)). H is Hermitian with trace M00, and positive semi-definite
// exactly when M is a sum of Mueller matrices of Jones matrices (physically realizable).
inline double CloudeMinEigenvalue(const storage::Mueller& m) {
  using C = std::complex<double>;
  const Eigen::Matrix2cd s[4] = {(Eigen::Matrix2cd() << 1, 0, 0, 1).finished(),
                                 (Eigen::Matrix2cd() << 1, 0, 0, -1).finished(),
                                 (Eigen::Matrix2cd() << 0, 1, 1, 0).finished(),
                                 (Eigen::Matrix2cd() << 0, C(0, -1), C(0, 1), 0).finished()};
  Eigen::Matrix4cd h = Eigen::Matrix4cd::Zero();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      const Eigen::Matrix2cd& a = s[i];
      const Eigen::Matrix2cd b = s[j].conjugate();
      Eigen::Matrix4cd k;
      for (int p = 0; p < 2; ++p)
        for (int q = 0; q < 2; ++q)
          for (int r = 0; r < 2; ++r)
            for (int t = 0; t < 2; ++t) k(2 * p + r, 2 * q + t) = a(p, q) * b(r, t);
      h += 0.25 * m[4 * i + j] * k;
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4cd> es(h);
  return es.eigenvalues().minCoeff();
}

// max_j |M0j| - M00 and max_i |Mi0| - M00: at most 0 for a realizable matrix.
inline double RowBoundExcess(const storage::Mueller& m) {
  double e = -INFINITY;
  for (int j = 1; j < 4; ++j) {
    e = std::max(e, std::abs(m[j]) - m[0]);
    e = std::max(e, std::abs(m[4 * j]) - m[0]);
  }
  return e;
}

// Degree of linear polarization of what leaves for natural light: the first column.
inline double Dolp(const storage::Mueller& m) { return std::hypot(m[4], m[8]) / m[0]; }

// Depolarization index (Gil and Bernabeu 1986): 1 for a non-depolarizing matrix, 0 for an ideal
// depolarizer.
inline double DepolarizationIndex(const storage::Mueller& m) {
  double s = 0;
  for (double v : m) s += v * v;
  return std::sqrt(std::max(0.0, s - m[0] * m[0]) / 3.0) / m[0];
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_WORKER_MUELLER_TEST_H_
