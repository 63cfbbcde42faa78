// Per-angle capture trees (paper 3.2): conservation of the captured power, the subdivision
// criterion and its guards, the variance estimate, determinism and speed.
#include "gonio/storage/capture_tree.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>

#include "gonio/storage/sphere.h"
#include "time_scale.h"

namespace gonio::storage {
namespace {

std::vector<double> SumRatios(const std::vector<proto::CellRecord>& recs, int bins,
                              bool transmitted) {
  std::vector<double> sum(bins, 0.0);
  for (const auto& r : recs) {
    if (r.transmitted() != transmitted) continue;
    for (int b = 0; b < bins; ++b) sum[b] += r.ratio(b);
  }
  return sum;
}

bool SortedByFlagThenKey(const std::vector<proto::CellRecord>& recs) {
  for (size_t i = 1; i < recs.size(); ++i) {
    const auto& a = recs[i - 1];
    const auto& b = recs[i];
    if (std::make_pair(a.transmitted(), a.key()) >= std::make_pair(b.transmitted(), b.key())) {
      return false;
    }
  }
  return true;
}

std::string Serialize(const std::vector<proto::CellRecord>& recs) {
  proto::CaptureTree t;
  for (const auto& r : recs) *t.add_records() = r;
  return t.SerializeAsString();
}

// Exits over the upper hemisphere, one per ray, of a BRDF proportional to 1 + a cos theta
// (a = 0: a uniform BRDF, cosine-distributed exits), with a spectrum that varies over the bins.
// Drawn as a mixture: a cosine direction with probability pi / (pi + 2 pi a / 3), else one
// with density cos^2 theta (z = u^(1/3)).
ExitSamples Diffuse(int rays, int bins, double a, uint64_t seed) {
  ExitSamples s;
  s.bins = bins;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> spec(bins);
  const double p_cosine = 1 / (1 + 2 * a / 3);
  for (int i = 0; i < rays; ++i) {
    const double z = u(rng) < p_cosine ? std::sqrt(u(rng)) : std::cbrt(u(rng));
    const double phi = 2 * kPi * u(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    for (int b = 0; b < bins; ++b) spec[b] = 0.5 + 0.4 * u(rng) * (b + 1) / bins;
    s.Add({r * std::cos(phi), r * std::sin(phi), z}, false, uint64_t(i), spec.data());
  }
  return s;
}

TEST(CaptureTree, DeltaGoesToOneCellAtMaxLevelWithAllThePower) {
  constexpr int kBins = 5, kRays = 1000;
  for (const Vec3 dir : {DirectionFromAngles(30, 180), Vec3(0, 0, 1), Vec3(0, 0, -1)}) {
    const bool transmitted = dir.z < 0;
    ExitSamples s;
    s.bins = kBins;
    double spec[kBins];
    for (int b = 0; b < kBins; ++b) spec[b] = 0.04 + 0.001 * b;
    for (int i = 0; i < kRays; ++i) s.Add(dir, transmitted, i, spec);
    SubdivisionOptions opt;
    opt.max_level = 10;
    const auto recs = BuildCaptureRecords(s, kRays, opt, SurfaceFrame());
    ASSERT_EQ(recs.size(), 1u);
    const auto& r = recs[0];
    EXPECT_EQ(r.transmitted(), transmitted);
    EXPECT_EQ(KeyLevel(r.key()), 10);
    EXPECT_EQ(r.key(), LocateCell(dir, 10));
    EXPECT_EQ(r.ray_count(), uint64_t(kRays));
    for (int b = 0; b < kBins; ++b) {
      EXPECT_NEAR(r.ratio(b), spec[b], 1e-15);
      EXPECT_LE(r.variance(b), 1e-18);  // every ray sent the same power: no Monte Carlo noise
      EXPECT_GE(r.variance(b), 0.0);
    }
  }
}

// Exits sharing one direction bit for bit (a flat stack's) take a shortcut down the tree: all of
// them fall into one child at every level, so the split statistics are carried down instead of
// recomputed (issue 9 item 5). The shortcut must give exactly the records of the general path,
// which the same exits take when one of each group is moved by 1e-12 (the same cells down to
// level 10, but no node with a single direction). Four groups: two in one root octant that part
// a few levels down (the shortcut starts there), one in another octant, one transmitted; random
// spectra, and sources shared by pairs of exits (the variance adds them first).
TEST(CaptureTree, OneDirectionShortcutGivesTheGeneralPathsRecords) {
  constexpr int kBins = 6, kRays = 2000;
  const Vec3 up[] = {DirectionFromAngles(30, 180), DirectionFromAngles(31.5, 183),
                     DirectionFromAngles(55, 20)};
  const Vec3 down = -DirectionFromAngles(40, 100);  // not on an octant's edge (phi 90: x = 0)
  const auto build = [&](bool nudge) {
    ExitSamples s;
    s.bins = kBins;
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(0, 1);
    double spec[kBins];
    for (int g = 0; g < 4; ++g) {
      const Vec3 d = g < 3 ? up[g] : down;
      for (int i = 0; i < kRays; ++i) {
        for (double& v : spec) v = 0.01 + 0.02 * u(rng);
        const Vec3 e = nudge && i == kRays / 2 ? Normalize(d + Vec3(1e-12, 0, 0)) : d;
        s.Add(e, g == 3, uint64_t(i / 2), spec);
      }
    }
    return BuildCaptureRecords(s, kRays, SubdivisionOptions(), SurfaceFrame());
  };
  const std::vector<proto::CellRecord> shortcut = build(false), general = build(true);
  ASSERT_EQ(shortcut.size(), general.size());
  EXPECT_EQ(shortcut.size(), 4u);  // one leaf per group, at the level cap
  for (size_t k = 0; k < shortcut.size(); ++k) {
    EXPECT_EQ(KeyLevel(shortcut[k].key()), 10);
    EXPECT_EQ(shortcut[k].key(), general[k].key());
    EXPECT_EQ(shortcut[k].ray_count(), general[k].ray_count());
    for (int b = 0; b < kBins; ++b) {
      EXPECT_EQ(shortcut[k].ratio(b), general[k].ratio(b)) << k << " " << b;
      EXPECT_EQ(shortcut[k].variance(b), general[k].variance(b)) << k << " " << b;
    }
  }
  EXPECT_EQ(Serialize(shortcut), Serialize(general));
}

struct RepeatCase {
  int exits;
  uint64_t copies;
  bool discrete;     // few directions over both hemispheres, else a uniform BRDF's exits
  double var_bound;  // of variance / ratio^2: rounding (many exits a cell sum theirs exactly)
};

void CompareRepeated(const RepeatCase& c, size_t* records, int* deep, double* worst,
                     double* worst_var) {
  constexpr int kBins = 5;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  ExitSamples one;
  one.bins = kBins;
  for (int i = 0; i < c.exits; ++i) {
    const bool down = c.discrete && i % 5 == 4;
    Vec3 d;
    if (c.discrete) {
      d = i == 1 ? one.direction[0]
                 : DirectionFromAngles(5 + 80 * u(rng), 360 * u(rng)) * (down ? -1.0 : 1.0);
    } else {  // cosine-distributed
      const double r = std::sqrt(u(rng)), phi = 2 * 3.14159265358979323846 * u(rng);
      d = Vec3(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - r * r)));
    }
    double spec[kBins];
    for (double& v : spec) v = c.discrete ? 0.001 + 0.02 * u(rng) : 0.01;
    one.Add(d, down, 0, spec);
  }
  ExitSamples copies;
  copies.bins = kBins;
  for (uint64_t r = 0; r < c.copies; ++r) {
    for (size_t i = 0; i < one.size(); ++i) {
      copies.Add(one.direction[i], one.transmitted[i] != 0, r, &one.power[i * kBins]);
    }
  }
  ExitSamples repeated = one;
  repeated.repeat = c.copies;
  SubdivisionOptions o;
  o.min_rays = 8;
  const std::vector<proto::CellRecord> a = BuildCaptureRecords(copies, c.copies, o, SurfaceFrame()),
                                       b = BuildCaptureRecords(repeated, c.copies, o,
                                                               SurfaceFrame());
  ASSERT_EQ(a.size(), b.size());
  *records = a.size();
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].key(), b[k].key()) << k;
    EXPECT_EQ(a[k].transmitted(), b[k].transmitted()) << k;
    EXPECT_EQ(a[k].ray_count(), b[k].ray_count()) << k;
    *deep += KeyLevel(a[k].key()) >= 3;
    for (int bin = 0; bin < kBins; ++bin) {
      const double rel = std::abs(a[k].ratio(bin) / b[k].ratio(bin) - 1);
      EXPECT_LT(rel, 1e-13) << k << " " << bin;
      *worst = std::max(*worst, rel);
      // Identical rays: no spread, up to the rounding of the variance's difference (6.7e-17 and
      // 8.1e-15 of ratio^2 seen; one ray in a thousand off by 1% would give 1e-7).
      const double r2 = b[k].ratio(bin) * b[k].ratio(bin);
      EXPECT_LT(a[k].variance(bin), c.var_bound * r2) << k << " " << bin;
      EXPECT_LT(b[k].variance(bin), c.var_bound * r2) << k << " " << bin;
      *worst_var = std::max({*worst_var, a[k].variance(bin) / r2, b[k].variance(bin) / r2});
    }
  }
}

