#include "gonio/storage/capture_tree.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <utility>

#include "gonio/storage/sphere.h"
#include "interpolation.h"
#include "sphere_split.h"

namespace gonio::storage {

void ExitSamples::Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray,
                      const double* spectrum) {
  direction.push_back(dir);
  transmitted.push_back(is_transmitted ? 1 : 0);
  source.push_back(source_ray);
  power.insert(power.end(), spectrum, spectrum + bins);
}

void ExitSamples::Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray,
                      const double* spectrum, const double* mueller16, bool binned) {
  Add(dir, is_transmitted, source_ray, spectrum);
  mueller_at.push_back(mueller.size());
  mueller_binned.push_back(binned ? 1 : 0);
  mueller.insert(mueller.end(), mueller16, mueller16 + (binned ? size_t(bins) * 16 : 16));
}

void ExitSamples::Expand() {
  if (repeat == 1) return;
  ExitSamples out;
  out.bins = bins;
  const size_t n = size();
  out.direction.reserve(n * repeat);
  out.transmitted.reserve(n * repeat);
  out.source.reserve(n * repeat);
  out.power.reserve(n * repeat * bins);
  const bool polar = !mueller.empty();
  if (polar) out.mueller.reserve(mueller.size() * repeat);
  for (uint64_t r = 0; r < repeat; ++r) {
    for (size_t i = 0; i < n; ++i) {
      if (polar) {
        out.Add(direction[i], transmitted[i] != 0, source[i] + r, &power[i * bins],
                &mueller[mueller_at[i]], mueller_binned[i] != 0);
      } else {
        out.Add(direction[i], transmitted[i] != 0, source[i] + r, &power[i * bins]);
      }
    }
  }
  *this = std::move(out);
}

void ExitSamples::Append(const ExitSamples& other) {
  // A repeated set's exits stand for copies the concatenation would lose: write them out.
  if (other.repeat != 1) {
    ExitSamples copies = other;
    copies.Expand();
    Append(copies);
    return;
  }
  Expand();
  if (size() == 0 && power.empty()) bins = other.bins;
  direction.insert(direction.end(), other.direction.begin(), other.direction.end());
  transmitted.insert(transmitted.end(), other.transmitted.begin(), other.transmitted.end());
  source.insert(source.end(), other.source.begin(), other.source.end());
  power.insert(power.end(), other.power.begin(), other.power.end());
  const size_t base = mueller.size();
  for (size_t at : other.mueller_at) mueller_at.push_back(base + at);
  mueller_binned.insert(mueller_binned.end(), other.mueller_binned.begin(),
                        other.mueller_binned.end());
  mueller.insert(mueller.end(), other.mueller.begin(), other.mueller.end());
}

namespace {

// One tree (reflected or transmitted) built top-down. The exits of a node are a range of `idx_`,
// kept in sample order: each split is a stable partition of the range into the four children,
// so spectra are never copied and every sum runs in sample order (bit-reproducible).
class TreeBuilder {
 public:
  TreeBuilder(const ExitSamples& s, uint64_t incident_rays, const SubdivisionOptions& options,
              const CaptureFrame& frame, bool transmitted, std::vector<proto::CellRecord>* out)
      : s_(s),
        bins_(s.bins),
        inv_rays_(1.0 / double(incident_rays)),
        rays_(incident_rays),
        repeat_(std::max<uint64_t>(1, s.repeat)),
        weight_(double(repeat_)),
        max_level_(std::min<uint32_t>(options.max_level, kMaxLevel)),
        min_rays_(options.min_rays),
        tolerance_(options.tolerance),
        local_tolerance_(options.local_factor * options.tolerance),
        raw_(options.significance >= 1),
        chi2_threshold_(raw_ ? 0.0
                        : options.significance > 0
                            ? ChiSquareQuantile(3, options.significance)
                            : ChiSquareQuantile(3, kDefaultSubdivision.significance)),
        chi2_bin_threshold_(raw_ || s.bins < 2
                                ? chi2_threshold_
                                : ChiSquareQuantile(3, (options.significance > 0
                                                            ? options.significance
                                                            : kDefaultSubdivision.significance) /
                                                           s.bins)),
        log_significance_(std::log(options.significance > 0 && options.significance < 1
                                       ? options.significance
                                       : kDefaultSubdivision.significance)),
        transmitted_(transmitted),
        cell_frame_(frame.cell_frame()),
        out_(out),
        rot_(frame.ExitTransform(transmitted)) {
    const Rotation& rot = rot_;
    for (size_t i = 0; i < s.size(); ++i) {
      if ((s.transmitted[i] != 0) == transmitted) idx_.push_back(i);
    }
    // Rotated directions and wavelength-mean powers, indexed like idx_'s values (sample index).
    dir_.resize(s.size());
    mean_.resize(s.size());
    for (size_t i : idx_) {
      dir_[i] = ToCaptureFrame(rot, s.direction[i]);
      const double* p = &s.power[i * size_t(bins_)];
      double m = 0;
      for (int b = 0; b < bins_; ++b) m += p[b];
      mean_[i] = bins_ > 0 ? m / bins_ : 0.0;
    }
    scratch_.resize(idx_.size());
    child_of_.resize(idx_.size());
    run_.resize(bins_);
  }

