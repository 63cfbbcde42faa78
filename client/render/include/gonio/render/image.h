// Image files of a rendering: PNG (8-bit, sRGB-encoded), OpenEXR and PFM (32-bit float, linear
// sRGB), chosen by the file's extension. `exposure` (stops) scales the linear values by
// 2^exposure first.
#ifndef GONIO_RENDER_IMAGE_H_
#define GONIO_RENDER_IMAGE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace gonio::render {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  // linear, rows top to bottom
};

// INVALID_ARGUMENT for an extension other than .png, .exr or .pfm (case-insensitive);
// UNAVAILABLE-free: I/O failures are INTERNAL naming the path.
absl::Status WriteImage(const std::string& path, const RgbImage& image, double exposure = 0);
// Whether WriteImage takes this path's extension.
bool IsImagePath(const std::string& path);

// The four Stokes images of a polarized render (issue 32; RenderOptions::stokes) as one OpenEXR
// file of 32-bit float channels, linear sRGB: layers S0, S1, S2, S3 (channels S0.R, S0.G, S0.B,
// S1.R, ..., S3.B, OpenEXR's layer.channel naming, as Mitsuba 3 names its Stokes layers) and
// R, G, B equal to S0, what a viewer shows. `stokes` holds 12 floats per pixel (S0 RGB, S1 RGB,
// S2 RGB, S3 RGB; rows top to bottom); all four are scaled by 2^exposure. INVALID_ARGUMENT for a
// path not ending in .exr or an inconsistent size; INTERNAL naming the path on I/O failure.
absl::Status WriteStokesExr(const std::string& path, int width, int height,
                            const std::vector<float>& stokes, double exposure = 0);

// Reading back, for tests and the gallery's checks: an 8-bit PNG (as 0-255 values, RGB), a PFM
// (linear floats, rows top to bottom).
struct Png8 {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};
absl::StatusOr<Png8> ReadPng(const std::string& path);
absl::StatusOr<RgbImage> ReadPfm(const std::string& path);

}  // namespace gonio::render

#endif  // GONIO_RENDER_IMAGE_H_
