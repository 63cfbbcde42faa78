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
