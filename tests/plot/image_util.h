// Reading back what `gonio plot` wrote, for tests: a PNG decoded by libpng's simplified API into
// 8-bit RGB, and a few pixel predicates.
#ifndef GONIO_TESTS_PLOT_IMAGE_UTIL_H_
#define GONIO_TESTS_PLOT_IMAGE_UTIL_H_

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

namespace gonio::testing {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // row-major, 3 bytes a pixel
  std::string error;         // set when decoding failed
  bool ok() const { return error.empty(); }
  const uint8_t* At(int x, int y) const { return &rgb[(size_t(y) * width + x) * 3]; }
  // Distance of a pixel from white in its most different channel (0: background).
  int Ink(int x, int y) const {
    if (x < 0 || y < 0 || x >= width || y >= height) return 0;
    const uint8_t* p = At(x, y);
    return 255 - std::min({p[0], p[1], p[2]});
  }
  // The largest Ink within `r` pixels of (x, y).
  int InkNear(double x, double y, int r) const {
    int best = 0;
    const int cx = int(std::lround(x)), cy = int(std::lround(y));
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) best = std::max(best, Ink(cx + dx, cy + dy));
    }
    return best;
  }
};

inline RgbImage ReadPng(const std::string& path) {
  RgbImage out;
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    out.error = std::string("libpng: ") + image.message;
    return out;
  }
  image.format = PNG_FORMAT_RGB;
  out.width = int(image.width);
  out.height = int(image.height);
  out.rgb.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr)) {
    out.error = std::string("libpng: ") + image.message;
  }
  png_image_free(&image);
  return out;
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_PLOT_IMAGE_UTIL_H_
