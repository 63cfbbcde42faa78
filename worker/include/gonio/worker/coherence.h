// Where coherence ends in a material (DESIGN.md, "A stack of flat coherent layers is one optical
// element"; issue 25): which layers a job traces as closed-form coherent stacks, which in power.
// The tracer (worker/ray_tree.cpp) and `gonio info` read the same classification.
#ifndef GONIO_WORKER_COHERENCE_H_
#define GONIO_WORKER_COHERENCE_H_

#include <string>
#include <vector>

#include "gonio/material.pb.h"
#include "gonio/proto/plan.h"

namespace gonio::worker {

// A flat layer is coherent when its round trip at normal incidence, 2 n d, spans at most this
// many fringes across the job's narrowest bin in wavenumber (2 n d d_sigma_min): beyond it the
// bin average of its interference, sinc(pi 2 n d d_sigma), is below 1 / (4 pi) = 8% of the cross
// term in that bin and less in every wider one, and tracing it in power drops only that. A 20 um
// clear coat of n 1.5 at 20 bins over 380-780 nm spans 2.0 (coherent); 40 um spans 4.1 and a 100 um
// spacer 10 (incoherent). The closed form's cost grows with the fringes (stack_optics.h).
inline constexpr double kCoherentFringes = 4.0;

struct LayerCoherence {
  enum class Trace {
    kExactTree,      // a translation-invariant flat stack: one ray tree, every path summed with
                     // its bin-averaged interference, whatever the thickness (paper 2.2)
    kCoherentStack,  // part of a coherent flat stack: closed form per bin and polarization
    kIncoherent,     // traced by rays; its multiple reflections add in power
  };
  Trace trace = Trace::kIncoherent;
  double fringes = 0.0;  // 2 n d d_sigma_min
  std::string note;      // why, in words (`gonio info`)
};

// True when the material is a periodic stack of flat layers over a black or transparent backing:
// no inclusions, no rough interfaces, no Lambertian backing (the tracer's translation-invariant
// case).
bool IsFlatStack(const proto::Material& material);

// True when a validated RefractiveIndex varies with wavelength or absorbs (k > 0 somewhere).
bool PerBinIndex(const proto::RefractiveIndex& index);

// True when a layer's, the backing's or a platelet film's RefractiveIndex is PerBinIndex, or a
// layer holds metallic flakes: the tracer then gives those per-bin complex indices (issue 28).
bool HasPerBinOptics(const proto::Material& material);

// Whether a plan has each ray meet the tile turned by its own random azimuth
// (SamplingPlan.azimuth_average; unset: yes, proto::AveragesOrientation), so the database holds the
// BRDF averaged over the sample's orientations. A flat stack is never turned (it is isotropic).
bool PlanAveragesOrientation(const proto::SamplingPlan& plan);

// One entry per layer of a validated material, for a job of these bins.
std::vector<LayerCoherence> ClassifyLayers(const proto::Material& material,
                                           const std::vector<proto::WavelengthBin>& bins);

}  // namespace gonio::worker

#endif  // GONIO_WORKER_COHERENCE_H_