// ExitSamples::repeat (a translation-invariant task: every ray gives the same exits): one ray's
// exits marked as standing for m rays give the tree of the m copies written out, sources
// 0 .. m - 1 -- the same cells and ray counts, ratios and variances within rounding (w p against
// p summed w times). Two cases: 40 exits over both hemispheres with random spectra, two of them
// in one direction, resolved deep (every split decided by the data's deltas); and 400 exits of a
// uniform BRDF in 50 copies, where the split tests weigh the power against its noise (sum p^2):
// scaled wrongly, that noise splits cells the copies do not.
TEST(CaptureTree, RepeatedSamplesGiveTheTreeOfTheirCopies) {
  for (const RepeatCase& c :
       {RepeatCase{40, 500, true, 3e-16}, RepeatCase{400, 50, false, 3e-14}}) {
    size_t records = 0;
    int deep = 0;
    double worst = 0, worst_var = 0;
    CompareRepeated(c, &records, &deep, &worst, &worst_var);
    if (c.discrete) {
      EXPECT_GT(records, 30u);  // the exits are resolved, not lumped
      EXPECT_GT(deep, 10);
    } else {
      EXPECT_LE(records, 8u);  // a uniform BRDF stays at the roots
    }
    std::printf(
        "repeated samples (%d exits x %llu): %zu records (%d at level 3 or deeper) as the "
        "copies give; max relative ratio difference %.2g, largest variance / ratio^2 %.2g\n",
        c.exits, static_cast<unsigned long long>(c.copies), records, deep, worst, worst_var);
  }
}

