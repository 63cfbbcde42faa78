#include "gonio/render/image.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "colour.h"

namespace gonio::render {
namespace {

std::string Extension(const std::string& path) {
  const size_t dot = path.rfind('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return "";
  return absl::AsciiStrToLower(path.substr(dot + 1));
}

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

absl::Status WritePng(const std::string& path, const RgbImage& img, double gain) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) return absl::InternalError(absl::StrCat(path, ": cannot open for writing"));
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    return absl::InternalError("libpng: out of memory");
  }
  std::vector<uint8_t> row(size_t(img.width) * 3);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return absl::InternalError(absl::StrCat(path, ": libpng failed to write"));
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, img.width, img.height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y) {
    for (int i = 0; i < img.width * 3; ++i) {
      const double v = client::SrgbEncode(gain * img.rgb[size_t(y) * img.width * 3 + i]);
      row[i] = uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
    }
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fflush(f.get()) != 0) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

absl::Status WritePfm(const std::string& path, const RgbImage& img, double gain) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) return absl::InternalError(absl::StrCat(path, ": cannot open for writing"));
  // PFM: "PF", size, a negative scale for little-endian, then rows bottom to top.
  std::fprintf(f.get(), "PF\n%d %d\n-1.0\n", img.width, img.height);
  std::vector<float> row(size_t(img.width) * 3);
  for (int y = img.height - 1; y >= 0; --y) {
    for (size_t i = 0; i < row.size(); ++i) {
      row[i] = float(gain * img.rgb[size_t(y) * img.width * 3 + i]);
    }
    if (std::fwrite(row.data(), sizeof(float), row.size(), f.get()) != row.size()) {
      return absl::InternalError(absl::StrCat(path, ": write failed"));
    }
  }
  if (std::fflush(f.get()) != 0) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

absl::Status WriteExr(const std::string& path, const RgbImage& img, double gain) {
  // Three FLOAT channels, linear sRGB primaries (OpenEXR's default chromaticities are BT.709's).
  std::vector<float> planes[3];
  for (int c = 0; c < 3; ++c) {
    planes[c].resize(size_t(img.width) * img.height);
    for (size_t p = 0; p < planes[c].size(); ++p) planes[c][p] = float(gain * img.rgb[3 * p + c]);
  }
  try {
    Imf::Header header(img.width, img.height);
    const char* names[3] = {"R", "G", "B"};
    Imf::FrameBuffer fb;
    for (int c = 0; c < 3; ++c) {
      header.channels().insert(names[c], Imf::Channel(Imf::FLOAT));
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(planes[c].data()),
                                     sizeof(float), sizeof(float) * img.width));
    }
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(img.height);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(path, ": OpenEXR: ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteStokesExr(const std::string& path, int width, int height,
                            const std::vector<float>& stokes, double exposure) {
  if (width <= 0 || height <= 0 || stokes.size() != size_t(width) * height * 12) {
    return absl::InvalidArgumentError("stokes image: empty or inconsistent size");
  }
  if (Extension(path) != "exr") {
    return absl::InvalidArgumentError(
        absl::StrCat("-o: '", path, "' must end in .exr for the Stokes images (layers S0..S3)"));
  }
  const float gain = float(std::exp2(exposure));
  const size_t pixels = size_t(width) * height;
  // Planes: S0.R .. S3.B (12), then R, G, B as S0.
  std::vector<std::vector<float>> planes(15, std::vector<float>(pixels));
  std::vector<std::string> names;
  const char* rgb[3] = {"R", "G", "B"};
  for (int i = 0; i < 4; ++i) {
    for (int c = 0; c < 3; ++c) {
      names.push_back(absl::StrCat("S", i, ".", rgb[c]));
      for (size_t p = 0; p < pixels; ++p) planes[3 * i + c][p] = gain * stokes[12 * p + 3 * i + c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    names.push_back(rgb[c]);
    planes[12 + c] = planes[c];
  }
  try {
    Imf::Header header(width, height);
    Imf::FrameBuffer fb;
    for (size_t k = 0; k < planes.size(); ++k) {
      header.channels().insert(names[k], Imf::Channel(Imf::FLOAT));
      fb.insert(names[k], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(planes[k].data()),
                                     sizeof(float), sizeof(float) * width));
    }
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(height);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(path, ": OpenEXR: ", e.what()));
  }
  return absl::OkStatus();
}

bool IsImagePath(const std::string& path) {
  const std::string e = Extension(path);
  return e == "png" || e == "exr" || e == "pfm";
}

absl::Status WriteImage(const std::string& path, const RgbImage& image, double exposure) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != size_t(image.width) * image.height * 3) {
    return absl::InvalidArgumentError("image: empty or inconsistent size");
  }
  const double gain = std::exp2(exposure);
  const std::string e = Extension(path);
  if (e == "png") return WritePng(path, image, gain);
  if (e == "exr") return WriteExr(path, image, gain);
  if (e == "pfm") return WritePfm(path, image, gain);
  return absl::InvalidArgumentError(
      absl::StrCat("-o: '", path, "' must end in .png, .exr or .pfm"));
}

absl::StatusOr<Png8> ReadPng(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a PNG (", image.message, ")"));
  }
  image.format = PNG_FORMAT_RGB;
  Png8 out;
  out.width = int(image.width), out.height = int(image.height);
  out.rgb.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgb.data(), 0, nullptr)) {
    png_image_free(&image);
    return absl::DataLossError(absl::StrCat(path, ": cannot decode (", image.message, ")"));
  }
  return out;
}

absl::StatusOr<RgbImage> ReadPfm(const std::string& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  char magic[3] = {0, 0, 0};
  int w = 0, h = 0;
  double scale = 0;
  if (std::fscanf(f.get(), "%2s %d %d %lf", magic, &w, &h, &scale) != 4 ||
      std::strcmp(magic, "PF") != 0 || w <= 0 || h <= 0 || scale >= 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a little-endian colour PFM"));
  }
  std::fgetc(f.get());  // the single whitespace after the scale
  RgbImage img;
  img.width = w, img.height = h;
  img.rgb.resize(size_t(w) * h * 3);
  for (int y = h - 1; y >= 0; --y) {
    if (std::fread(&img.rgb[size_t(y) * w * 3], sizeof(float), size_t(w) * 3, f.get()) !=
        size_t(w) * 3) {
      return absl::DataLossError(absl::StrCat(path, ": truncated"));
    }
  }
  return img;
}

}  // namespace gonio::render
