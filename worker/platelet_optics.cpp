#include "platelet_optics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "stack_optics.h"

namespace gonio::worker {
namespace {

// Internal bounces before a branch is cut (and counted): a ray trapped by total internal
// reflection in a coating walks to an edge in a few hundred bounces.
constexpr int kMaxInternalDepth = 2000;
// Two states are the same wave when layer, direction, position and optical path agree this well
// (um); paths with the same traversal counts of each film meet exactly, up to rounding.
constexpr double kSameState = 1e-9;
// Simpson intervals per bin are chosen so that the phase of the widest path difference in a beam
// advances by at most this much (rad) per interval: the rule's error is then ~1e-4 of the cross
// terms.
constexpr double kMaxPhaseStep = 0.5;
constexpr int kMinIntervals = 2, kMaxIntervals = 8;
// Members weaker than this fraction of the strongest do not set the node spacing.
constexpr double kStrong = 1e-6;
// A hit whose tree grows past this many segments (rays walking along a platelet towards an
// edge at grazing angles) is cut there, and the rest counted as cut off.
constexpr uint64_t kMaxHitSegments = 20000;
// How far past a side wall (um, sideways) a ray may cross the plane of a face and still be traced
// as a hit of that face (see Trace): a few times the lateral walk of the waves that matter.
constexpr double kEdgeReach = 2.0;
CVec3 LocalField(const PlateletInclusion& p, const CVec3& e) {
  return {Project(e, p.u), Project(e, p.v), Project(e, p.n)};
}
CVec3 WorldField(const PlateletInclusion& p, const CVec3& e) {
  return Scaled(p.u, e.x) + Scaled(p.v, e.y) + Scaled(p.n, e.z);
}
double Comp(const Vec3& v, int k) { return k == 0 ? v.x : k == 1 ? v.y : v.z; }

}  // namespace

PlateletTracer::PlateletTracer(std::vector<SigmaBin> bins, double relative_cut, bool face_trees)
    : bins_(std::move(bins)), relative_cut_(relative_cut), face_trees_(face_trees) {}

double PlateletTracer::Trace(const PlateletInclusion& p, const PlateletIndices& n,
                             const Vec3& point, const Vec3& dir, const CVec3& e1, const CVec3& e2,
                             int axis, int side, const std::vector<char>& active, Rng& rng,
                             std::vector<PlateletBeam>* beams) {
  beams->clear();
  members_.clear();
  level_.clear();
  const double in_power = FieldPower(e1, e2);
  if (!(in_power > 0.0)) return 0.0;
  const double cut_abs = relative_cut_ * in_power;
  const double hw = p.half_width;
  const double index[3] = {n.coating, n.mica, n.coating};
  double cut = 0.0;
  // A hit through a face is summed coherently (issue 9 item 1; section 2.2), and its internal
  // waves see the faces only: the film is continued past the side walls. The waves of a face hit
  // that still matter walk at most a few um sideways (each round trip keeps only the faces'
  // reflectance, ~0.1-0.3), against platelets 10-100 um wide, so only hits that land within
  // that distance of an edge are changed, and there the choice is between two approximations
  // of the edge's diffraction: continuing the film gives the complete Airy series (the
  // oblique transfer-matrix stack, energy exact), while splitting the series at the wall leaves
  // partial Airy series whose coherent sums miss their interference -- booked as cut off, that
  // was up to 5e-3 of the incident power in bins of pearl and iridescent-blue at 60 degrees,
  // and summing such hits in power instead (the tracer's first choice) made 10-45% of an
  // oblique 20 um platelet's reflection incoherent, an artefact growing as 1 / width. Beams
  // carry on from their strongest member, which leaves within the platelet's box but for hits
  // at its very rim.
  // The same approximation from outside: a ray that meets a side wall but crosses the plane of
  // the face it faces within kEdgeReach of the wall (behind it, along the ray) is traced as a
  // hit of that face at the crossing -- the film continued past its rim by as much as its
  // waves are, so the platelet's edge (0.1-0.7 um thick, of the order of a wavelength) is not
  // a ray-optical prism. The step back along the ray offsets every path of the hit alike, so
  // it drops out of the sums (only path differences within a beam matter, 2.2). Rays nearly
  // parallel to the faces, which cross that plane farther away, are true edge hits: no Airy series
  // to keep and are summed in power, with one Russian-roulette child per split
  // (power-conserving, unbiased), so a wave trapped by total internal reflection walking along
  // the platelet costs one path.
  Vec3 lp = ToLocal(p, point - p.center);
  const Vec3 ld = ToLocal(p, dir);
  if (axis != 2 && ld.z != 0.0) {
    const double zf = ld.z < 0.0 ? p.z[3] : p.z[0];
    const double back = (zf - lp.z) / ld.z;  // <= 0: behind the wall along the ray
    const Vec3 q = lp + ld * back;
    if (-back * std::sqrt(std::max(0.0, 1.0 - ld.z * ld.z)) <= kEdgeReach) {
      lp = q;
      axis = 2;
      side = ld.z < 0.0 ? 1 : -1;
    }
  }
  const bool coherent = axis == 2;
  // Snap onto the entry face: the double refinement put it there up to rounding.
  if (axis == 2) {
    lp.z = side > 0 ? p.z[3] : p.z[0];
  } else if (axis == 0) {
    lp.x = side * hw;
  } else {
    lp.y = side * hw;
  }
  int layer = 0;
  if (axis == 2) {
    layer = side > 0 ? 2 : 0;
  } else {
    layer = lp.z < p.z[1] ? 0 : lp.z < p.z[2] ? 1 : 2;
  }
  if (coherent && !face_trees_) {
    FaceHit(p, n, lp, ld, side, LocalField(p, e1), LocalField(p, e2), in_power, active, beams);
    return 0.0;
  }
  const Vec3 facing = axis == 0   ? Vec3(side, 0, 0)
                      : axis == 1 ? Vec3(0, side, 0)
                                  : Vec3(0, 0, side);
  InterfaceSplit split;
  SplitAtInterface(ld, facing, n.matrix, index[layer], LocalField(p, e1), LocalField(p, e2),
                   &split);
  ++segments_;
  members_.push_back({lp, split.r_dir, -n.matrix * Dot(lp, split.r_dir), split.r1, split.r2});
  if (!split.tir) {
    const double pt = FieldPower(split.t1, split.t2);
    if (pt < cut_abs) {
      cut += pt;
    } else {
      level_.push_back({layer, 1, lp, split.t_dir, 0.0, split.t1, split.t2});
    }
  }

  const uint64_t first_segment = segments_;
  while (!level_.empty()) {
    next_.clear();
    if (segments_ - first_segment > kMaxHitSegments) {
      for (const State& s : level_) cut += FieldPower(s.e1, s.e2);
      break;
    }
    for (const State& s : level_) {
      ++segments_;
      // Next boundary: the face ahead in z, or (hits through a side wall only) a side wall.
      double t = std::numeric_limits<double>::infinity();
      int hit_axis = -1;
      if (s.dir.z != 0.0) {
        const double zf = s.dir.z > 0.0 ? p.z[s.layer + 1] : p.z[s.layer];
        t = std::max(0.0, (zf - s.pos.z) / s.dir.z);
        hit_axis = 2;
      }
      for (int k = 0; k < 2 && !coherent; ++k) {
        const double dk = Comp(s.dir, k), ok = Comp(s.pos, k);
        if (dk == 0.0) continue;
        const double tk = std::max(0.0, ((dk > 0.0 ? hw : -hw) - ok) / dk);
        if (tk < t) {
          t = tk;
          hit_axis = k;
        }
      }
      if (hit_axis < 0) {  // cannot happen for a unit direction; counted, never silent
        cut += FieldPower(s.e1, s.e2);
        continue;
      }
      Vec3 pos = s.pos + s.dir * t;
      const double path = s.path + index[s.layer] * t;
      int other;  // -1: the matrix outside
      Vec3 face;  // facing the ray
      if (hit_axis == 2) {
        const bool up = s.dir.z > 0.0;
        pos.z = up ? p.z[s.layer + 1] : p.z[s.layer];
        other = up ? (s.layer == 2 ? -1 : s.layer + 1) : (s.layer == 0 ? -1 : s.layer - 1);
        face = Vec3(0, 0, up ? -1.0 : 1.0);
      } else {
        const double sgn = Comp(s.dir, hit_axis) > 0.0 ? 1.0 : -1.0;
        if (hit_axis == 0) {
          pos.x = sgn * hw;
          face = Vec3(-sgn, 0, 0);
        } else {
          pos.y = sgn * hw;
          face = Vec3(0, -sgn, 0);
        }
        other = -1;
      }
      const double n2 = other < 0 ? n.matrix : index[other];
      SplitAtInterface(s.dir, face, index[s.layer], n2, s.e1, s.e2, &split);
      if (!split.tir && !coherent) {
        // The hit is summed in power (see above): no interference left to keep, so one child
        // by Russian roulette, scaled to its parent's power (power-conserving, unbiased). A
        // grazing wave walking along the platelet to its edges then costs one path, not a tree.
        const double fr = FieldPower(split.r1, split.r2), ft = FieldPower(split.t1, split.t2);
        if (!(fr + ft > 0.0)) continue;
        const bool pick_r = rng.Uniform() * (fr + ft) < fr;
        const double scale = std::sqrt((fr + ft) / (pick_r ? fr : ft));
        if (pick_r) {
          split.r1 = split.r1 * scale;
          split.r2 = split.r2 * scale;
          split.t1 = split.t2 = CVec3{};
        } else {
          split.t1 = split.t1 * scale;
          split.t2 = split.t2 * scale;
          split.r1 = split.r2 = CVec3{};
        }
      }
      const double pr = FieldPower(split.r1, split.r2);
      if (pr == 0.0) {
        // rouletted away
      } else if (pr < cut_abs || s.depth >= kMaxInternalDepth) {
        cut += pr;
      } else {
        next_.push_back({s.layer, s.depth + 1, pos, split.r_dir, path, split.r1, split.r2});
      }
      if (split.tir) continue;
      if (other < 0) {
        if (FieldPower(split.t1, split.t2) == 0.0) continue;
        members_.push_back(
            {pos, split.t_dir, path - n.matrix * Dot(pos, split.t_dir), split.t1, split.t2});
        continue;
      }
      const double pt = FieldPower(split.t1, split.t2);
      if (pt == 0.0) continue;
      if (pt < cut_abs || s.depth >= kMaxInternalDepth) {
        cut += pt;
      } else {
        next_.push_back({other, s.depth + 1, pos, split.t_dir, path, split.t1, split.t2});
      }
    }
    Merge(&next_);
    std::swap(level_, next_);
  }
  Collapse(p, in_power, coherent, active, beams);
  return cut / in_power;
}

// A hit through a face, in closed form (issue 9, cheaper platelet hits). Its waves see the faces
// only (the film continued past the side walls, see Trace), so the platelet is a plane-parallel
// coating / mica / coating stack in the matrix, and the complete Airy series of the tree -- summed
// to infinite depth, nothing cut -- is the characteristic-matrix result of stack_optics.h,
// bin-averaged; R + T = 1 at every node, so the ledger balances to rounding. s and p are the
// stack's eigenpolarizations, and their powers differ from bin to bin, so the hit leaves as four
// beams (issue 25 item 2): reflected s and p from the entry point, transmitted s and p from the
// far face, shifted by the refracted walk through the layers; each carries its own polarization
// and its own spectrum, so the next Fresnel event sees every bin's s/p split (one beam of the
// spectral mean polarization, before, lost it). Against the tree the powers agree to its cut
// (tests/worker/platelet_closed_form_test.cpp) at a hundredth of the cost.
void PlateletTracer::FaceHit(const PlateletInclusion& p, const PlateletIndices& n, const Vec3& lp,
                             const Vec3& ld, int side, const CVec3& e1, const CVec3& e2,
                             double in_power, const std::vector<char>& active,
                             std::vector<PlateletBeam>* beams) {
  ++segments_;
  const Vec3 facing(0.0, 0.0, static_cast<double>(side));  // Dot(ld, facing) < 0
  const double ci = std::clamp(-Dot(ld, facing), 0.0, 1.0);
  const Vec3 s = SDirection(ld, facing);
  const Vec3 p_i = Cross(s, ld);
  const Vec3 r_dir(ld.x, ld.y, -ld.z);
  const Vec3 p_r = Cross(s, r_dir);
  const Complex es[2] = {Project(e1, s), Project(e2, s)};
  const Complex ep[2] = {Project(e1, p_i), Project(e2, p_i)};
  const double ws = 0.5 * (std::norm(es[0]) + std::norm(es[1])) / in_power;
  const double wp = 0.5 * (std::norm(ep[0]) + std::norm(ep[1])) / in_power;

  // The layers in the order the ray meets them.
  const double top[3] = {p.z[3] - p.z[2], p.z[2] - p.z[1], p.z[1] - p.z[0]};
  const double fi[3] = {n.coating, n.mica, n.coating};
  StackFilm films[3];
  for (int j = 0; j < 3; ++j) {
    const int k = side > 0 ? j : 2 - j;
    films[j] = {Complex(fi[k], 0.0), 1000.0 * top[k]};
  }
  const size_t nb = bins_.size();
  sums_.assign(4 * nb, 0.0);  // <R_s>, <R_p>, <T_s>, <T_p> per bin
  for (size_t b = 0; b < nb; ++b) {
    if (!active[b]) continue;
    if (n.coating_bins != nullptr || n.mica_bins != nullptr) {
      const Complex coat = n.coating_bins ? (*n.coating_bins)[b] : Complex(n.coating);
      const Complex mica = n.mica_bins ? (*n.mica_bins)[b] : Complex(n.mica);
      films[0].index = films[2].index = coat;
      films[1].index = mica;
    }
    const StackPowers pw =
        stack_.Average(n.matrix, n.matrix, ci, films, 3, bins_[b].lo, bins_[b].hi);
    double* out = &sums_[4 * b];
    out[0] = pw.rs, out[1] = pw.rp, out[2] = pw.ts, out[3] = pw.tp;
  }
  const double walk = StackWalkUm(n.matrix, ci, films, 3);
  // The beams: reflected s, reflected p, transmitted s, transmitted p.
  for (int which = 0; which < 4; ++which) {
    const bool refl = which < 2, is_s = which % 2 == 0;
    const double w = is_s ? ws : wp;
    // A polarization carrying nothing (or ~1e-32 of rounding in a purely s or p wave) makes no
    // beam; what it would carry is booked as cut off (InteractPlatelet: in minus out).
    if (!(w > 1e-15)) continue;
    PlateletBeam out;
    out.power.assign(nb, 0.0);
    bool any = false;
    for (size_t b = 0; b < nb; ++b) {
      if (!active[b]) continue;
      out.power[b] = w * sums_[4 * b + which];
      any |= out.power[b] > 0.0;
    }
    if (!any) continue;
    const Vec3 dir = refl ? r_dir : ld;
    const Vec3 basis = is_s ? s : (refl ? p_r : p_i);
    const Complex* c = is_s ? es : ep;
    const double norm = 1.0 / std::sqrt(w * in_power);  // FieldPower 1
    Vec3 exit = lp;
    if (!refl) {
      const double h = std::sqrt(ld.x * ld.x + ld.y * ld.y);
      if (h > 0.0) exit = exit + Vec3(ld.x / h, ld.y / h, 0.0) * walk;
      exit.z = side > 0 ? p.z[0] : p.z[3];
    }
    out.point = p.center + ToWorld(p, exit);
    out.dir = Normalize(ToWorld(p, dir));
    out.e1 = WorldField(p, Scaled(basis, c[0] * norm));
    out.e2 = WorldField(p, Scaled(basis, c[1] * norm));
    out.transmitted = !refl;
    beams->push_back(std::move(out));
  }
}

// Paths with the same numbers of traversals of each film (in any order) arrive at the same point
// with the same optical path: they are one wave, and adding their fields keeps the tree
// polynomial instead of exponential in depth.
void PlateletTracer::Merge(std::vector<State>* level) {
  if (level->size() < 2) return;
  order_.resize(level->size());
  std::iota(order_.begin(), order_.end(), 0);
  std::sort(order_.begin(), order_.end(), [&](size_t a, size_t b) {
    const State &sa = (*level)[a], &sb = (*level)[b];
    if (sa.path != sb.path) return sa.path < sb.path;
    return a < b;
  });
  std::vector<char>& dead = dead_;
  dead.assign(level->size(), 0);
  for (size_t i = 0; i < order_.size(); ++i) {
    State& a = (*level)[order_[i]];
    if (dead[order_[i]]) continue;
    for (size_t j = i + 1; j < order_.size(); ++j) {
      State& b = (*level)[order_[j]];
      if (b.path - a.path > kSameState) break;
      if (dead[order_[j]] || b.layer != a.layer || Length(b.dir - a.dir) > 1e-12 ||
          Length(b.pos - a.pos) > kSameState) {
        continue;
      }
      a.e1 = a.e1 + b.e1;
      a.e2 = a.e2 + b.e2;
      dead[order_[j]] = 1;
    }
  }
  size_t w = 0;
  for (size_t i = 0; i < level->size(); ++i) {
    if (!dead[i]) (*level)[w++] = (*level)[i];
  }
  level->resize(w);
}

// Section 2.2 at the platelet: the parallel members of each beam summed field by field with phase
// 2 pi sigma P', the |sum|^2 averaged over each bin by composite Simpson in sigma. All beams of a
// hit share the nodes: at every node the beams' powers plus the cut add up to the incoming power
// (Fresnel conserves it pointwise in sigma), so the ledger balances whatever the rule's accuracy.
// The node count follows the path spread of the members that matter (power above kStrong of the
// strongest): weaker members' cross terms are too small for their sampling to show.
void PlateletTracer::Collapse(const PlateletInclusion& p, double in_power, bool coherent,
                              const std::vector<char>& active, std::vector<PlateletBeam>* beams) {
  const size_t m = members_.size();
  std::vector<int>& beam = beam_of_;
  beam.assign(m, -1);
  heads_.clear();
  double strongest = 0.0;
  sums_.clear();
  for (size_t i = 0; i < m; ++i) {
    strongest = std::max(strongest, FieldPower(members_[i].e1, members_[i].e2));
    for (size_t h = 0; h < heads_.size(); ++h) {
      if (Length(members_[heads_[h]].dir - members_[i].dir) < 1e-9) {
        beam[i] = static_cast<int>(h);
        break;
      }
    }
    if (beam[i] < 0) {
      beam[i] = static_cast<int>(heads_.size());
      heads_.push_back(i);
    }
  }
  const size_t nb = bins_.size(), nh = heads_.size();
  // Per beam: the strongest member (it carries the beam on) and the strong members' path spread.
  mains_.assign(nh, 0);
  std::vector<double> main_power(nh, -1.0);
  counts_.assign(nh, 0);
  sums_.assign(nh, 0.0);
  for (size_t i = 0; i < m; ++i) {
    const int h = beam[i];
    ++counts_[h];
    const double pw = FieldPower(members_[i].e1, members_[i].e2);
    sums_[h] += pw;
    if (pw > main_power[h]) {
      main_power[h] = pw;
      mains_[h] = i;
    }
  }
  double span = 0.0;  // nm
  {
    std::vector<double> lo(nh, 0.0), hi(nh, 0.0);
    for (size_t i = 0; i < m; ++i) {
      if (FieldPower(members_[i].e1, members_[i].e2) < kStrong * strongest) continue;
      const int h = beam[i];
      const double d = (members_[i].path_ref - members_[mains_[h]].path_ref) * 1000.0;
      lo[h] = std::min(lo[h], d);
      hi[h] = std::max(hi[h], d);
    }
    for (size_t h = 0; h < nh; ++h) span = std::max(span, hi[h] - lo[h]);
  }
  for (size_t h = 0; h < nh; ++h) {
    const Member& mm = members_[mains_[h]];
    PlateletBeam out;
    out.point = p.center + ToWorld(p, mm.pos);
    out.dir = Normalize(ToWorld(p, mm.dir));
    const double norm = 1.0 / std::sqrt(main_power[h]);
    out.e1 = WorldField(p, mm.e1 * norm);
    out.e2 = WorldField(p, mm.e2 * norm);
    out.power.assign(nb, 0.0);
    for (size_t b = 0; b < nb; ++b) {
      if (active[b]) out.power[b] = (coherent ? main_power[h] : sums_[h]) / in_power;
    }
    beams->push_back(std::move(out));
  }
  if (!coherent) return;
  for (size_t b = 0; b < nb; ++b) {
    if (!active[b]) continue;
    const double width = bins_[b].hi - bins_[b].lo;
    int k = 2 * static_cast<int>(std::ceil(2.0 * kPi * span * width / (2.0 * kMaxPhaseStep)));
    k = std::clamp(k, kMinIntervals, kMaxIntervals);
    const double step = width / k;
    for (size_t h = 0; h < nh; ++h) {
      if (counts_[h] < 2) continue;  // one member: |sum|^2 is constant in sigma
      const Member& mm = members_[mains_[h]];
      Vec3 b1, b2;
      TransverseBasis(mm.dir, &b1, &b2);
      z_.assign(static_cast<size_t>(k + 1) * 4, Complex(0.0, 0.0));
      for (size_t i = heads_[h]; i < m; ++i) {
        if (beam[i] != static_cast<int>(h)) continue;
        const Member& mb = members_[i];
        const double d = (mb.path_ref - mm.path_ref) * 1000.0;
        const Complex c0 = Project(mb.e1, b1), c1 = Project(mb.e1, b2);
        const Complex c2 = Project(mb.e2, b1), c3 = Project(mb.e2, b2);
        Complex z = std::polar(1.0, 2.0 * kPi * bins_[b].lo * d);
        const Complex w = std::polar(1.0, 2.0 * kPi * step * d);
        Complex* s = z_.data();
        for (int q = 0; q <= k; ++q, s += 4) {
          s[0] += c0 * z;
          s[1] += c1 * z;
          s[2] += c2 * z;
          s[3] += c3 * z;
          z *= w;
        }
      }
      double sum = 0.0;
      const Complex* s = z_.data();
      for (int q = 0; q <= k; ++q, s += 4) {
        const double pw =
            0.5 * (std::norm(s[0]) + std::norm(s[1]) + std::norm(s[2]) + std::norm(s[3]));
        sum += pw * (q == 0 || q == k ? 1.0 : (q % 2 ? 4.0 : 2.0));
      }
      (*beams)[h].power[b] = sum / (3.0 * k) / in_power;  // (step / 3) sum / width
    }
  }
}

}  // namespace gonio::worker