// Append with a repeated set on either side keeps every copy it stands for: the concatenation's
// samples are the plain set's and the written-out copies', in order, and so is its tree.
TEST(CaptureTree, AppendWritesOutARepeatedSetsCopies) {
  constexpr int kBins = 3;
  constexpr uint64_t kCopies = 40;
  ExitSamples one;
  one.bins = kBins;
  const double p1[kBins] = {0.1, 0.2, 0.3}, p2[kBins] = {0.05, 0.05, 0.4};
  one.Add(DirectionFromAngles(30, 180), false, 0, p1);
  one.Add(DirectionFromAngles(140, 0), true, 0, p2);
  ExitSamples repeated = one;
  repeated.repeat = kCopies;
  ExitSamples copies;
  copies.bins = kBins;
  for (uint64_t r = 0; r < kCopies; ++r) {
    for (size_t i = 0; i < one.size(); ++i) {
      copies.Add(one.direction[i], one.transmitted[i] != 0, r, &one.power[i * kBins]);
    }
  }
  const ExitSamples plain = Diffuse(500, kBins, 0, 5);
  auto same = [](const ExitSamples& a, const ExitSamples& b) {
    return a.bins == b.bins && a.repeat == 1 && b.repeat == 1 && a.direction == b.direction &&
           a.transmitted == b.transmitted && a.source == b.source && a.power == b.power;
  };
  // Plain then repeated, repeated then plain, and a repeated set into an empty one.
  ExitSamples a = plain, want_a = plain;
  a.Append(repeated);
  want_a.Append(copies);
  EXPECT_TRUE(same(a, want_a)) << a.size() << " samples against " << want_a.size();
  ExitSamples b = repeated, want_b = copies;
  b.Append(plain);
  want_b.Append(plain);
  EXPECT_TRUE(same(b, want_b)) << b.size() << " samples against " << want_b.size();
  ExitSamples c;
  c.Append(repeated);
  EXPECT_TRUE(same(c, copies)) << c.size() << " samples against " << copies.size();
  const uint64_t rays = 500 + kCopies;
  EXPECT_EQ(Serialize(BuildCaptureRecords(b, rays, {}, SurfaceFrame())),
            Serialize(BuildCaptureRecords(want_b, rays, {}, SurfaceFrame())));
  std::printf("append: %zu + %zu samples standing for %llu copies -> %zu and %zu samples\n",
              plain.size(), one.size(), static_cast<unsigned long long>(kCopies), a.size(),
              b.size());
}

