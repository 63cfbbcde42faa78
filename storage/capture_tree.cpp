#include "gonio/storage/capture_tree.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>

#include "gonio/storage/sphere.h"
#include "sphere_split.h"

namespace gonio::storage {

void ExitSamples::Add(const Vec3& dir, bool is_transmitted, uint64_t source_ray,
                      const double* spectrum) {
  direction.push_back(dir);
  transmitted.push_back(is_transmitted ? 1 : 0);
  source.push_back(source_ray);
  power.insert(power.end(), spectrum, spectrum + bins);
}

void ExitSamples::Append(const ExitSamples& other) {
  if (size() == 0 && power.empty()) bins = other.bins;
  direction.insert(direction.end(), other.direction.begin(), other.direction.end());
  transmitted.insert(transmitted.end(), other.transmitted.begin(), other.transmitted.end());
  source.insert(source.end(), other.source.begin(), other.source.end());
  power.insert(power.end(), other.power.begin(), other.power.end());
}

namespace {

// One tree (reflected or transmitted) built top-down. The exits of a node are a range of `idx_`,
// kept in sample order: each split is a stable partition of the range into the four children,
// so spectra are never copied and every sum runs in sample order (bit-reproducible).
class TreeBuilder {
 public:
  TreeBuilder(const ExitSamples& s, uint64_t incident_rays, const SubdivisionOptions& options,
              bool transmitted, std::vector<proto::CellRecord>* out)
      : s_(s),
        bins_(s.bins),
        inv_rays_(1.0 / double(incident_rays)),
        rays_(incident_rays),
        max_level_(std::min<uint32_t>(options.max_level, kMaxLevel)),
        min_rays_(options.min_rays),
        tolerance_(options.tolerance),
        transmitted_(transmitted),
        out_(out) {
    for (size_t i = 0; i < s.size(); ++i) {
      if ((s.transmitted[i] != 0) == transmitted) idx_.push_back(i);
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
      const int r = RootOf(s_.direction[idx_[i]]);
      child_of_[i] = uint8_t(r);
      ++count[r];
      Accumulate(idx_[i], &sums[r * size_t(bins_)]);
    }
    std::array<size_t, 9> begin{};
    for (int r = 0; r < 8; ++r) begin[r + 1] = begin[r] + count[r];
    Partition(0, idx_.size(), begin.data(), 8);
    for (int r = 0; r < 8; ++r) {
      const CellKey key = RootKey(r);
      const Triangle t = CellTriangle(key);
      Node(key, t, SolidAngle(t), begin[r], begin[r + 1], &sums[r * size_t(bins_)]);
    }
  }

 private:
  void Accumulate(size_t exit, double* sum) const {
    const double* p = &s_.power[exit * size_t(bins_)];
    for (int b = 0; b < bins_; ++b) sum[b] += p[b];
  }

  // Stable scatter of idx_[lo, hi) into `parts` buckets by child_of_; bounds[c] are absolute
  // offsets of the buckets (bounds[0] == lo).
  void Partition(size_t lo, size_t hi, const size_t* bounds, int parts) {
    std::array<size_t, 8> pos{};
    for (int c = 0; c < parts; ++c) pos[c] = bounds[c];
    for (size_t i = lo; i < hi; ++i) scratch_[pos[child_of_[i]]++] = idx_[i];
    std::copy(scratch_.begin() + lo, scratch_.begin() + hi, idx_.begin() + lo);
  }

