// The polarized tensor file (.pbsdf) of Mitsuba 3's `measured_polarized` plugin (the pBRDFs of
// Baek et al. 2020, "Image-based acquisition and modeling of polarimetric reflectance"), as that
// plugin (src/bsdfs/measured_polarized.cpp) reads it:
//   - fields theta_h, theta_d, phi_d (Float32, shape (1, N), radians), wvls (UInt16, shape (5),
//     nm: the plugin reads exactly five) and M (Float32, [phi_d][theta_d][theta_h][wvls][4][4],
//     M[..][i][j] the row-i column-j element), interpolated multilinearly over the four
//     parameters (Marginal2D, clamped at the ends) and read at the 4 x 4 "image"'s pixels;
//   - M is the Mueller pBRDF itself (1/sr): the plugin multiplies by cos(theta) of the light's
//     direction itself; a configuration below the horizon is NaN (the plugin zeroes those);
//   - its Rusinkiewicz angles of (l, v), l the direction to the light (our `in`) and v the
//     viewer's (our `out`): h = normalize(l + v), b = normalize(n x h), t = normalize(b x h),
//     theta_h = acos(n . h), theta_d = acos(h . l), phi_d = atan2(b . l', t . l') with l' the
//     part of l normal to h (so phi_d is in (-pi, pi], and the file covers all of it);
//   - its Stokes frames lie in the plane of reflection (holding l and v), not the plane of
//     incidence: for the incident light (travelling along -l), x = y x (-l) with
//     y = normalize(t_i x (-l)), t_i = normalize((l - v) x (-l)); for the exiting light
//     (along v), x = y x v with y = normalize(t_o x v), t_o = normalize((v - l) x v).
// Light from beyond the sampled incident thetas takes the nearest sampled theta's value.
// Every value comes from storage::BrdfQuery::EvaluateMueller in those frames (the query's own
// Stokes rotations, storage/mueller.h), i.e. `gonio eval --mueller` turned into them.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "export.h"
#include "export_util.h"