  void Build() {
    // The 8 roots are the first split, by octant.
    std::vector<double> sums(8 * size_t(bins_), 0.0);
    std::array<size_t, 8> count{};
    for (size_t i = 0; i < idx_.size(); ++i) {
      const int r = RootOf(dir_[idx_[i]]);
      child_of_[i] = uint8_t(r);
      ++count[r];
      Accumulate(idx_[i], weight_, &sums[r * size_t(bins_)]);
    }
    double total = 0;
    for (double v : sums) total += v;
    // The same light spread evenly: over 2 pi sr of solid angle (the paper's flux density), or
    // over pi sr of projected solid angle (a uniform BRDF) for the noise-aware tests.
    g_ref_ = bins_ > 0 ? total / bins_ * inv_rays_ / (raw_ ? 2 * kPi : kPi) : 0.0;
    std::array<size_t, 9> begin{};
    for (int r = 0; r < 8; ++r) begin[r + 1] = begin[r] + count[r];
    Partition(0, idx_.size(), begin.data(), 8);
    for (int r = 0; r < 8; ++r) {
      const CellKey key = RootKey(r);
      const Triangle t = CellTriangle(key);
      Node(key, t, begin[r], begin[r + 1], &sums[r * size_t(bins_)]);
    }
  }

 private:
  // sum += w p (w: the exit's multiplicity, ExitSamples::repeat, or 1).
  void Accumulate(size_t exit, double w, double* sum) const {
    const double* p = &s_.power[exit * size_t(bins_)];
    if (w == 1.0) {
      for (int b = 0; b < bins_; ++b) sum[b] += p[b];
    } else {
      for (int b = 0; b < bins_; ++b) sum[b] += w * p[b];
    }
  }

  // Stable scatter of idx_[lo, hi) into `parts` buckets by child_of_; bounds[c] are absolute
  // offsets of the buckets (bounds[0] == lo).
  void Partition(size_t lo, size_t hi, const size_t* bounds, int parts) {
    std::array<size_t, 8> pos{};
    for (int c = 0; c < parts; ++c) pos[c] = bounds[c];
    for (size_t i = lo; i < hi; ++i) scratch_[pos[child_of_[i]]++] = idx_[i];
    std::copy(scratch_.begin() + lo, scratch_.begin() + hi, idx_.begin() + lo);
  }

  // What the split test needs of a node's exits, gathered in one pass.
  struct Split {
    std::vector<double> sums;  // 4 x bins: power per child
    std::vector<double> q;     // bins: sum of squared powers over the node
    std::array<double, 4> mean_sum{};
    double mean_q = 0;
    std::array<size_t, 4> count{};
  };

  // The split statistics of a node whose exits all have one direction (bit for bit): they all
  // fall into one child, level after level, so its sums are the node's and q, mean_sum and
  // mean_q -- the same sums over the same exits in the same order -- are the same at every
  // level. A flat stack's exits are such nodes all the way down (issue 9 item 5: the capture
  // tree was two thirds of a reused thin-film task, each level rescanning 10^4 spectra).
  struct Uniform {
    std::vector<double> q;
    double mean_sum = 0, mean_q = 0;
  };

  bool SameDirection(size_t lo, size_t hi) const {
    const Vec3& d = dir_[idx_[lo]];
    for (size_t i = lo + 1; i < hi; ++i) {
      const Vec3& e = dir_[idx_[i]];
      if (!(e.x == d.x && e.y == d.y && e.z == d.z)) return false;
    }
    return true;
  }