// Monte Carlo noise must not drive splitting: exits of a uniform BRDF (cosine-distributed) have
// no structure and stay at the root octants; a BRDF proportional to 1 + 4 cos theta has real
// structure, resolved to the depth the tolerance asks for, and ten times the rays give the same
// depth and a record count within 25% either way.
TEST(CaptureTree, NoiseDoesNotDeepenTheTree) {
  constexpr int kBins = 20;
  for (double k : {0.0, 4.0}) {
    int deepest_at[2] = {0, 0};
    size_t records_at[2] = {0, 0};
    for (int n = 0; n < 2; ++n) {
      const int rays = n ? 200000 : 20000;
      const ExitSamples s = Diffuse(rays, kBins, k, 42);
      SubdivisionOptions opt;
      opt.max_level = 10;
      const auto recs = BuildCaptureRecords(s, rays, opt, SurfaceFrame());
      ASSERT_TRUE(SortedByFlagThenKey(recs));
      int deepest = 0;
      uint64_t exits = 0;
      std::map<CellKey, uint64_t> under;  // exits in each cell, from its leaves
      for (const auto& r : recs) {
        deepest = std::max(deepest, KeyLevel(r.key()));
        exits += r.ray_count();
        ASSERT_GT(r.ray_count(), 0u);
        ASSERT_FALSE(r.transmitted());
        ASSERT_EQ(r.frame(), proto::CELL_FRAME_SURFACE);
        for (CellKey key = r.key(); KeyLevel(key) > 0;) {
          key = ParentKey(key);
          under[key] += r.ray_count();
        }
      }
      EXPECT_EQ(exits, uint64_t(rays));
      // A cell only split if it held at least min_rays exits.
      for (const auto& [key, m] : under) ASSERT_GE(m, opt.min_rays) << key;
      // Conservation: the ratios sum to the captured power over the incident rays.
      std::vector<double> total(kBins, 0.0);
      for (size_t i = 0; i < s.size(); ++i) {
        for (int b = 0; b < kBins; ++b) total[b] += s.power[i * kBins + b];
      }
      const auto sum = SumRatios(recs, kBins, false);
      for (int b = 0; b < kBins; ++b) EXPECT_NEAR(sum[b], total[b] / rays, 1e-12);
      std::printf("BRDF ~ 1 + %g cos, %d rays: %zu records, deepest level %d\n", k, rays,
                  recs.size(), deepest);
      deepest_at[n] = deepest;
      records_at[n] = recs.size();
    }
    if (k == 0) {
      EXPECT_EQ(records_at[0], 4u);  // the four upper octants, never split
      EXPECT_EQ(records_at[1], 4u);
      continue;
    }
    // Both ways (issue 10, item 2): a tree deeper or larger at the lower count means noise
    // drove splits; one that never splits fails the depth.
    EXPECT_GE(deepest_at[1], 1);
    EXPECT_EQ(deepest_at[1], deepest_at[0]);
    EXPECT_LE(double(records_at[1]), 1.25 * double(records_at[0]));
    EXPECT_LE(double(records_at[0]), 1.25 * double(records_at[1]));
    EXPECT_LT(deepest_at[1], 5);
  }
}

// Exits of a BRDF that is constant inside each level-2 cell and steps between them, a factor
// kStep[i] for the child index i taken at level 1 times kStep[j] for the one at level 2
// (relative RMSD ~0.45 among the children of every cell of levels 0 and 1, above both the
// tolerance 0.2 of the mean and the local 1.5 x 0.2 of the cell's own value),
// cosine-distributed, so the flux density is exactly constant over each level-2 cell: the
// structure ends at level 2, and a cell of level 3 or deeper is a split only noise could drive.
constexpr double kStep[4] = {0.4, 0.8, 1.2, 1.6};

