#include "gonio/render/scene.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace gonio::render {

absl::Status Scene::Validate() const {
  if (bins.empty()) return absl::InvalidArgumentError("scene: no wavelength bins");
  const int n = int(bins.size());
  for (size_t i = 0; i < materials.size(); ++i) {
    if (!materials[i]) return absl::InvalidArgumentError(absl::StrCat("material ", i, ": null"));
    if (materials[i]->bins() != n) {
      return absl::InvalidArgumentError(absl::StrCat(
          "material ", i, " has ", materials[i]->bins(), " wavelength bins, the scene ", n,
          ": every database of a scene must use the same bins"));
    }
  }
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].material < 0 || objects[i].material >= int(materials.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat("object ", i, ": no material ", objects[i].material));
    }
  }
  for (size_t i = 0; i < lights.size(); ++i) {
    if (int(lights[i].radiance.size()) != n) {
      return absl::InvalidArgumentError(absl::StrCat("light ", i, ": radiance has ",
                                                     lights[i].radiance.size(), " bins, not ", n));
    }
  }
  if (Length(camera.target - camera.eye) == 0 || !(camera.fov_deg > 0 && camera.fov_deg < 180)) {
    return absl::InvalidArgumentError("camera: eye equals target or fov outside (0, 180)");
  }
  return absl::OkStatus();
}

namespace {
// A smooth dye spectrum: a Gaussian band over a small floor.
double Band(double nm, double centre, double width) {
  const double x = (nm - centre) / width;
  return 0.04 + 0.96 * std::exp(-0.5 * x * x);
}
}  // namespace

void EnvironmentRadiance(const Environment& env, const std::vector<proto::WavelengthBin>& bins,
                         const Vec3& d, double* out) {
  const size_t n = bins.size();
  switch (env.kind) {
    case Environment::Kind::kNone:
      std::fill(out, out + n, 0.0);
      return;
    case Environment::Kind::kUniform:
      std::fill(out, out + n, env.scale);
      return;
    case Environment::Kind::kSky: {
      // Above the horizon: white at the horizon turning to a Rayleigh-like blue (lambda^-4,
      // normalised at 560 nm) at the zenith; below, a dim grey ground. Relative to D65.
      const double z = d.z;
      for (size_t b = 0; b < n; ++b) {
        const double blue = 0.55 * std::pow(560.0 / bins[b].center_nm, 4.0);
        double v;
        if (z >= 0) {
          const double t = std::sqrt(z);
          v = (1 - t) * 1.0 + t * blue;
        } else {
          const double t = std::min(1.0, -z * 8);
          v = (1 - t) * 1.0 + t * 0.12;
        }
        out[b] = env.scale * v;
      }
      return;
    }
    case Environment::Kind::kStudio: {
      // A photographer's studio, spectrally neutral so that it adds no colour of its own: a
      // large soft light overhead (1 at the zenith, falling as cos^2 to 0.12 at the horizon)
      // over a dark grey surround (0.12) and ground (0.06). A lustrous surface shows the
      // overhead light as a broad sheen and its body colour against the dark sides.
      const double z = d.z;
      const double v = z >= 0 ? 0.12 + 0.88 * z * z : 0.06;
      std::fill(out, out + n, env.scale * v);
      return;
    }
    case Environment::Kind::kPattern: {
      // A checkerboard of 15-degree cells in (theta, phi): white cells between coloured ones
      // (red, green, blue dyes), with a dark band every fourth row, so what a lens does to the
      // scene behind it is easy to see. Bright in front of the camera (+y), dim behind it (a
      // lit scene seen from a darker room), so a lens shows what is behind it more than what
      // it reflects.
      const double theta = std::acos(std::clamp(d.z, -1.0, 1.0));
      double phi = std::atan2(d.y, d.x);
      if (phi < 0) phi += 2 * kPi;
      const int i = int(Degrees(theta) / 15), j = int(Degrees(phi) / 15);
      const int colour = ((i + j) & 1) ? 3 : (i * 7 + j * 3) % 3;
      const double front = std::clamp(0.5 + 2 * d.y, 0.0, 1.0);
      const double dark = ((i % 4 == 3) ? 0.15 : 1.0) * (0.15 + 0.85 * front);
      for (size_t b = 0; b < n; ++b) {
        const double nm = bins[b].center_nm;
        double v = 0.9;
        if (colour == 0) v = Band(nm, 620, 45);
        if (colour == 1) v = Band(nm, 530, 35);
        if (colour == 2) v = Band(nm, 455, 30);
        out[b] = env.scale * v * dark;
      }
      return;
    }
  }
}

std::vector<proto::WavelengthBin> BinsOf(const storage::BrdfQuery& query) {
  proto::SamplingPlan plan;
  plan.set_wavelengths(uint32_t(query.bins()));
  plan.set_min_nm(query.sphere().min_nm());
  plan.set_max_nm(query.sphere().max_nm());
  return proto::WavelengthBins(plan);
}

}  // namespace gonio::render
