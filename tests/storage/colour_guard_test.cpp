// The subdivision's noise guard sees colour (issue 9 item 3). The significance test used to run
// on the wavelength-mean power only and gated the per-wavelength RMSD of section 3.2, so exits
// whose hue changes with direction at constant brightness -- interference colours -- never
// split: power ~ 1 + 0.9 cos(2 pi b / 20 + 4 x) gave 4 records, all at level 0, against 169 for
// the same amplitude as a brightness change. The guard now also tests every bin (Bonferroni over
// the bins, capture_tree.cpp): the hue-only exits must split as deep as the brightness-only ones
// (within one level) and resolve their colour about as well, and pure per-bin noise must still
// not split.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "gonio/storage/capture_tree.h"
#include "gonio/storage/sphere.h"

namespace gonio::storage {
namespace {

constexpr int kBins = 20;

// Cosine-distributed directions over the upper hemisphere: a uniform BRDF's exits, so under a
// spectrum that does not depend on direction nothing is structure.
Vec3 CosineDirection(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double z = std::sqrt(u(rng)), phi = 2 * kPi * u(rng);
  const double r = std::sqrt(std::max(0.0, 1 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// The spectrum of an exit in direction d: hue-only (the modulation's phase runs through the
// bins, so every exit's wavelength mean is exactly 0.5) or brightness-only (the same modulation
// in every bin).
void Spectrum(bool hue, const Vec3& d, double* p) {
  for (int b = 0; b < kBins; ++b) {
    const double phase = hue ? 2 * kPi * b / kBins : 0.0;
    p[b] = 0.5 * (1 + 0.9 * std::cos(phase + 4 * d.x));
  }
}

ExitSamples Modulated(bool hue, int rays, uint64_t seed) {
  ExitSamples s;
  s.bins = kBins;
  std::mt19937_64 rng(seed);
  double p[kBins];
  for (int i = 0; i < rays; ++i) {
    const Vec3 d = CosineDirection(rng);
    Spectrum(hue, d, p);
    s.Add(d, false, uint64_t(i), p);
  }
  return s;
}

struct TreeShape {
  size_t records = 0;
  int deepest = 0;
  // RMS over exits and bins of (the exit's own power - its leaf's mean power per exit), over the
  // modulation's RMS 0.5 x 0.9 / sqrt(2): 1 for a tree that keeps no colour or brightness
  // structure, 0 for one that resolves it completely.
  double residual = 0;
};

TreeShape Shape(const ExitSamples& s, const std::vector<proto::CellRecord>& recs) {
  TreeShape t;
  t.records = recs.size();
  std::map<CellKey, const proto::CellRecord*> leaf;
  for (const proto::CellRecord& r : recs) {
    t.deepest = std::max(t.deepest, KeyLevel(r.key()));
    leaf[r.key()] = &r;
  }
  double sq = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    // The leaf holding exit i: its level-10 cell's ancestor that is a record.
    CellKey key = LocateCell(s.direction[i], 10);
    while (!leaf.count(key) && KeyLevel(key) > 0) key = ParentKey(key);
    const proto::CellRecord* r = leaf.at(key);
    const double per_exit = double(s.size()) / double(r->ray_count());  // ratio -> mean power
    for (int b = 0; b < kBins; ++b) {
      const double d = s.power[i * kBins + b] - r->ratio(b) * per_exit;
      sq += d * d;
    }
  }
  const double modulation_rms = 0.5 * 0.9 / std::sqrt(2.0);
  t.residual = std::sqrt(sq / (double(s.size()) * kBins)) / modulation_rms;
  return t;
}

TEST(ColourGuard, HueOnlyExitsSplitAsDeepAsBrightnessOnlyOnes) {
  for (int rays : {20000, 100000}) {
    TreeShape shape[2];
    for (bool hue : {false, true}) {
      const ExitSamples s = Modulated(hue, rays, 7);
      const std::vector<proto::CellRecord> recs =
          BuildCaptureRecords(s, uint64_t(rays), kDefaultSubdivision, SurfaceFrame());
      uint64_t exits = 0;
      for (const proto::CellRecord& r : recs) exits += r.ray_count();
      ASSERT_EQ(exits, uint64_t(rays));
      shape[hue] = Shape(s, recs);
      std::printf(
          "%6d rays, %s-only: %3zu records, deepest level %d, residual %.3f of the "
          "modulation\n",
          rays, hue ? "hue" : "brightness", shape[hue].records, shape[hue].deepest,
          shape[hue].residual);
    }
    const TreeShape &bright = shape[0], &hue = shape[1];
    // The brightness change is resolved (the guard's old case still works) ...
    EXPECT_GE(bright.deepest, 2) << rays;
    // ... and the hue change as deep, within one level, and about as finely: not 4 level-0
    // records whose residual is the whole modulation.
    EXPECT_GE(hue.deepest, bright.deepest - 1) << rays;
    EXPECT_LE(hue.deepest, bright.deepest + 1) << rays;
    EXPECT_GE(double(hue.records), 0.5 * double(bright.records)) << rays;
    EXPECT_LE(hue.residual, 1.5 * bright.residual) << rays;
  }
}

// Exits of a uniform BRDF with an independent random power in every bin: the bins' X^2 are pure
// noise, and 20 of them per cell must not split it -- neither the brightness test nor any bin's
// at its corrected threshold. Several seeds and two ray counts: the four upper octants, whole.
TEST(ColourGuard, PerBinNoiseDoesNotSplit) {
  for (int rays : {20000, 200000}) {
    for (uint64_t seed = 1; seed <= 5; ++seed) {
      ExitSamples s;
      s.bins = kBins;
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> u(0, 1);
      double p[kBins];
      for (int i = 0; i < rays; ++i) {
        const Vec3 d = CosineDirection(rng);
        for (int b = 0; b < kBins; ++b) p[b] = u(rng);
        s.Add(d, false, uint64_t(i), p);
      }
      const std::vector<proto::CellRecord> recs =
          BuildCaptureRecords(s, uint64_t(rays), kDefaultSubdivision, SurfaceFrame());
      int deepest = 0;
      for (const proto::CellRecord& r : recs) deepest = std::max(deepest, KeyLevel(r.key()));
      EXPECT_EQ(recs.size(), 4u) << rays << " rays, seed " << seed;
      EXPECT_EQ(deepest, 0) << rays << " rays, seed " << seed;
    }
  }
}

// The corrected threshold in closed form: bins carrying a difference between the children at an
// X^2 just above the chi-square(3) quantile at significance / 20 split the cell; between the
// uncorrected quantile and the corrected one they do not.
TEST(ColourGuard, OneBinSplitsAtTheBonferroniThreshold) {
  const double corrected = ChiSquareQuantile(3, kDefaultSubdivision.significance / kBins);
  const double plain = ChiSquareQuantile(3, kDefaultSubdivision.significance);
  ASSERT_GT(corrected, plain + 1.0);
  // Root 0's four children, m exits at each centre. The wavelength mean is the same in every
  // child (the excess of the first ten bins is taken from the last ten), so the mean's X^2 is 0
  // and only the bins' test can split. The first ten bins get power 1 + e in child 3 and 1 - e / 3
  // in the others (the last ten the opposite), scaled to the children's shares of projected solid
  // angle (a uniform BRDF but for e); every bin then has the same X^2, and the noise-corrected
  // RMSD is positive (20 X^2 against the noise part's 20 x 3), so the relevance test passes at
  // tolerance 0 and the significance test decides alone.
  const CellKey root = RootKey(0);
  double share[4], total_share = 0;
  for (int c = 0; c < 4; ++c) total_share += share[c] = CellProjectedSolidAngle(ChildKey(root, c));
  for (int c = 0; c < 4; ++c) share[c] /= total_share;
  constexpr int kPerChild = 1000;
  auto build = [&](double e) {
    ExitSamples s;
    s.bins = kBins;
    uint64_t source = 0;
    for (int c = 0; c < 4; ++c) {
      double p[kBins];
      for (int b = 0; b < kBins; ++b) p[b] = share[c];
      const double d = (c == 3 ? e : -e / 3) * share[c];
      for (int b = 0; b < kBins; ++b) p[b] += b < kBins / 2 ? d : -d;
      for (int m = 0; m < kPerChild; ++m) {
        s.Add(CellCenter(ChildKey(root, c)), false, source++, p);
      }
    }
    return s;
  };
  // X^2 of bin 0 for a given e, as capture_tree.h defines it (Q_b: sum of squared powers).
  auto x2_of = [&](double e) {
    const ExitSamples s = build(e);
    double sum[4] = {0, 0, 0, 0}, total = 0, q = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      const int c = ChildContaining(CellTriangle(root), s.direction[i]);
      const double p = s.power[i * kBins];
      sum[c] += p;
      total += p;
      q += p * p;
    }
    double x2 = 0;
    for (int c = 0; c < 4; ++c) x2 += std::pow(sum[c] - share[c] * total, 2) / (share[c] * q);
    return x2;
  };
  // Bisect e for X^2 at the corrected threshold, and at the midpoint of the two thresholds.
  auto solve = [&](double target) {
    double lo = 0, hi = 0.5;
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (lo + hi);
      (x2_of(mid) < target ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double e_split = solve(corrected * 1.0001), e_between = solve(0.5 * (plain + corrected));
  SubdivisionOptions o = kDefaultSubdivision;
  o.tolerance = 0;  // the relevance test passes for any deviation: significance decides alone
  o.max_level = 1;
  const size_t split = BuildCaptureRecords(build(e_split), 4 * kPerChild, o, SurfaceFrame()).size();
  const size_t between =
      BuildCaptureRecords(build(e_between), 4 * kPerChild, o, SurfaceFrame()).size();
  std::printf(
      "every bin: X^2 %.2f splits (%zu records), X^2 %.2f does not (%zu); thresholds %.2f "
      "(significance / %d), %.2f (uncorrected)\n",
      x2_of(e_split), split, x2_of(e_between), between, corrected, kBins, plain);
  EXPECT_EQ(split, 4u);
  EXPECT_EQ(between, 1u);
}

}  // namespace
}  // namespace gonio::storage