ExitSamples Steps(int rays, int bins, uint64_t seed) {
  ExitSamples s;
  s.bins = bins;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> spec(bins);
  for (int i = 0; i < rays; ++i) {
    const double z = std::sqrt(u(rng)), phi = 2 * 3.14159265358979323846 * u(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    const Vec3 d(r * std::cos(phi), r * std::sin(phi), z);
    const CellKey k2 = LocateCell(d, 2);
    const double g = kStep[KeyChildIndex(ParentKey(k2))] * kStep[KeyChildIndex(k2)];
    for (int b = 0; b < bins; ++b) spec[b] = g * (0.5 + 0.4 * u(rng) * (b + 1) / bins);
    s.Add(d, false, uint64_t(i), spec.data());
  }
  return s;
}

// Issue 10 item 2 with a diffuse depth of at least 2: the step BRDF above is resolved to level 2
// at 2 10^4 exits (~310 per level-2 cell) and at ten times as many, never deeper (the significance
// test holds noise back: each level-2 cell splits by chance with probability ~2 10^-3), with the
// same depth and record counts within 25% both ways. A criterion that never splits, or one that
// lets noise split, fails it.
TEST(CaptureTree, NoiseDoesNotDeepenAStepBrdfResolvedAtLevelTwo) {
  constexpr int kBins = 20;
  int deepest_at[2] = {0, 0};
  size_t records_at[2] = {0, 0};
  for (int n = 0; n < 2; ++n) {
    const int rays = n ? 200000 : 20000;
    const ExitSamples s = Steps(rays, kBins, 7);
    const auto recs = BuildCaptureRecords(s, rays, SubdivisionOptions{}, SurfaceFrame());
    std::map<int, int> per_level;
    for (const auto& r : recs) ++per_level[KeyLevel(r.key())];
    deepest_at[n] = per_level.rbegin()->first;
    records_at[n] = recs.size();
    std::string levels;
    for (auto [l, k] : per_level) levels += " L" + std::to_string(l) + ":" + std::to_string(k);
    std::printf("step BRDF, %d rays: %zu records, deepest level %d;%s\n", rays, recs.size(),
                deepest_at[n], levels.c_str());
  }
  EXPECT_EQ(deepest_at[0], 2);
  EXPECT_EQ(deepest_at[1], 2);
  EXPECT_LE(double(records_at[1]), 1.25 * double(records_at[0]));
  EXPECT_LE(double(records_at[0]), 1.25 * double(records_at[1]));
}

TEST(CaptureTree, ToleranceAndLevelCapControlSplitting) {
  const ExitSamples s = Diffuse(20000, 3, 0, 5);
  SubdivisionOptions never{1e9, 1, 10};
  auto recs = BuildCaptureRecords(s, 20000, never, SurfaceFrame());
  EXPECT_EQ(recs.size(), 4u);  // the four upper roots
  for (const auto& r : recs) EXPECT_EQ(KeyLevel(r.key()), 0);
  SubdivisionOptions always{-1.0, 1, 3};  // tolerance < 0: the uniform subdivision
  recs = BuildCaptureRecords(s, 20000, always, SurfaceFrame());
  EXPECT_EQ(recs.size(), 4u * 64);  // every upper cell of level 3 holds rays
  for (const auto& r : recs) EXPECT_EQ(KeyLevel(r.key()), 3);
}

// The criterion in closed form: m exits at the centre of each child of root 0, with powers
// giving BRDFs (ratio over the child's projected solid angle) g in the three corner children and
// g3 in the middle one.
ExitSamples FourChildren(int per_child, uint64_t rays, const double (&brdf)[4], int root = 0,
                         uint64_t first_source = 0) {
  ExitSamples s;
  s.bins = 1;
  uint64_t source = first_source;
  for (int c = 0; c < 4; ++c) {
    const CellKey child = ChildKey(RootKey(root), c);
    const double p = brdf[c] * CellProjectedSolidAngle(child) * rays / per_child;
    for (int m = 0; m < per_child; ++m) s.Add(CellCenter(child), false, source++, &p);
  }
  return s;
}

// The statistics of capture_tree.h for root 0's split, from the powers of its exits.
struct Criterion {
  double x2 = 0, noise = 0, rmsd = 0, mean = 0;  // mean: the cell's own BRDF
};
Criterion RootZeroCriterion(const ExitSamples& s, uint64_t rays) {
  const CellKey root = RootKey(0);
  double child_p[4], p = 0;
  for (int c = 0; c < 4; ++c) p += child_p[c] = CellProjectedSolidAngle(ChildKey(root, c));
  double sum_c[4] = {0, 0, 0, 0}, total = 0, q = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (RootOf(s.direction[i]) != 0) continue;
    const int c = ChildContaining(CellTriangle(root), s.direction[i]);
    sum_c[c] += s.power[i];
    total += s.power[i];
    q += s.power[i] * s.power[i];
  }
  Criterion k;
  // Squared deviations weighted by the children's shares, less their expected noise part,
  // sum_c f_c (1 - f_c) / f_c = 3 times Q / (N P)^2.
  double sq = 0;
  k.mean = total / rays / p;
  for (int c = 0; c < 4; ++c) {
    const double f = child_p[c] / p;
    k.x2 += (sum_c[c] - f * total) * (sum_c[c] - f * total) / (f * q);
    sq += f * std::pow(sum_c[c] / rays / child_p[c] - k.mean, 2);
  }
  k.noise = 3 * q / std::pow(rays * p, 2);
  k.rmsd = std::sqrt(sq - k.noise);
  return k;
}

size_t Level1Records(const std::vector<proto::CellRecord>& recs) {
  size_t n = 0;
  for (const auto& r : recs) n += KeyRoot(r.key()) == 0 && KeyLevel(r.key()) == 1;
  return n;
}