  // `sum` is the node's power summed over its exits, per bin (in their order in idx_);
  // `uniform`, when given, the node's statistics as above.
  void Node(CellKey key, const Triangle& t, size_t lo, size_t hi, const double* sum,
            const Uniform* uniform = nullptr) {
    const size_t n = hi - lo;
    if (n == 0) return;
    if (uint32_t(KeyLevel(key)) < max_level_ && n * repeat_ >= min_rays_ && bins_ > 0) {
      const std::array<Triangle, 4> child = Subdivide(t);
      const internal::ChildSplitter split(child);
      Split sp;
      sp.sums.assign(4 * size_t(bins_), 0.0);
      Uniform local;
      if (!uniform && n >= 2 && SameDirection(lo, hi)) {
        local.q.assign(bins_, 0.0);
        for (size_t i = lo; i < hi; ++i) {
          const size_t e = idx_[i];
          const double* p = &s_.power[e * size_t(bins_)];
          for (int b = 0; b < bins_; ++b) local.q[b] += weight_ * p[b] * p[b];
          local.mean_sum += weight_ * mean_[e];
          local.mean_q += weight_ * mean_[e] * mean_[e];
        }
        uniform = &local;
      }
      if (uniform) {  // every exit into child c: the loop below would give exactly these
        const int c = split(dir_[idx_[lo]]);
        std::copy(sum, sum + bins_, sp.sums.begin() + c * size_t(bins_));
        sp.q = uniform->q;
        sp.mean_sum[c] = uniform->mean_sum;
        sp.mean_q = uniform->mean_q;
        sp.count[c] = n;
        std::array<double, 4> child_omega;
        for (int k = 0; k < 4; ++k) child_omega[k] = Measure(key, k, child[k]);
        if (ShouldSplit(sum, child_omega, sp)) {
          Node(ChildKey(key, c), child[c], lo, hi, &sp.sums[c * size_t(bins_)], uniform);
          return;
        }
        Emit(key, lo, hi, sum);
        return;
      }
      sp.q.assign(bins_, 0.0);
      for (size_t i = lo; i < hi; ++i) {
        const size_t e = idx_[i];
        const int c = split(dir_[e]);
        child_of_[i] = uint8_t(c);
        ++sp.count[c];
        const double* p = &s_.power[e * size_t(bins_)];
        double* cs = &sp.sums[c * size_t(bins_)];
        for (int b = 0; b < bins_; ++b) {
          cs[b] += weight_ * p[b];
          sp.q[b] += weight_ * p[b] * p[b];
        }
        sp.mean_sum[c] += weight_ * mean_[e];
        sp.mean_q += weight_ * mean_[e] * mean_[e];
      }
      std::array<double, 4> child_omega;
      for (int c = 0; c < 4; ++c) child_omega[c] = Measure(key, c, child[c]);
      if (ShouldSplit(sum, child_omega, sp)) {
        std::array<size_t, 5> bounds{lo};
        for (int c = 0; c < 4; ++c) bounds[c + 1] = bounds[c] + sp.count[c];
        Partition(lo, hi, bounds.data(), 4);
        for (int c = 0; c < 4; ++c) {
          Node(ChildKey(key, c), child[c], bounds[c], bounds[c + 1], &sp.sums[c * size_t(bins_)]);
        }
        return;
      }
    }
    Emit(key, lo, hi, sum);
  }

  // A child's measure in the split tests: its solid angle for the paper's criterion (raw_),
  // else its projected solid angle in the surface frame on its side of the horizon, the
  // measure eq. 9 divides a record's ratio by -- so "uniform" means a uniform BRDF, and a
  // Lambertian's cosine falloff is not structure to resolve.
  double Measure(CellKey key, int c, const Triangle& t) const {
    if (raw_) return SolidAngle(t);
    return PolygonProjectedSolidAngle(internal::SurfaceCell(ChildKey(key, c), rot_, transmitted_));
  }

