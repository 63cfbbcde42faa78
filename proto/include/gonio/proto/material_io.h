// Material files: protobuf text format, parsed by protobuf itself, and checked field by field.
#ifndef GONIO_PROTO_MATERIAL_IO_H_
#define GONIO_PROTO_MATERIAL_IO_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/material.pb.h"

namespace gonio::proto {

// Parses a text-format Material. On a syntax error the status message reads
// "SOURCE:LINE:COLUMN: what", SOURCE being `source_name` (a file name or a preset name).
// The result is also validated (ValidateMaterial), prefixed with SOURCE.
absl::StatusOr<Material> ParseMaterialText(std::string_view text, std::string_view source_name);

// Reads and parses a file; NOT_FOUND names the path when it cannot be read.
absl::StatusOr<Material> LoadMaterialFile(const std::string& path);

// Text format of a material, as stored in the BRDF database.
std::string MaterialToText(const Material& material);

// Limits that protect the coordinator.
inline constexpr int kMaxLayers = 64;
// Names and descriptions are shown in every listing (issue 27: 1 MB names broke List).
inline constexpr size_t kMaxNameBytes = 256;          // Material.name, Layer.name
inline constexpr size_t kMaxDescriptionBytes = 4096;  // Material.description
inline constexpr int kMaxSpectrumSamples = 4096;
// Spheres or platelets per layer and tile (their periodic images make up to 4x as many).
inline constexpr int64_t kMaxInclusionsPerTile = 500'000;
// The thinnest layer the tracer takes (its gap between a layer's two boundaries).
inline constexpr double kMinLayerThicknessUm = 0.01;

// Limits a coordinator may tighten (never loosen past the constants above).
struct MaterialLimits {
  int max_layers = kMaxLayers;
  int64_t max_inclusions_per_tile = kMaxInclusionsPerTile;
};

// Checks every field. INVALID_ARGUMENT whose message starts with the field's path, e.g.
// "layers[1].thickness_um: must be positive, got -1".
absl::Status ValidateMaterial(const Material& material, const MaterialLimits& limits = {});

// The checks of the materials' RefractiveIndex fields that need the job's spectrum (after
// WithDefaults, [plan.min_nm, plan.max_nm]): tables cover it, Sellmeier poles lie outside it
// (proto/optical_constants.h). The coordinator runs it at submit beside ValidateMaterial.
absl::Status ValidateMaterialOver(const Material& material, double min_nm, double max_nm);

// True for a stack of flat layers without inclusions over a black or transparent backing, in a
// tiled sample: isotropic and translation invariant, so the tracer never turns it.
bool IsFlatLayerStack(const Material& material);

// Physical thickness of a layer in micrometres (optical_thickness_nm / (1000 n) when given so).
double LayerThicknessUm(const Layer& layer);

// Defaults of the optional fields.
inline constexpr double kDefaultTileWidthUm = 2000.0;
double TileWidthUm(const Material& m);

// Real indices of the slots that have one: the RefractiveIndex override's n when set (at
// kReferenceWavelengthNm if it varies; a library name is looked up), else the legacy `index`
// field (ambient and backing: default 1). Where an index varies with wavelength the tracer uses
// its per-bin values (proto/optical_constants.h IndexPerBin); these are for what needs one value.
inline constexpr double kReferenceWavelengthNm = 550.0;
double AmbientIndex(const Material& m);
double BackingIndex(const Material& m);
double LayerIndex(const Layer& layer);
double SpheresIndex(const PigmentSpheres& spheres);
double CoatingIndex(const Platelets& platelets);
double MicaIndex(const Platelets& platelets);

}  // namespace gonio::proto

#endif  // GONIO_PROTO_MATERIAL_IO_H_