TEST(CaptureTree, SplitsExactlyWhenSignificantAndNoiseCorrectedRmsdExceedsTolerance) {
  constexpr uint64_t kRays = 100;
  constexpr int kPerChild = 1000;
  const double brdf[4] = {0.3, 0.3, 0.3, 0.9};
  const ExitSamples s = FourChildren(kPerChild, kRays, brdf);
  const Criterion k = RootZeroCriterion(s, kRays);
  // g_ref: the tree's whole ratio spread as a uniform BRDF over the hemisphere (pi sr
  // projected); all of it is in root 0 here.
  double total = 0;
  for (double v : s.power) total += v;
  const double g_ref = total / kRays / kPi;
  const double criterion = k.rmsd / g_ref;
  ASSERT_GT(k.x2, ChiSquareQuantile(3, kDefaultSubdivision.significance));
  ASSERT_GT(k.noise, 0.0);
  // The local test (rmsd > 1.5 tolerance x the cell's own BRDF, 4 g_ref here) is the weaker one.
  ASSERT_GT(k.mean, 3 * g_ref);
  for (double factor : {0.999999, 1.000001}) {
    const auto recs = BuildCaptureRecords(s, kRays, {criterion * factor, 1, 1}, SurfaceFrame());
    EXPECT_EQ(recs.size(), factor < 1 ? 4u : 1u) << "criterion " << criterion;
  }
  std::printf("X^2 = %.1f (threshold %.2f), noise-corrected RMSD / g_ref = %.4f\n", k.x2,
              ChiSquareQuantile(3, kDefaultSubdivision.significance), criterion);
  // The local test binds where the rest of the tree carries most of the light: a uniform BRDF
  // of 100 times the flux in root 1 (its exits at its children's centres in proportion to their
  // projected solid angles: X^2 = 0, it never splits) makes g_ref 25 times larger, and root 0
  // splits exactly when its RMSD exceeds local_factor x tolerance x its own mean BRDF.
  ExitSamples with_bright = s;
  const double bright[4] = {30, 30, 30, 30};
  with_bright.Append(FourChildren(kPerChild, kRays, bright, 1, 4 * kPerChild));
  const double local = k.rmsd / (kDefaultSubdivision.local_factor * k.mean);
  for (double factor : {0.999999, 1.000001}) {
    SubdivisionOptions o{local * factor, 1, 1};
    const auto recs = BuildCaptureRecords(with_bright, kRays, o, SurfaceFrame());
    EXPECT_EQ(Level1Records(recs), factor < 1 ? 4u : 0u) << "local criterion " << local;
    EXPECT_EQ(recs.size(), factor < 1 ? 5u : 2u);
    // Without the local test (local_factor 0) the global one, far from met, keeps it whole.
    o.local_factor = 0;
    EXPECT_EQ(BuildCaptureRecords(with_bright, kRays, o, SurfaceFrame()).size(), 2u);
  }
  std::printf("local criterion: RMSD / (1.5 x own BRDF) = %.4f\n", local);
  // The significance guard: the same flux in one exit per child is not distinguishable from a
  // uniform cell (X^2 is kPerChild times smaller), so it stays whole even at tolerance 0.
  const ExitSamples sparse = FourChildren(1, kRays, brdf);
  EXPECT_EQ(BuildCaptureRecords(sparse, kRays, {0.0, 1, 1}, SurfaceFrame()).size(), 1u);
  // Nor does a lax significance split it: the noise correction leaves no RMSD.
  EXPECT_EQ(BuildCaptureRecords(sparse, kRays, {0.0, 1, 1, 0.9}, SurfaceFrame()).size(), 1u);
  // The ray guard: min_rays above the cell's exits keeps it whole.
  EXPECT_EQ(BuildCaptureRecords(s, kRays, {0.0, 4 * kPerChild + 1, 1}, SurfaceFrame()).size(), 1u);
}

TEST(CaptureTree, ChiSquareQuantilesMatchTables) {
  // Abramowitz and Stegun, table 26.8.
  EXPECT_NEAR(ChiSquareQuantile(3, 0.05), 7.81473, 1e-4);
  EXPECT_NEAR(ChiSquareQuantile(3, 0.001), 16.2662, 1e-4);
  EXPECT_NEAR(ChiSquareQuantile(1, 0.01), 6.63490, 1e-4);
  EXPECT_NEAR(ChiSquareQuantile(100, 0.01), 135.807, 1e-3);
  EXPECT_NEAR(ChiSquareSurvival(3, 7.81473), 0.05, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(1000, 1000), 0.4941, 1e-3);
}

