#include "stack_optics.h"

#include <algorithm>
#include <cmath>

namespace gonio::worker {
namespace {

// The first node spacing lets the round-trip phase of the whole stack advance by at most this
// (rad); kMaxIntervals bounds the doubling.
constexpr double kPhaseStep = 0.5;
constexpr int kMaxIntervals = 1024;

}  // namespace

void StackAverager::Prepare(double n0, Complex ne_c, double cos0, const StackFilm* films,
                            int count) {
  films_ = count;
  for (std::vector<Complex>* v : {&d0_, &eta_s_, &eta_p_, &inv_s_, &inv_p_, &z_, &zi_, &w_, &wi_}) {
    v->resize(count);
  }
  thickness_ = 0.0;
  const double sin_n = n0 * std::sqrt(std::max(0.0, 1.0 - cos0 * cos0));  // n0 sin(theta0)
  for (int j = 0; j < count; ++j) {
    const Complex n = films[j].index;
    const Complex sj = sin_n / n;
    // Even in the cosine (the matrices are), so its branch does not matter; complex beyond a
    // film's critical angle: the evanescent wave of frustrated total reflection.
    Complex c = std::sqrt(1.0 - sj * sj);
    if (std::abs(c) < 1e-12) c = 1e-12;  // at the critical angle itself
    d0_[j] = Complex(0.0, 2.0 * kPi * films[j].thickness_nm) * n * c;
    eta_s_[j] = n * c;
    eta_p_[j] = n / c;
    inv_s_[j] = 1.0 / eta_s_[j];
    inv_p_[j] = 1.0 / eta_p_[j];
    thickness_ += std::max(0.0, (n * c).real()) * films[j].thickness_nm;
  }
  eta0_s_ = n0 * cos0;
  eta0_p_ = n0 / cos0;
  if (ne_c.imag() != 0.0) {
    // An absorbing exit (a metal): eta_s = N cos = sqrt(N^2 - (n0 sin)^2), the root with
    // Re >= 0 and Im <= 0 (the wave decays into it; Macleod 2.6) -- the principal one, since
    // Im(N^2) < 0 for k > 0 -- and eta_p = N / cos = N^2 / eta_s.
    const Complex y = std::sqrt(ne_c * ne_c - sin_n * sin_n);
    eta_e_s_ = y;
    eta_e_p_ = ne_c * ne_c / y;
    return;
  }
  const double ne = ne_c.real();
  // The exit half-space: beyond its critical angle the cosine is -i sqrt(...) (the decaying
  // wave in Macleod's exp(+i omega t) convention), so Re(eta_e) = 0 and nothing is transmitted.
  const double se = sin_n / ne;
  const double ce2 = 1.0 - se * se;
  Complex ce = ce2 >= 0.0 ? Complex(std::sqrt(ce2), 0.0) : Complex(0.0, -std::sqrt(-ce2));
  if (std::abs(ce) < 1e-12) ce = 1e-12;
  eta_e_s_ = ne * ce;
  eta_e_p_ = ne / ce;
}

// |r_s|^2, |r_p|^2, T_s and T_p summed over `count` nodes sigma = start + i step into acc, with
// exp(i delta_j) by recurrence from the first node.
void StackAverager::SumNodes(double start, double step, int count, double acc[4]) {
  for (int j = 0; j < films_; ++j) {
    z_[j] = std::exp(d0_[j] * start);
    w_[j] = std::exp(d0_[j] * step);
    zi_[j] = 1.0 / z_[j];
    wi_[j] = 1.0 / w_[j];
  }
  for (int q = 0; q < count; ++q) {
    for (int pol = 0; pol < 2; ++pol) {
      const Complex* eta = pol == 0 ? eta_s_.data() : eta_p_.data();
      const Complex* inv = pol == 0 ? inv_s_.data() : inv_p_.data();
      Complex m11 = 1.0, m12 = 0.0, m21 = 0.0, m22 = 1.0;
      for (int j = 0; j < films_; ++j) {
        const Complex c = 0.5 * (z_[j] + zi_[j]), sn = Complex(0.0, -0.5) * (z_[j] - zi_[j]);
        const Complex bb = Complex(0.0, 1.0) * sn * inv[j], cc = Complex(0.0, 1.0) * eta[j] * sn;
        const Complex n11 = m11 * c + m12 * cc, n12 = m11 * bb + m12 * c;
        const Complex n21 = m21 * c + m22 * cc, n22 = m21 * bb + m22 * c;
        m11 = n11, m12 = n12, m21 = n21, m22 = n22;
      }
      const double e0 = pol == 0 ? eta0_s_ : eta0_p_;
      const Complex ee = pol == 0 ? eta_e_s_ : eta_e_p_;
      const Complex b = m11 + m12 * ee, c = m21 + m22 * ee;  // [B, C] = M [1, eta_e]
      const double den = std::norm(e0 * b + c);  // |r|^2 and T without a complex division
      acc[pol] += std::norm(e0 * b - c) / den;
      acc[2 + pol] += 4.0 * e0 * ee.real() / den;
    }
    for (int j = 0; j < films_; ++j) z_[j] *= w_[j], zi_[j] *= wi_[j];
  }
}

StackPowers StackAverager::Average(double n0, Complex ne, double cos0, const StackFilm* films,
                                   int count, double lo, double hi, double tolerance) {
  StackPowers out;
  if (!(cos0 > 1e-12)) {  // grazing: the stack reflects everything
    out.rs = out.rp = 1.0;
    return out;
  }
  // A clear stack is met with the same films in every bin of a hit: prepared once.
  bool same =
      prepared_ && n0 == last_n0_ && ne == last_ne_ && cos0 == last_cos0_ && count == films_;
  for (int j = 0; j < count && same; ++j) {
    same = films[j].index == last_films_[size_t(j)].index &&
           films[j].thickness_nm == last_films_[size_t(j)].thickness_nm;
  }
  if (!same) {
    Prepare(n0, ne, cos0, films, count);
    prepared_ = true;
    last_n0_ = n0, last_ne_ = ne, last_cos0_ = cos0;
    last_films_.assign(films, films + count);
  }
  const double width = hi - lo;
  double simpson[4] = {0, 0, 0, 0};
  if (!(width > 0.0)) {
    SumNodes(lo, 0.0, 1, simpson);
  } else {
    int k = std::max(1, static_cast<int>(std::ceil(4.0 * kPi * width * thickness_ / kPhaseStep)));
    double h = width / k;
    double ends[4] = {0, 0, 0, 0}, inner[4] = {0, 0, 0, 0}, trap[4];
    SumNodes(lo, width, 2, ends);
    if (k > 1) SumNodes(lo + h, h, k - 1, inner);
    for (int i = 0; i < 4; ++i) trap[i] = h * (0.5 * ends[i] + inner[i]);
    for (bool settled = false, have_simpson = false; !settled;) {
      double mid[4] = {0, 0, 0, 0};
      SumNodes(lo + 0.5 * h, h, k, mid);
      settled = true;
      for (int i = 0; i < 4; ++i) {
        const double finer = 0.5 * trap[i] + 0.5 * h * mid[i];
        const double s = (4.0 * finer - trap[i]) / 3.0;
        // The first level compares Simpson with the finer trapezoid (a bound on the latter's
        // error), later ones two Simpson values.
        const double change = std::abs(s - (have_simpson ? simpson[i] : finer));
        settled &= change <= tolerance * width;
        trap[i] = finer;
        simpson[i] = s;
      }
      have_simpson = true;
      k *= 2;
      h *= 0.5;
      if (k >= kMaxIntervals) settled = true;
    }
    for (double& v : simpson) v /= width;
  }
  out.rs = simpson[0];
  out.rp = simpson[1];
  out.ts = simpson[2];
  out.tp = simpson[3];
  return out;
}

double StackWalkUm(double n0, double cos0, const StackFilm* films, int count) {
  const double sin_n = n0 * std::sqrt(std::max(0.0, 1.0 - cos0 * cos0));
  double walk = 0.0;
  for (int j = 0; j < count; ++j) {  // an absorbing film: the walk of its real part's ray
    const double sj = sin_n / films[j].index.real();
    if (sj < 1.0) walk += 1e-3 * films[j].thickness_nm * sj / std::sqrt(1.0 - sj * sj);
  }
  return walk;
}

}  // namespace gonio::worker
