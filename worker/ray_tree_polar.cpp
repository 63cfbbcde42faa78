// Polarimetric exits (issue 32; DESIGN.md "Polarimetric records"): the Mueller matrix of each
// exit per bin, from the Jones matrix of its path. The tracer's two fields E1, E2 are the images
// of the incident ray's two basis vectors b1, b2 (every event is linear in the fields, and the
// roulettes scale both alike), so the path's Jones matrix for incident polarization u is
// sum_m (u . b_m) E_m, read in the exit's Stokes frame (storage/mueller.h). A coherent cluster's
// matrices add on Jones matrices with the phases and bin averages of the power's sum (section
// 2.2, Clusters): per bin, F = sum_jk a_j a_k <exp(i 2 pi sigma dP_jk)> J_j kron conj(J_k), and
// M = (1/2) A F A^H. A Lambertian reflection depolarizes: the path's Mueller matrix becomes
// (Stokes column of what leaves it for natural light) x (first row of the path up to it).
#include <algorithm>
#include <cmath>

#include "gonio/storage/mueller.h"
#include "ray_tree.h"

namespace gonio::worker {

void RayTreeTracer::SetIncidentFrame(const Vec3& dir, const Vec3& b1, const Vec3& b2) {
  const Vec3& h0 = t_.incident_horizontal;
  // The tile turned for this ray (Task::azimuth_average) turns the fallback horizontal too.
  horizontal_ = {turn_cos_ * h0.x - turn_sin_ * h0.y, turn_sin_ * h0.x + turn_cos_ * h0.y, 0.0};
  if (!t_.azimuth_average) horizontal_ = h0;
  Vec3 x, y;
  storage::StokesFrame(dir, horizontal_, &x, &y);
  in_basis_[0][0] = Dot(x, b1);
  in_basis_[0][1] = Dot(x, b2);
  in_basis_[1][0] = Dot(y, b1);
  in_basis_[1][1] = Dot(y, b2);
}

void RayTreeTracer::JonesOf(const CVec3& e1, const CVec3& e2, const Vec3& dir, Complex* j) const {
  Vec3 x, y;
  storage::StokesFrame(dir, horizontal_, &x, &y);
  const Complex p[2][2] = {{Project(e1, x), Project(e2, x)}, {Project(e1, y), Project(e2, y)}};
  for (int a = 0; a < 2; ++a) {
    for (int c = 0; c < 2; ++c) {
      j[2 * a + c] = p[a][0] * in_basis_[c][0] + p[a][1] * in_basis_[c][1];
    }
  }
}

void RayTreeTracer::Depolarize(const Ray& r, Ray* child) const {
  child->depolarized = true;
  if (r.depolarized) return;  // the first depolarizer's row stands (later ones scale power only)
  Complex j[4];
  JonesOf(r.e1, r.e2, r.dir, j);
  const storage::Mueller m = storage::MuellerFromJones(j);
  const double p = m[0];
  for (int k = 0; k < 4; ++k) child->row[k] = p > 0.0 ? m[k] / p : (k == 0 ? 1.0 : 0.0);
}

bool RayTreeTracer::ClusterMueller(const std::vector<size_t>& members, const double* power) {
  const size_t nm = members.size();
  const size_t bins = size_t(bins_);
  const Exit& head = exits_[members[0]];
  jones_.resize(4 * nm);
  for (size_t jj = 0; jj < nm; ++jj) {
    const Exit& e = exits_[members[jj]];
    JonesOf(e.e1, e.e2, head.dir, &jones_[4 * jj]);
  }
  if (nm == 1) {
    // A lone exit: one Mueller matrix, the same in every bin up to its amplitude's square, kept
    // once, normalised (ExitSamples::mueller_binned false).
    storage::Mueller m = storage::MuellerFromJones(&jones_[0]);
    if (head.depolarized) {
      for (int i = 0; i < 4; ++i) {
        const double col = m[4 * i];
        for (int l = 0; l < 4; ++l) m[4 * i + l] = col * head.row[l];
      }
    }
    const double m00 = m[0];
    mueller_.assign(16, 0.0);
    for (int k = 0; k < 16; ++k) mueller_[k] = m00 > 0 ? m[k] / m00 : 0.0;
    mueller_[0] = 1.0;
    return false;
  }
  mueller_.assign(16 * bins, 0.0);
  {
    kron_.assign(16 * bins, Complex(0.0, 0.0));
    Complex pair[16];
    for (size_t jj = 0; jj < nm; ++jj) {
      const Exit& ej = exits_[members[jj]];
      const double* aj = &exit_amp_[members[jj] * bins];
      std::fill(pair, pair + 16, Complex(0.0, 0.0));
      storage::AddKron(&jones_[4 * jj], &jones_[4 * jj], 1.0, pair);
      for (size_t b = 0; b < bins; ++b) {
        for (int k = 0; k < 16; ++k) kron_[16 * b + k] += aj[b] * aj[b] * pair[k];
      }
      for (size_t kk = jj + 1; kk < nm; ++kk) {
        const Exit& ek = exits_[members[kk]];
        const double* ak = &exit_amp_[members[kk] * bins];
        std::fill(pair, pair + 16, Complex(0.0, 0.0));
        storage::AddKron(&jones_[4 * jj], &jones_[4 * kk], 1.0, pair);
        const double dp_nm = (ej.path_ref - ek.path_ref) * 1000.0;  // sigma is in 1/nm
        for (size_t b = 0; b < bins; ++b) {
          // The pair's (j, k) and (k, j) terms: 2 Re(w X_jk), w its bin-averaged phase factor
          // exp(i 2 pi sigma_c dP) sinc(pi dP d_sigma) (DESIGN.md), taken as Re at the end.
          const double x = kPi * dp_nm * t_.sigma_width[b];
          const double sinc = std::abs(x) < 1e-3 ? 1.0 - x * x / 6.0 : std::sin(x) / x;
          const Complex w =
              std::polar(2.0 * aj[b] * ak[b] * sinc, 2.0 * kPi * t_.sigma_center[b] * dp_nm);
          for (int k = 0; k < 16; ++k) kron_[16 * b + k] += w * pair[k];
        }
      }
    }
    for (size_t b = 0; b < bins; ++b) {
      const storage::Mueller m = storage::MuellerFromKron(&kron_[16 * b]);
      std::copy(m.begin(), m.end(), mueller_.begin() + 16 * b);
    }
  }
  for (size_t b = 0; b < bins; ++b) {
    double* m = &mueller_[16 * b];
    if (head.depolarized) {
      // (column 0: what leaves for natural light) x (the row up to the depolarizer).
      for (int i = 0; i < 4; ++i) {
        const double col = m[4 * i];
        for (int l = 0; l < 4; ++l) m[4 * i + l] = col * head.row[l];
      }
    }
    m[0] = power[b];  // the power's own sum (equal to rounding): M00 is the power
  }
  return true;
}

}  // namespace gonio::worker
