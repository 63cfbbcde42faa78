#include "gonio/worker/coherence.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/proto/plan.h"

namespace gonio::worker {
namespace {

bool RoughTop(const proto::Layer& l) {
  return l.top().has_gaussian() && l.top().gaussian().rms_height_um() > 0.0;
}

bool HasInclusions(const proto::Layer& l) {
  return l.has_spheres() || l.has_platelets() || l.has_flakes();
}

}  // namespace

bool IsFlatStack(const proto::Material& material) { return proto::IsFlatLayerStack(material); }

bool PerBinIndex(const proto::RefractiveIndex& r) {
  absl::StatusOr<proto::RefractiveIndex> resolved = proto::ResolveLibrary(r);
  if (!resolved.ok()) return false;  // refused by validation
  if (!proto::IsConstantIndex(*resolved)) return true;
  return resolved->form_case() == proto::RefractiveIndex::kTable &&
         std::any_of(resolved->table().k().begin(), resolved->table().k().end(),
                     [](double k) { return k != 0.0; });
}

namespace {
bool PerBin(bool has, const proto::RefractiveIndex& r) { return has && PerBinIndex(r); }
}  // namespace

bool HasPerBinOptics(const proto::Material& material) {
  for (const proto::Layer& l : material.layers()) {
    if (PerBin(l.has_refractive_index(), l.refractive_index()) || l.has_flakes() ||
        PerBin(l.platelets().has_coating_refractive_index(),
               l.platelets().coating_refractive_index()) ||
        PerBin(l.platelets().has_mica_refractive_index(), l.platelets().mica_refractive_index())) {
      return true;
    }
  }
  return PerBin(material.backing().has_refractive_index(), material.backing().refractive_index());
}

bool PlanAveragesOrientation(const proto::SamplingPlan& plan) {
  return proto::AveragesOrientation(plan);
}

std::vector<LayerCoherence> ClassifyLayers(const proto::Material& material,
                                           const std::vector<proto::WavelengthBin>& bins) {
  double narrowest = INFINITY;  // 1/nm
  for (const proto::WavelengthBin& b : bins) {
    narrowest = std::min(narrowest, 1.0 / b.lo_nm - 1.0 / b.hi_nm);
  }
  if (!std::isfinite(narrowest)) narrowest = 0.0;
  // A flat stack with per-bin media is traced through its coherent stacks' closed form instead
  // of one ray tree (ray_tree.cpp, MakeTask).
  const bool flat = IsFlatStack(material) && !HasPerBinOptics(material);
  const int n = material.layers_size();
  std::vector<LayerCoherence> out(n);
  for (int k = 0; k < n; ++k) {
    const proto::Layer& l = material.layers(k);
    LayerCoherence& c = out[k];
    c.fringes = 2.0 * proto::LayerIndex(l) * proto::LayerThicknessUm(l) * 1000.0 * narrowest;
    if (flat) {
      c.trace = LayerCoherence::Trace::kExactTree;
      c.note = "flat stack: one ray tree, every path summed with its bin-averaged interference";
      continue;
    }
    const bool bottom_flat = k + 1 < n ? !RoughTop(material.layers(k + 1))
                                       : material.backing().kind() != proto::Backing::LAMBERTIAN;
    if (HasInclusions(l)) {
      c.note = "scattering (inclusions): traced by rays";
    } else if (RoughTop(l) || !bottom_flat) {
      c.note = RoughTop(l) ? "rough top: traced by rays, reflections add in power"
                           : "bounded by a rough or diffuse surface below: traced by rays, "
                             "reflections add in power";
    } else if (c.fringes > kCoherentFringes) {
      c.note = absl::StrFormat(
          "incoherent: its round trip spans %.3g fringes of the narrowest bin (coherent up to "
          "%g), so a bin's phase over it is meaningless; traced in power",
          c.fringes, kCoherentFringes);
    } else {
      c.trace = LayerCoherence::Trace::kCoherentStack;
      c.note = absl::StrFormat(
          "coherent flat stack: closed form per bin and polarization (%.3g fringes of the "
          "narrowest bin)",
          c.fringes);
    }
  }
  return out;
}

}  // namespace gonio::worker
