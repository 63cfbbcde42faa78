// The ray tree inside one TiO2-coated mica platelet (paper 4.2): real thin layers (four parallel
// faces and the edges), Fresnel at every face, phase carried as optical path, and the coherent
// summation of section 2.2 applied where the tree leaves the platelet. Private to gonio_worker.
//
// Why the sum is taken at the platelet and not in the far field: every exit of the tree through
// one face is parallel to the others (the faces are parallel), so they form one beam whose
// interference is complete the moment it leaves; summing there gives the same bin-averaged power
// as summing far away, but lets the rest of the tracer carry one ray per beam instead of the
// hundreds of members a three-film stack produces -- otherwise every further platelet the beam
// meets would multiply the tree again. The beam's members are a few um apart at most; the beam
// is carried on from its strongest member's exit point and starts a new coherence group. A face
// hit (closed form, stack_optics.h) leaves as separate s and p beams, each with its own spectrum;
// a tree's beam carries its strongest member's polarization.
#ifndef GONIO_WORKER_PLATELET_OPTICS_H_
#define GONIO_WORKER_PLATELET_OPTICS_H_

#include <vector>

#include "fields.h"
#include "inclusions.h"
#include "stack_optics.h"

namespace gonio::worker {

struct PlateletIndices {
  double matrix = 1.0, coating = 1.0, mica = 1.0;
  // Issue 28: N = n - i k per bin of the coating and the mica when their RefractiveIndex varies
  // or absorbs (null: the real index above in every bin). A face hit's closed form takes them
  // per bin; the paths through a side wall, traced as rays, keep the real indices above (n at
  // proto::kReferenceWavelengthNm), as do face hits traced as trees (SamplingPlan.platelet_trees,
  // which the tracer then refuses).
  const std::vector<Complex>* coating_bins = nullptr;
  const std::vector<Complex>* mica_bins = nullptr;
};

// One beam leaving a platelet.
struct PlateletBeam {
  Vec3 point;                 // world, on the platelet's box, where its strongest member leaves
  Vec3 dir;                   // world, unit
  CVec3 e1, e2;               // the strongest member's fields, scaled to FieldPower(e1, e2) = 1
  std::vector<double> power;  // per bin: bin-averaged coherent power / incoming field power
  bool transmitted = false;   // through the stack (a coherent flat stack's beams: ray_tree.cpp)
};

// Spectral bins as wavenumber intervals [lo, hi] in 1/nm (proto::WavelengthBin's sigma range).
struct SigmaBin {
  double lo, hi;
};

// Per-thread scratch of the platelet tree, reused between calls (no allocation per segment once
// warm). Not thread-safe; one per tracer.
class PlateletTracer {
 public:
  // Children whose power falls below `relative_cut` of the incoming power are cut (and counted):
  // the cross terms a cut branch would have added are of order 2 sqrt(cut), so a small value
  // keeps the energy of the coherent sums balanced.
  // `face_trees`: trace hits through a face as a ray tree (the method before issue 9, kept as
  // the reference the closed form is tested against; SamplingPlan.platelet_trees) instead of in
  // closed form.
  PlateletTracer(std::vector<SigmaBin> bins, double relative_cut, bool face_trees = false);

  // Traces a ray of fields (e1, e2) arriving from the matrix at `point` on the box of `p` along
  // `dir`, entering through face `axis` (0: x, 1: y, 2: z, platelet-local) on `side` (+1, -1).
  // Fills `beams` (cleared first) with power[b] for the bins where active[b] is true (0 in the
  // others, which are not computed). `rng` decides the Russian roulette of hits through a side
  // wall, which are summed in power (see platelet_optics.cpp). Returns the fraction of the
  // incoming power cut.
  double Trace(const PlateletInclusion& p, const PlateletIndices& n, const Vec3& point,
               const Vec3& dir, const CVec3& e1, const CVec3& e2, int axis, int side,
               const std::vector<char>& active, Rng& rng, std::vector<PlateletBeam>* beams);

  // Segments traced inside platelets since construction (for throughput).
  uint64_t segments() const { return segments_; }

 private:
  struct State {
    int layer;  // 0 lower coating, 1 mica, 2 upper coating
    int depth;
    Vec3 pos, dir;  // platelet-local
    double path;    // optical path from the entry point, um
    CVec3 e1, e2;   // platelet-local frame
  };
  struct Member {
    Vec3 pos, dir;
    double path_ref;  // far-field optical path (2.2), um
    CVec3 e1, e2;
  };
  void Merge(std::vector<State>* level);
  // A hit through a face in closed form (see platelet_optics.cpp): `lp` on the face, `ld`, `e1`
  // and `e2` platelet-local.
  void FaceHit(const PlateletInclusion& p, const PlateletIndices& n, const Vec3& lp, const Vec3& ld,
               int side, const CVec3& e1, const CVec3& e2, double in_power,
               const std::vector<char>& active, std::vector<PlateletBeam>* beams);
  void Collapse(const PlateletInclusion& p, double in_power, bool coherent,
                const std::vector<char>& active, std::vector<PlateletBeam>* beams);

  std::vector<SigmaBin> bins_;
  double relative_cut_;
  bool face_trees_;
  uint64_t segments_ = 0;
  std::vector<State> level_, next_;
  std::vector<Member> members_;
  std::vector<size_t> order_;
  std::vector<int> beam_of_;
  std::vector<size_t> heads_, mains_, counts_;
  std::vector<double> sums_;
  std::vector<char> dead_;
  std::vector<Complex> z_, w_;
  StackAverager stack_;  // FaceHit's closed form
};

}  // namespace gonio::worker

#endif  // GONIO_WORKER_PLATELET_OPTICS_H_