TEST(CaptureTree, VarianceIsTheBinomialEstimateAndSourcesAddFirst) {
  constexpr uint64_t kRays = 1000;
  constexpr int kHits = 100;
  const Vec3 dir = DirectionFromAngles(40, 10);
  ExitSamples one, split;
  one.bins = split.bins = 1;
  const double half = 0.5, quarter = 0.25;
  for (int i = 0; i < kHits; ++i) {
    one.Add(dir, false, i, &half);
    split.Add(dir, false, i, &quarter);  // two exits of the same ray into the same cell
    split.Add(dir, false, i, &quarter);
  }
  const double ratio = kHits * 0.5 / kRays;
  const double var = (kHits * 0.25 / kRays - ratio * ratio) / (kRays - 1);
  for (const ExitSamples* s : {&one, &split}) {
    const auto recs = BuildCaptureRecords(*s, kRays, {0.1, 64, 4}, SurfaceFrame());
    ASSERT_EQ(recs.size(), 1u);
    EXPECT_NEAR(recs[0].ratio(0), ratio, 1e-16);
    EXPECT_NEAR(recs[0].variance(0), var, 1e-18);
  }
  // A single incident ray has no variance estimate.
  EXPECT_EQ(BuildCaptureRecords(one, 1, {}, SurfaceFrame())[0].variance(0), 0.0);
  EXPECT_TRUE(BuildCaptureRecords(one, 0, {}, SurfaceFrame()).empty());
}

TEST(CaptureTree, ReflectedAndTransmittedAreSeparateTreesOverOneKeySpace) {
  ExitSamples s;
  s.bins = 2;
  const double p[2] = {0.1, 0.2};
  // A transmitted exit flagged as such, and a "reflected" one that leaves downwards (the key
  // space is the whole sphere for either flag).
  for (int i = 0; i < 10; ++i) s.Add({0.1, 0.2, -1}, true, i, p);
  for (int i = 0; i < 10; ++i) s.Add({0.1, 0.2, -1}, false, i, p);
  const auto recs = BuildCaptureRecords(s, 10, {0.1, 64, 5}, SurfaceFrame());
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_FALSE(recs[0].transmitted());
  EXPECT_TRUE(recs[1].transmitted());
  EXPECT_EQ(recs[0].key(), recs[1].key());
  EXPECT_EQ(KeyRoot(recs[0].key()), 4);
}

TEST(CaptureTree, DeterministicAndAppendKeepsOrder) {
  ExitSamples s = Diffuse(30000, 4, 0, 9);
  const ExitSamples lobe = [] {
    ExitSamples l;
    l.bins = 4;
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0, 0.05);
    const double p[4] = {0.01, 0.02, 0.03, 0.04};
    for (int i = 0; i < 30000; ++i) {
      l.Add(Normalize(DirectionFromAngles(45, 180) + Vec3(g(rng), g(rng), g(rng))), false,
            30000 + i, p);
    }
    return l;
  }();
  ExitSamples all = s;
  all.Append(lobe);
  const std::string a = Serialize(BuildCaptureRecords(all, 60000, {}, SurfaceFrame()));
  ExitSamples again;
  again.Append(s);
  again.Append(lobe);
  EXPECT_EQ(Serialize(BuildCaptureRecords(again, 60000, {}, SurfaceFrame())), a);
  EXPECT_EQ(Serialize(BuildCaptureRecords(all, 60000, {}, SurfaceFrame())), a);
}