  // The two tests of capture_tree.h: significance (weighted Pearson X^2 of the wavelength-mean
  // powers against the solid-angle split) and relevance (noise-corrected RMSD of the spectral
  // flux densities, averaged over wavelength, against tolerance * g_ref).
  bool ShouldSplit(const double* sum, const std::array<double, 4>& child_omega,
                   const Split& sp) const {
    if (tolerance_ < 0) return true;
    const double omega = child_omega[0] + child_omega[1] + child_omega[2] + child_omega[3];
    if (!(omega > 0)) return false;
    // A child wholly beyond the horizon (measure 0) can hold no exits; it takes no part.
    std::array<bool, 4> in;
    for (int c = 0; c < 4; ++c) in[c] = child_omega[c] > 1e-12 * omega;
    std::array<double, 4> f;
    int parts = 0;
    for (int c = 0; c < 4; ++c) {
      f[c] = in[c] ? child_omega[c] / omega : 0.0;
      parts += in[c];
    }
    if (!raw_) {
      if (!(sp.mean_q > 0)) return false;
      const double total = sp.mean_sum[0] + sp.mean_sum[1] + sp.mean_sum[2] + sp.mean_sum[3];
      double x2 = 0;
      for (int c = 0; c < 4; ++c) {
        if (!in[c]) continue;
        const double dev = sp.mean_sum[c] - f[c] * total;
        x2 += dev * dev / (f[c] * sp.mean_q);
      }
      // Pearson's X^2 understates the evidence when the exits avoid children that hold much of
      // the measure (a delta in a child with 97% of a cell clipped by the horizon: 500 exits
      // give X^2 = 15.5, below the threshold, though a uniform BRDF leaves the other 3% empty
      // with probability 0.97^500 = 2e-7). So the exact tail of that event counts as well:
      // significant when (1 - share of the empty children)^n_eff < significance, n_eff =
      // S^2 / Q the effective number of exits (n for equal powers).
      double empty = 0;
      for (int c = 0; c < 4; ++c) {
        if (in[c] && sp.count[c] == 0) empty += f[c];
      }
      const double n_eff = total * total / sp.mean_q;
      const bool empty_significant =
          empty > 0 && empty < 1 && n_eff * std::log1p(-empty) < log_significance_;
      if (!(x2 > chi2_threshold_) && !empty_significant && !AnyBinSignificant(in, f, sp)) {
        return false;
      }
    }

    // The paper's criterion (raw_): the plain RMSD of the four children's flux densities. Else
    // the RMSD over the cell, each child weighted by its share f_c of the measure, less its
    // expected Monte Carlo part: Var(g_c - g) = Q_b (1 - f_c) / (f_c (N P)^2) under a uniform
    // BRDF, so sum_c f_c Var = (parts - 1) Q_b / (N P)^2. Weighted, a sliver of a child (a cell
    // cut by the horizon) neither dominates the deviations nor, through its 1 / f_c variance,
    // cancels the rest (an unweighted sum let a 0.06% sliver's noise term hide a delta).
    const double norm = inv_rays_ / omega;  // ratio per sr of unit power over the cell
    double excess = 0;  // sum over bins of (squared deviations - their expected noise part)
    for (int b = 0; b < bins_; ++b) {
      const double parent = sum[b] * norm;
      double sq = 0;
      for (int c = 0; c < 4; ++c) {
        if (!in[c]) continue;
        const double dev = sp.sums[c * size_t(bins_) + b] * inv_rays_ / child_omega[c] - parent;
        sq += raw_ ? dev * dev : f[c] * dev * dev;
      }
      excess += raw_ ? sq : sq - (parts - 1) * sp.q[b] * norm * norm;
    }
    // Clipped after the average over bins, not per bin: the positive part of each bin's noisy
    // estimate would leave a bias that more bins do not average away.
    const double rmsd = std::sqrt(std::max(0.0, excess / bins_) / (raw_ ? parts : 1));
    if (rmsd > tolerance_ * g_ref_) return true;
    // ... or relative to the cell's own BRDF, so a lobe's flanks, a tenth of its peak, are
    // resolved too (issue 7); the X^2 gate above keeps noise from splitting them.
    if (raw_ || !(local_tolerance_ > 0)) return false;
    double mean = 0;
    for (int b = 0; b < bins_; ++b) mean += sum[b];
    mean *= norm / bins_;
    return rmsd > local_tolerance_ * mean;
  }