namespace gonio::exports {
namespace {

using internal::F32Field;
using internal::kUInt16;
using internal::TensorField;
using internal::TensorFile;

// The incident and exiting directions of grid point (theta_h, theta_d, phi_d), h in the x-z
// plane (the material is isotropic), and the direction (l - v) / |l - v| takes at theta_d -> 0.
void FromRusinkiewicz(double theta_h, double theta_d, double phi_d, Vec3* l, Vec3* v, Vec3* d) {
  const Vec3 h{std::sin(theta_h), 0, std::cos(theta_h)};
  const Vec3 b{0, 1, 0};                                     // normalize(n x h), theta_h > 0
  const Vec3 t{std::cos(theta_h), 0, -std::sin(theta_h)};    // normalize(b x h)
  const Vec3 p = t * std::cos(phi_d) + b * std::sin(phi_d);  // l' / |l'|
  *l = h * std::cos(theta_d) + p * std::sin(theta_d);
  *v = h * (2 * Dot(*l, h)) - *l;
  *d = p;
}

// The plugin's x axis of the Stokes frame of light travelling along k, `a` the direction whose
// cross product with k gives its t (l - v for the incident light, v - l for the exiting).
Vec3 PluginFrameX(const Vec3& k, const Vec3& a) {
  const Vec3 t = Normalize(Cross(a, k));
  const Vec3 y = Normalize(Cross(t, k));
  return Cross(y, k);
}

}  // namespace

std::vector<double> PbsdfWavelengths(const storage::BrdfQuery& query) {
  const std::vector<double>& nm = query.wavelength_nm();
  const double lo = nm.front(), hi = nm.back();
  std::vector<double> w(5);
  for (int k = 0; k < 5; ++k) {
    // Five distinct integers (the field is UInt16) spanning the bins' centres.
    w[k] = hi - lo >= 8 ? std::round(lo + k * (hi - lo) / 4) : std::round(lo) + (k - 2);
  }
  return w;
}

absl::Status WritePbsdf(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                        const Options& options, const std::string& path) {
  (void)db;
  const int nh = std::max(2, options.pbsdf_theta_h), nd = std::max(2, options.pbsdf_theta_d),
            np = std::max(2, options.pbsdf_phi_d);
  const int bins = query.bins();
  std::vector<double> theta_h(nh), theta_d(nd), phi_d(np);
  // theta_h denser near the normal (the specular peak), as MERL's table: (k / (n - 1))^2 90 deg.
  for (int k = 0; k < nh; ++k) theta_h[k] = std::pow(double(k) / (nh - 1), 2) * kPi / 2;
  for (int k = 0; k < nd; ++k) theta_d[k] = double(k) / (nd - 1) * kPi / 2;
  for (int k = 0; k < np; ++k) phi_d[k] = -kPi + 2 * kPi * k / (np - 1);
  // Each of the five wavelengths as linear weights of the two bracketing bins' centres.
  const std::vector<double> wvls = PbsdfWavelengths(query);
  const std::vector<double>& nm = query.wavelength_nm();
  int w_lo[5];
  double w_a[5];
  for (int k = 0; k < 5; ++k) {
    int b = 0;
    while (b + 2 < bins && wvls[k] > nm[b + 1]) ++b;
    w_lo[k] = b;
    w_a[k] = bins == 1 ? 0.0 : std::clamp((wvls[k] - nm[b]) / (nm[b + 1] - nm[b]), 0.0, 1.0);
  }
  const size_t per_point = 5 * 16;
  std::vector<float> m(size_t(np) * nd * nh * per_point, NAN);
  std::vector<absl::Status> errors(size_t(np) * nd);
  internal::ParallelFor(np * nd, [&](int row) {
    const int ip = row / nd, id = row % nd;
    std::vector<double> mu(16 * size_t(bins));
    for (int ih = 0; ih < nh; ++ih) {
      Vec3 l, v, d;
      FromRusinkiewicz(theta_h[ih], theta_d[id], phi_d[ip], &l, &v, &d);
      if (l.z <= 0 || v.z <= 0) continue;  // below the horizon: NaN, as the plugin reads it
      // Light beyond the sampled thetas takes the nearest sampled theta's matrix (the same
      // azimuth), as the RGL export continues backscatter from the largest.
      const double tl = Degrees(std::acos(std::clamp(l.z, -1.0, 1.0)));
      if (tl > query.max_theta_deg() + 1e-9 || tl < query.min_theta_deg() - 1e-9) {
        const double phi = Degrees(std::atan2(l.y, l.x));
        l = DirectionFromAngles(std::clamp(tl, query.min_theta_deg(), query.max_theta_deg()), phi);
      }
      Vec3 lv = l - v;
      if (Length(lv) < 1e-9) lv = d;  // theta_d = 0: the frames' limit along phi_d
      const Vec3 x_in = PluginFrameX(l * -1.0, lv), x_out = PluginFrameX(v, lv * -1.0);
      absl::Status s = query.EvaluateMueller(l, v, x_in, x_out, mu.data());
      if (!s.ok()) {
        errors[row] = s;
        return;
      }
      float* out = &m[((size_t(ip) * nd + id) * nh + ih) * per_point];
      for (int k = 0; k < 5; ++k) {
        const int b0 = w_lo[k], b1 = std::min(bins - 1, b0 + 1);
        for (int e = 0; e < 16; ++e) {
          out[16 * k + e] =
              float((1 - w_a[k]) * mu[16 * b0 + e] + w_a[k] * mu[16 * size_t(b1) + e]);
        }
      }
    }
  });
  for (const absl::Status& s : errors) {
    if (!s.ok()) return s;
  }
  auto to_f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  std::vector<TensorField> fields;
  fields.push_back(F32Field("theta_h", {1, uint64_t(nh)}, to_f32(theta_h)));
  fields.push_back(F32Field("theta_d", {1, uint64_t(nd)}, to_f32(theta_d)));
  fields.push_back(F32Field("phi_d", {1, uint64_t(np)}, to_f32(phi_d)));
  {
    TensorField f{"wvls", kUInt16, {5}, {}};
    for (double w : wvls) {
      const uint16_t u = uint16_t(std::clamp(w, 0.0, 65535.0));
      f.bytes.append(reinterpret_cast<const char*>(&u), 2);
    }
    fields.push_back(std::move(f));
  }
  fields.push_back(F32Field("M", {uint64_t(np), uint64_t(nd), uint64_t(nh), 5, 4, 4}, m));
  return internal::WriteFileBytes(path, TensorFile(fields));
}

}  // namespace gonio::exports
