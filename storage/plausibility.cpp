// The completion check's material-aware part (issue 27): what a worker's result may claim given
// the material it was traced for. storage/brdf.h states the rules.
#include <array>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "gonio/proto/material_io.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio::storage {
namespace {

// |r| of the interface from index na to nb for the invariant s = n sin(theta), per polarization
// (Fresnel amplitude coefficients); 1 where either side is past its critical angle.
std::array<double, 2> InterfaceReflection(double na, double nb, double s) {
  const double sa = s / na, sb = s / nb;
  if (sa >= 1 || sb >= 1) return {1.0, 1.0};
  const double ca = std::sqrt(1 - sa * sa), cb = std::sqrt(1 - sb * sb);
  const double rs = (na * ca - nb * cb) / (na * ca + nb * cb);
  const double rp = (nb * ca - na * cb) / (nb * ca + na * cb);
  return {std::abs(rs), std::abs(rp)};
}

// A stack of flat layers of real, constant indices: the bound below holds for it. Flakes scatter
// like inclusions, and a refractive_index override (issue 28: a metal's complex index, a
// dispersive one) reflects more than any real index would -- no bound there.
bool IsRealIndexFlatStack(const proto::Material& m) {
  if (m.backing().kind() == proto::Backing::LAMBERTIAN) return false;
  if (m.backing().has_refractive_index() || m.has_ambient_refractive_index()) return false;
  for (const proto::Layer& l : m.layers()) {
    if (l.top().shape_case() == proto::Interface::kGaussian) return false;
    if (l.has_spheres() || l.has_platelets() || l.has_flakes()) return false;
    if (l.has_refractive_index()) return false;
  }
  return true;
}

}  // namespace

double FlatStackReflectanceBound(const proto::Material& m, double theta_deg) {
  if (!IsRealIndexFlatStack(m)) return 1.0;
  // Reflection coefficients compose like tanh of sums: two reflectors |ra|, |rb| with any phase
  // between them reflect at most (|ra| + |rb|) / (1 + |ra||rb|) = tanh(atanh|ra| + atanh|rb|)
  // (Airy summation; absorption between them only lowers it, and incoherent addition is an
  // average over the phase, so it is below the maximum too).
  const double n0 = proto::AmbientIndex(m);
  const double s = n0 * std::sin(theta_deg * M_PI / 180);
  std::array<double, 2> sum = {0, 0};
  double na = n0;
  for (int i = 0; i <= m.layers_size(); ++i) {
    const double nb = i < m.layers_size() ? m.layers(i).index() : proto::BackingIndex(m);
    const std::array<double, 2> r = InterfaceReflection(na, nb, s);
    for (int p = 0; p < 2; ++p) {
      if (r[p] >= 1 - 1e-12) return 1.0;  // total internal reflection somewhere: no bound
      sum[p] += std::atanh(r[p]);
    }
    na = nb;
  }
  const double rs = std::tanh(sum[0]), rp = std::tanh(sum[1]);
  return 0.5 * (rs * rs + rp * rp);
}

absl::Status CheckCaptureTree(const proto::Material& material, const proto::SamplingPlan& plan,
                              uint32_t task_index, const proto::CaptureTree& tree) {
  if (absl::Status s = CheckCaptureTree(plan, task_index, tree); !s.ok()) return s;
  auto bad = [](const std::string& field, const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
  };
  const proto::Backing::Kind backing = material.backing().kind();
  const bool opaque = backing == proto::Backing::BLACK || backing == proto::Backing::LAMBERTIAN;
  const char* backing_name = proto::Backing::Kind_Name(backing).c_str();
  // Where each record's cell lies in the surface frame: Tr/Tt undone on its vertices.
  const CaptureFrame specular = CaptureFrameFor(material, tree.incident());
  for (int j = 0; j < tree.records_size(); ++j) {
    const proto::CellRecord& r = tree.records(j);
    const std::string f = absl::StrCat("records[", j, "]");
    if (opaque && r.transmitted()) {
      for (int b = 0; b < r.ratio_size(); ++b) {
        if (r.ratio(b) > 0) {
          return bad(f, absl::StrCat("transmitted light (ratio[", b, "] ", r.ratio(b),
                                     ") through an opaque ", backing_name, " backing"));
        }
      }
    }
    const CaptureFrame frame = r.frame() == proto::CELL_FRAME_SPECULAR ? specular : SurfaceFrame();
    const Rotation t = frame.ExitTransform(r.transmitted());
    const Triangle c = CellTriangle(r.key());
    int wrong_side = 0;
    for (const Vec3& v : {c.a, c.b, c.c}) {
      const double z = t.ApplyInverse(v).z;
      wrong_side += r.transmitted() ? z > 1e-9 : z < -1e-9;
    }
    if (wrong_side == 3) {
      return bad(f + ".key",
                 absl::StrCat(r.transmitted() ? "a transmitted record in a cell wholly above"
                                              : "a reflected record in a cell wholly below",
                              " the surface"));
    }
  }
  const double bound = FlatStackReflectanceBound(material, tree.incident().theta_deg());
  for (int b = 0; b < tree.energy().reflected_size(); ++b) {
    if (opaque && tree.energy().transmitted(b) > kLedgerTolerance) {
      return bad(absl::StrCat("energy.transmitted[", b, "]"),
                 absl::StrCat(tree.energy().transmitted(b), " through an opaque ", backing_name,
                              " backing"));
    }
    if (tree.energy().reflected(b) > bound + kLedgerTolerance) {
      return bad(absl::StrCat("energy.reflected[", b, "]"),
                 absl::StrCat(tree.energy().reflected(b),
                              " is more than this stack of flat layers ", "can reflect at theta ",
                              tree.incident().theta_deg(), " (at most ", bound, ")"));
    }
  }
  return absl::OkStatus();
}

}  // namespace gonio::storage
