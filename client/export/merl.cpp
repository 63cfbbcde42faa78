// The MERL binary writer (Matusik, Pfister, Brand and McMillan, "A data-driven reflectance
// model", SIGGRAPH 2003; layout in shared/formats.md): three int32 dimensions 90, 90, 180, then
// the R, G and B planes of 90 * 90 * 180 float64 each, indexed
//   phi_d_idx + 180 * theta_d_idx + 180 * 90 * theta_h_idx
// in Rusinkiewicz's half/difference angles, theta_h non-linearly (theta_h_idx = sqrt(theta_h /
// (pi/2)) * 90), and each channel stored divided by its scale (R 1/1500, G 1.15/1500, B
// 1.66/1500). The BRDF spectrum from storage::BrdfQuery::Evaluate goes to CIE 1931 XYZ under D65
// and on to linear sRGB (client/colour), so a flat spectrum v is stored as (v, v, v).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "export.h"
#include "export_util.h"

namespace gonio::exports {
namespace {

constexpr int kThetaH = 90, kThetaD = 90, kPhiD = 180;
constexpr double kScale[3] = {1.0 / 1500, 1.15 / 1500, 1.66 / 1500};

// Rotation of v by angle a about y (taking +z to (sin a, 0, cos a)).
Vec3 RotY(const Vec3& v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}

}  // namespace

absl::Status WriteMerl(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                       const std::string& path) {
  absl::StatusOr<std::vector<client::Xyz>> weights = internal::XyzWeights(db.sphere);
  if (!weights.ok()) return weights.status();
  const int bins = query.bins();
  const size_t plane = size_t(kThetaH) * kThetaD * kPhiD;
  std::vector<double> table(3 * plane, 0.0);
  internal::ParallelFor(kThetaH * kThetaD, [&](int k) {
    const int ih = k / kThetaD, id = k % kThetaD;
    // Each entry stands for its index cell [idx, idx + 1): sampled at the cell's centre.
    const double uh = (ih + 0.5) / kThetaH;
    const double theta_h = uh * uh * (kPi / 2);
    const double theta_d = (id + 0.5) / kThetaD * (kPi / 2);
    const Vec3 h{std::sin(theta_h), 0, std::cos(theta_h)};  // phi_h = 0: isotropic
    std::vector<double> f(bins);
    for (int ip = 0; ip < kPhiD; ++ip) {
      const double phi_d = (ip + 0.5) / kPhiD * kPi;
      const Vec3 d{std::sin(theta_d) * std::cos(phi_d), std::sin(theta_d) * std::sin(phi_d),
                   std::cos(theta_d)};
      // The difference vector is wi in the half vector's frame: undo the rotations.
      const Vec3 wi = RotY(d, theta_h);
      const Vec3 wo = h * (2 * Dot(wi, h)) - wi;
      if (wi.z <= 1e-9 || wo.z <= 1e-9) continue;  // below the horizon: 0
      // Reciprocity: let the direction inside the sampled range be the incident one; past it,
      // the nearest sampled theta (BrdfQuery::ClampIncident).
      Vec3 in = wi, out = wo;
      if (!query.CheckIncident(in).ok() && query.CheckIncident(wo).ok()) std::swap(in, out);
      in = query.ClampIncident(in);
      if (!query.Evaluate(in, out, f.data()).ok()) continue;
      const client::Rgb rgb = client::XyzToLinearSrgb(internal::ToXyz(*weights, f.data()));
      const size_t idx = size_t(ip) + size_t(kPhiD) * id + size_t(kPhiD) * kThetaD * ih;
      // A saturated colour lies outside linear sRGB (a blue paint's red is negative there), and
      // MERL readers take a negative entry as "no data": clipped to 0.
      table[idx] = std::max(0.0, rgb.r) / kScale[0];
      table[plane + idx] = std::max(0.0, rgb.g) / kScale[1];
      table[2 * plane + idx] = std::max(0.0, rgb.b) / kScale[2];
    }
  });
  std::string bytes;
  for (int32_t dim : {kThetaH, kThetaD, kPhiD}) {
    char b[4];
    std::memcpy(b, &dim, 4);
    bytes.append(b, 4);
  }
  bytes.append(reinterpret_cast<const char*>(table.data()), table.size() * sizeof(double));
  return internal::WriteFileBytes(path, bytes);
}

}  // namespace gonio::exports