  // `sum` is the node's power summed over its exits, per bin.
  void Node(CellKey key, const Triangle& t, double omega, size_t lo, size_t hi,
            const double* sum) {
    const size_t n = hi - lo;
    if (n == 0) return;
    if (uint32_t(KeyLevel(key)) < max_level_ && n >= min_rays_ && bins_ > 0) {
      const std::array<Triangle, 4> child = Subdivide(t);
      const internal::ChildSplitter split(child);
      std::vector<double> sums(4 * size_t(bins_), 0.0);
      std::array<size_t, 4> count{};
      for (size_t i = lo; i < hi; ++i) {
        const int c = split(s_.direction[idx_[i]]);
        child_of_[i] = uint8_t(c);
        ++count[c];
        Accumulate(idx_[i], &sums[c * size_t(bins_)]);
      }
      std::array<double, 4> child_omega;
      for (int c = 0; c < 4; ++c) child_omega[c] = SolidAngle(child[c]);
      if (ShouldSplit(omega, sum, child_omega, sums)) {
        std::array<size_t, 5> bounds{lo};
        for (int c = 0; c < 4; ++c) bounds[c + 1] = bounds[c] + count[c];
        Partition(lo, hi, bounds.data(), 4);
        for (int c = 0; c < 4; ++c) {
          Node(ChildKey(key, c), child[c], child_omega[c], bounds[c], bounds[c + 1],
               &sums[c * size_t(bins_)]);
        }
        return;
      }
    }
    Emit(key, lo, hi, sum);
  }

  // Section 3.2: the RMSD over the four children of the flux density (ratio / solid angle) about
  // the parent's, averaged over wavelength, relative to the parent's flux density averaged over
  // wavelength. Normalising by the spectral mean keeps one dark bin from forcing a split.
  bool ShouldSplit(double omega, const double* sum, const std::array<double, 4>& child_omega,
                   const std::vector<double>& sums) const {
    double rmsd_sum = 0, flux_sum = 0;
    for (int b = 0; b < bins_; ++b) {
      const double parent = sum[b] * inv_rays_ / omega;
      double sq = 0;
      for (int c = 0; c < 4; ++c) {
        const double dev = sums[c * size_t(bins_) + b] * inv_rays_ / child_omega[c] - parent;
        sq += dev * dev;
      }
      rmsd_sum += std::sqrt(0.25 * sq);
      flux_sum += parent;
    }
    if (!(flux_sum > 0)) return false;
    return rmsd_sum > tolerance_ * flux_sum;
  }

  // A leaf's record (eq. 8). The variance treats the incident rays as independent trials: X_j is
  // the power incident ray j sent into the cell (exits of one ray next to each other in sample
  // order are added first), ratio = sum X_j / N, and Var(ratio) = (sum X_j^2 / N - ratio^2) /
  // (N - 1) over all N incident rays, the ones that missed the cell counting as zero.
  void Emit(CellKey key, size_t lo, size_t hi, const double* sum) {
    proto::CellRecord& rec = out_->emplace_back();
    rec.set_key(key);
    rec.set_transmitted(transmitted_);
    rec.set_ray_count(hi - lo);
    std::vector<double> sq(bins_, 0.0);
    size_t i = lo;
    while (i < hi) {
      const uint64_t src = s_.source[idx_[i]];
      std::fill(run_.begin(), run_.end(), 0.0);
      for (; i < hi && s_.source[idx_[i]] == src; ++i) Accumulate(idx_[i], run_.data());
      for (int b = 0; b < bins_; ++b) sq[b] += run_[b] * run_[b];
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
  }

  const ExitSamples& s_;
  const int bins_;
  const double inv_rays_;
  const uint64_t rays_;
  const uint32_t max_level_, min_rays_;
  const double tolerance_;
  const bool transmitted_;
  std::vector<proto::CellRecord>* out_;
  std::vector<size_t> idx_, scratch_;
  std::vector<uint8_t> child_of_;
  std::vector<double> run_;
};

}  // namespace

std::vector<proto::CellRecord> BuildCaptureRecords(const ExitSamples& samples,
                                                   uint64_t incident_rays,
                                                   const SubdivisionOptions& options) {
  std::vector<proto::CellRecord> records;
  if (incident_rays == 0 || samples.size() == 0) return records;
  for (bool transmitted : {false, true}) {
    TreeBuilder(samples, incident_rays, options, transmitted, &records).Build();
  }
  std::sort(records.begin(), records.end(),
            [](const proto::CellRecord& x, const proto::CellRecord& y) {
              return std::make_tuple(x.transmitted(), x.key()) <
                     std::make_tuple(y.transmitted(), y.key());
            });
  return records;
}

}  // namespace gonio::storage