// The Must-show claim on a real adaptive tree: its leaves (the records and the empty cells
// beside them) tile the sphere, so every direction, octahedron vertices and edges included,
// lies in exactly one leaf.
TEST(CaptureTree, EveryDirectionFallsInExactlyOneLeaf) {
  ExitSamples s;
  s.bins = 1;
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0, 0.15);
  const double p = 1;
  for (int i = 0; i < 50000; ++i) {  // a lobe straddling the +x+y+z vertex region and z = 0
    const Vec3 d = Normalize(Vec3(1, 1, 0.2) + Vec3(g(rng), g(rng), g(rng)));
    s.Add(d, d.z < 0, i, &p);
  }
  for (bool transmitted : {false, true}) {
    std::set<CellKey> records, inner;
    for (const auto& r : BuildCaptureRecords(s, 50000, {0.05, 32, 9}, SurfaceFrame())) {
      if (r.transmitted() != transmitted) continue;
      records.insert(r.key());
      for (CellKey k = r.key(); KeyLevel(k) > 0;) inner.insert(k = ParentKey(k));
    }
    std::vector<CellKey> leaves(records.begin(), records.end());
    for (int r = 0; r < 8; ++r) {
      if (!inner.count(RootKey(r)) && !records.count(RootKey(r))) leaves.push_back(RootKey(r));
    }
    for (CellKey k : inner) {
      for (int c = 0; c < 4; ++c) {
        const CellKey child = ChildKey(k, c);
        if (!inner.count(child) && !records.count(child)) leaves.push_back(child);
      }
    }
    int deepest = 0;
    for (CellKey k : leaves) deepest = std::max(deepest, KeyLevel(k));
    ASSERT_GT(deepest, 4);
    std::vector<Vec3> dirs;
    for (double a : {1.0, -1.0}) {
      for (double z0 : {0.0, -0.0}) {
        for (double z1 : {0.0, -0.0}) {
          dirs.push_back({a, z0, z1});
          dirs.push_back({z0, a, z1});
          dirs.push_back({z0, z1, a});
          for (double b : {1.0, -1.0}) {  // the 12 edges, and their midpoints
            for (double t : {0.5, 0.25, 0.125, 1e-9}) {
              dirs.push_back({a * std::cos(t), b * std::sin(t), z0});
              dirs.push_back({z0, a * std::cos(t), b * std::sin(t)});
              dirs.push_back({b * std::sin(t), z0, a * std::cos(t)});
            }
            dirs.push_back(Normalize({a, b, z0}));
            dirs.push_back(Normalize({z0, a, b}));
            dirs.push_back(Normalize({b, z0, a}));
          }
        }
      }
    }
    for (CellKey k : leaves) {  // every leaf's vertices and edge midpoints
      const Triangle t = CellTriangle(k);
      for (const Vec3& v : {t.a, t.b, t.c, Normalize(t.a + t.b), Normalize(t.b + t.c)}) {
        dirs.push_back(v);
      }
    }
    std::normal_distribution<double> n01;
    for (int i = 0; i < 2000; ++i) dirs.push_back(Normalize(Vec3(n01(rng), n01(rng), n01(rng))));
    for (size_t i = 0; i < dirs.size(); ++i) {
      const Vec3& d = dirs[i];
      // The cell holding d at every level, from one descent (LocateCell is consistent with
      // CellContains, checked in sphere_test); CellContains itself on a sample.
      std::vector<CellKey> located(deepest + 1);
      located[deepest] = LocateCell(d, deepest);
      for (int l = deepest; l > 0; --l) located[l - 1] = ParentKey(located[l]);
      int holders = 0, contains = 0;
      for (CellKey k : leaves) holders += located[KeyLevel(k)] == k;
      if (i % 16 == 0) {
        for (CellKey k : leaves) contains += CellContains(k, d);
        ASSERT_EQ(contains, 1) << d.x << " " << d.y << " " << d.z;
      }
      ASSERT_EQ(holders, 1) << d.x << " " << d.y << " " << d.z;
    }
    std::printf("%s tree: %zu leaves (%zu with records), deepest level %d, %zu directions\n",
                transmitted ? "transmitted" : "reflected", leaves.size(), records.size(), deepest,
                dirs.size());
  }
}

TEST(CaptureTree, MillionExitsTwentyBinsIsFast) {
  constexpr int kBins = 20, kExits = 1000000;
  ExitSamples s;
  s.bins = kBins;
  s.direction.reserve(kExits);
  s.power.reserve(size_t(kExits) * kBins);
  std::mt19937_64 rng(77);
  std::normal_distribution<double> g(0, 0.1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> spec(kBins);
  for (int i = 0; i < kExits; ++i) {
    // Half a glossy lobe about the mirror of 30 degrees, half diffuse.
    Vec3 d;
    if (i % 2) {
      d = Normalize(DirectionFromAngles(30, 180) + Vec3(g(rng), g(rng), g(rng)));
      if (d.z < 0) d.z = -d.z;
    } else {
      const double z = std::sqrt(u(rng)), phi = 2 * kPi * u(rng), r = std::sqrt(1 - z * z);
      d = {r * std::cos(phi), r * std::sin(phi), z};
    }
    for (int b = 0; b < kBins; ++b) spec[b] = 0.5 + 0.02 * b;
    s.Add(d, false, uint64_t(i / 2), spec.data());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto recs = BuildCaptureRecords(s, kExits / 2, {}, SurfaceFrame());
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int deepest = 0;
  for (const auto& r : recs) deepest = std::max(deepest, KeyLevel(r.key()));
  std::printf("10^6 exits x 20 bins: %zu records, deepest level %d, %.3f s\n", recs.size(), deepest,
              secs);
  const auto sum = SumRatios(recs, kBins, false);
  for (int b = 0; b < kBins; ++b) EXPECT_NEAR(sum[b], 2 * (0.5 + 0.02 * b), 1e-10);
  // About 0.5 s on one core; generous for a loaded CI machine (20 s seen under ASan + UBSan,
  // where deploy/sanitize.sh scales the budget).
  EXPECT_LT(secs, test_common::Scaled(10.0));
}

}  // namespace
}  // namespace gonio::storage
