// Shared by the writers: colour weights of the database's bins, its sampled incident angles,
// the hemisphere sums of a spectrum, and a parallel loop.
#ifndef GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_
#define GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "colour.h"
#include "gonio/capture.pb.h"

namespace gonio::exports::internal {

// Per-bin weights giving CIE 1931 XYZ (white Y = 1) of a spectrum in the sphere's bins (equal
// bins over [min_nm, max_nm], DESIGN.md), through client::XyzWeightsD65. A spectrum of the same
// value v in every bin gives XYZ = v (D65 white), so a BRDF's Y is in 1/sr.
absl::StatusOr<std::vector<client::Xyz>> XyzWeights(const proto::BrdfSphere& sphere);
client::Xyz ToXyz(const std::vector<client::Xyz>& w, const double* spectrum);

// XyzWeights with each channel normalised to its own white over the bins (sum_b w[b].x = sum_b
// w[b].y = sum_b w[b].z = 1), i.e. X, Y, Z each the D65-weighted average of the spectrum through
// its own colour-matching function: a flat spectrum v gives X = Y = Z = v. This is what a reader
// that takes X = Y = Z as neutral expects (Radiance's BSDF library turns a Klems file's CIE-X,
// Visible, CIE-Z into chromaticity x = X / (X + Y + Z), neutral at 1/3, 1/3; WINDOW6 averages
// each channel over source x detector). Plain XyzWeights keeps the D65 white (0.95, 1, 1.09).
absl::StatusOr<std::vector<client::Xyz>> WhiteNormalisedXyzWeights(const proto::BrdfSphere& sphere);

// Per-bin weights giving linear sRGB (IEC 61966-2-1) of a spectrum under D65 as Mitsuba 3's RGB
// variants read reflectance: XyzWeights through client::XyzToLinearSrgb, then each channel
// normalised so the bins' own white (a flat 1) is (1, 1, 1) exactly -- the standard's 4-digit
// matrix and the bins' truncation of the colour-matching functions would leave it ~1e-4 off, and
// a neutral sample must stay neutral. (r, g, b) = sum_b w[b] * spectrum[b].
absl::StatusOr<std::vector<client::Rgb>> LinearSrgbWeights(const proto::BrdfSphere& sphere);
client::Rgb ToRgb(const std::vector<client::Rgb>& w, const double* spectrum);

// Per-bin weights (summing to 1) of the D65-weighted mean over the bins: w[b] = int_bin S /
// int_bins S, S the CIE D65 spectral power distribution (exact for the piecewise-linear table).
// The Klems export's broadband "Solar" value (see klems.cpp for why D65).
absl::StatusOr<std::vector<double>> D65MeanWeights(const proto::BrdfSphere& sphere);

// The distinct sampled incident thetas (sorted) and phis (as stored), in degrees.
std::vector<double> SampledThetas(const proto::BrdfSphere& sphere);
std::vector<double> SampledPhis(const proto::BrdfSphere& sphere);

// fn(i) for i in [0, n), spread over TBB's threads (fn must be thread-safe).
void ParallelFor(int n, const std::function<void(int)>& fn);

// Mitsuba's tensor_file (the RGL .bsdf and the polarized .pbsdf container): "tensor_file\0",
// version 1.0, u32 field count, then per field u16 name length, name, u16 ndim, u8 type
// (Struct::Type: UInt8 = 1, UInt16 = 3, Float32 = 10), u64 offset of its data from the start of
// the file, ndim x u64 shape; the data little-endian, C order, 8-aligned.
struct TensorField {
  std::string name;
  uint8_t dtype;
  std::vector<uint64_t> shape;
  std::string bytes;
};
constexpr uint8_t kUInt8 = 1, kUInt16 = 3, kFloat32 = 10;
TensorField F32Field(std::string name, std::vector<uint64_t> shape, const std::vector<float>& v);
// The whole file's bytes.
std::string TensorFile(const std::vector<TensorField>& fields);

// Writes `bytes` to `path` (replacing it): INTERNAL naming the path on failure.
absl::Status WriteFileBytes(const std::string& path, const std::string& bytes);

}  // namespace gonio::exports::internal

#endif  // GONIO_CLIENT_EXPORT_EXPORT_UTIL_H_
