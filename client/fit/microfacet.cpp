#include "gonio/fit/microfacet.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"

namespace gonio::fit {

absl::StatusOr<Distribution> ParseDistribution(const std::string& name) {
  const std::string lower = absl::AsciiStrToLower(name);
  if (lower == "beckmann") return Distribution::kBeckmann;
  if (lower == "ggx") return Distribution::kGgx;
  return absl::InvalidArgumentError(
      absl::StrCat("--model: unknown model '", name, "' (known: beckmann, ggx)"));
}

std::string DistributionName(Distribution d) {
  return d == Distribution::kBeckmann ? "beckmann" : "ggx";
}

double SpecularAlbedo(Distribution d, const Vec3& i, double alpha, double eta, int n_theta,
                      int n_phi) {
  if (i.z <= 0) return 0.0;
  double sum = 0;
  for (int a = 0; a < n_theta; ++a) {
    const double u1 = (a + 0.5) / n_theta;
    // tan^2 theta_h from the inversion of D's cumulative distribution in theta_h.
    const double tan2 = d == Distribution::kBeckmann ? -alpha * alpha * std::log1p(-u1)
                                                     : alpha * alpha * u1 / (1.0 - u1);
    const double cos_h = 1.0 / std::sqrt(1.0 + tan2);
    const double sin_h = std::sqrt(std::max(0.0, 1.0 - cos_h * cos_h));
    for (int b = 0; b < n_phi; ++b) {
      const double phi = 2.0 * kPi * (b + 0.5) / n_phi;
      const Vec3 h(sin_h * std::cos(phi), sin_h * std::sin(phi), cos_h);
      const double ih = Dot(i, h);
      if (ih <= 0) continue;
      const Vec3 o = h * (2.0 * ih) - i;
      if (o.z <= 0) continue;
      sum += DielectricFresnel(ih, eta) * SmithG1(d, i, h, alpha) * SmithG1(d, o, h, alpha) * ih /
             (i.z * cos_h);
    }
  }
  return sum / (double(n_theta) * n_phi);
}

}  // namespace gonio::fit