  // The colour guard (issue 9 item 3): the wavelength-mean X^2 above cannot see structure in hue
  // alone -- exits whose spectrum shifts with direction at constant brightness have the same
  // mean power everywhere, so the per-wavelength RMSD it gates never ran and interference colours
  // were flattened. So the same weighted Pearson statistic is also taken in every bin b, X^2_b =
  // sum_c (S_cb - f_c S_b)^2 / (f_c Q_b), chi-square(3) under a uniform BRDF in that bin like the
  // mean's. Bonferroni over the bins (each at significance / bins) bounds the chance that noise
  // in any of them splits a cell by `significance` whatever the correlation between bins (they
  // share their exits), so with the mean's test noise splits a cell with probability at most
  // 2 x significance. A brightness change shows in the mean at the full significance as before.
  bool AnyBinSignificant(const std::array<bool, 4>& in, const std::array<double, 4>& f,
                         const Split& sp) const {
    if (bins_ < 2) return false;  // one bin: the mean's test is the bin's
    for (int b = 0; b < bins_; ++b) {
      if (!(sp.q[b] > 0)) continue;
      double total = 0;
      for (int c = 0; c < 4; ++c) total += sp.sums[c * size_t(bins_) + b];
      double x2 = 0;
      for (int c = 0; c < 4; ++c) {
        if (!in[c]) continue;
        const double dev = sp.sums[c * size_t(bins_) + b] - f[c] * total;
        x2 += dev * dev / (f[c] * sp.q[b]);
      }
      if (x2 > chi2_bin_threshold_) return true;
    }
    return false;
  }

  // A leaf's record (eq. 8). The variance treats the incident rays as independent trials: X_j is
  // the power incident ray j sent into the cell (exits of one ray next to each other in sample
  // order are added first), ratio = sum X_j / N, and Var(ratio) = (sum X_j^2 / N - ratio^2) /
  // (N - 1) over all N incident rays, the ones that missed the cell counting as zero.
  void Emit(CellKey key, size_t lo, size_t hi, const double* sum) {
    proto::CellRecord& rec = out_->emplace_back();
    rec.set_key(key);
    rec.set_transmitted(transmitted_);
    rec.set_ray_count((hi - lo) * repeat_);
    rec.set_frame(cell_frame_);
    std::vector<double> sq(bins_, 0.0);
    size_t i = lo;
    while (i < hi) {
      const uint64_t src = s_.source[idx_[i]];
      std::fill(run_.begin(), run_.end(), 0.0);
      for (; i < hi && s_.source[idx_[i]] == src; ++i) Accumulate(idx_[i], 1.0, run_.data());
      // Every ray of a repeated set has this run (ExitSamples::repeat).
      for (int b = 0; b < bins_; ++b) sq[b] += weight_ * run_[b] * run_[b];
    }
    rec.mutable_ratio()->Reserve(bins_);
    rec.mutable_variance()->Reserve(bins_);
    const double nr = double(rays_);
    for (int b = 0; b < bins_; ++b) {
      const double ratio = sum[b] * inv_rays_;
      double var = 0;
      if (rays_ > 1) var = std::max(0.0, (sq[b] / nr - ratio * ratio) / (nr - 1));
      rec.add_ratio(ratio);
      rec.add_variance(var);
    }
    if (!s_.mueller.empty()) EmitMueller(lo, hi, &rec);
  }

  // The Mueller matrices' cell integrals and variances, as Emit takes the power's (M00 is set to
  // the record's own ratio and variance, so the two agree to the bit).
  void EmitMueller(size_t lo, size_t hi, proto::CellRecord* rec) {
    const size_t n16 = size_t(bins_) * 16;
    std::vector<double> sum(n16, 0.0), sq(n16, 0.0), run(n16, 0.0);
    size_t i = lo;
    while (i < hi) {
      const uint64_t src = s_.source[idx_[i]];
      std::fill(run.begin(), run.end(), 0.0);
      for (; i < hi && s_.source[idx_[i]] == src; ++i) {
        const size_t e = idx_[i];
        const double* m = &s_.mueller[s_.mueller_at[e]];
        if (s_.mueller_binned[e]) {
          for (size_t k = 0; k < n16; ++k) run[k] += m[k];
        } else {
          const double* p = &s_.power[e * size_t(bins_)];
          for (size_t b = 0; b < size_t(bins_); ++b) {
            for (size_t k = 0; k < 16; ++k) run[16 * b + k] += p[b] * m[k];
          }
        }
      }
      for (size_t k = 0; k < n16; ++k) {
        sum[k] += weight_ * run[k];
        sq[k] += weight_ * run[k] * run[k];
      }
    }
    const double nr = double(rays_);
    rec->mutable_mueller()->Reserve(int(n16));
    rec->mutable_mueller_variance()->Reserve(int(n16));
    for (size_t k = 0; k < n16; ++k) {
      const double v = sum[k] * inv_rays_;
      double var = 0;
      if (rays_ > 1) var = std::max(0.0, (sq[k] / nr - v * v) / (nr - 1));
      if (k % 16 == 0) {
        rec->add_mueller(rec->ratio(int(k / 16)));
        rec->add_mueller_variance(rec->variance(int(k / 16)));
      } else {
        rec->add_mueller(v);
        rec->add_mueller_variance(var);
      }
    }
  }

  const ExitSamples& s_;
  const int bins_;
  const double inv_rays_;
  const uint64_t rays_;
  const uint64_t repeat_;  // ExitSamples::repeat (at least 1)
  const double weight_;    // the same as a double: each exit's multiplicity in the sums
  const uint32_t max_level_, min_rays_;
  const double tolerance_;
  const double local_tolerance_;
  const bool raw_;  // significance >= 1: the paper's criterion without noise handling
  const double chi2_threshold_;
  const double chi2_bin_threshold_;  // each bin's X^2, Bonferroni over the bins (ShouldSplit)
  const double log_significance_;
  const bool transmitted_;
  const proto::CellFrame cell_frame_;
  std::vector<proto::CellRecord>* out_;
  const Rotation rot_;
  double g_ref_ = 0;
  std::vector<size_t> idx_, scratch_;
  std::vector<Vec3> dir_;
  std::vector<double> mean_;
  std::vector<uint8_t> child_of_;
  std::vector<double> run_;
};

// Regularised incomplete gamma functions (Numerical Recipes, 2nd ed., 6.2): the series for
// x < a + 1, Lentz's continued fraction beyond.
double GammaP_Series(double a, double x) {
  double sum = 1.0 / a, term = sum;
  for (int n = 1; n < 10000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-16) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

double GammaQ_Fraction(double a, double x) {
  constexpr double kTiny = 1e-300;
  double b = x + 1 - a, c = 1 / kTiny, d = 1 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

}  // namespace

SubdivisionOptions SubdivisionFromPlan(const proto::SamplingPlan& plan,
                                       const SubdivisionOptions& base) {
  SubdivisionOptions o = base;
  if (plan.subdivision_tolerance() > 0) o.tolerance = plan.subdivision_tolerance();
  if (plan.min_rays_per_cell() > 0) o.min_rays = plan.min_rays_per_cell();
  if (plan.max_level() > 0) o.max_level = plan.max_level();
  if (plan.subdivision_significance() > 0 && std::isfinite(plan.subdivision_significance())) {
    o.significance = plan.subdivision_significance();
  }
  return o;
}

double ChiSquareSurvival(int dof, double x) {
  if (!(x > 0)) return 1.0;
  const double a = 0.5 * dof, h = 0.5 * x;
  if (h < a + 1) return 1.0 - GammaP_Series(a, h);
  return GammaQ_Fraction(a, h);
}

double ChiSquareQuantile(int dof, double alpha) {
  // Bisection on the monotone survival function: 200 halvings pin x to rounding.
  double lo = 0, hi = dof + 10.0;
  while (ChiSquareSurvival(dof, hi) > alpha) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareSurvival(dof, mid) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<proto::CellRecord> BuildCaptureRecords(const ExitSamples& samples,
                                                   uint64_t incident_rays,
                                                   const SubdivisionOptions& options,
                                                   const CaptureFrame& frame) {
  std::vector<proto::CellRecord> records;
  if (incident_rays == 0 || samples.size() == 0) return records;
  for (bool transmitted : {false, true}) {
    TreeBuilder(samples, incident_rays, options, frame, transmitted, &records).Build();
  }
  std::sort(records.begin(), records.end(),
            [](const proto::CellRecord& x, const proto::CellRecord& y) {
              return std::make_tuple(x.transmitted(), x.key()) <
                     std::make_tuple(y.transmitted(), y.key());
            });
  return records;
}

}  // namespace gonio::storage
