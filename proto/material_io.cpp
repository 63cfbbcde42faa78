#include "gonio/proto/material_io.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "google/protobuf/io/tokenizer.h"
#include "google/protobuf/text_format.h"

namespace gonio::proto {
namespace {

// Collects the first parse error with its position (protobuf reports 0-based lines/columns).
class FirstError : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (message_.empty()) message_ = absl::StrCat(line + 1, ":", column + 1, ": ", message);
  }
  void AddWarning(int line, int column, const std::string& message) override {}
  const std::string& message() const { return message_; }

 private:
  std::string message_;
};

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

absl::Status ValidateSpectrum(const Spectrum& s, const std::string& field, double min_value,
                              double max_value) {
  if (s.wavelength_nm_size() != s.value_size()) {
    return Invalid(field, absl::StrCat("wavelength_nm has ", s.wavelength_nm_size(),
                                       " entries but value has ", s.value_size()));
  }
  if (s.value_size() > kMaxSpectrumSamples) {
    return Invalid(field, absl::StrCat("at most ", kMaxSpectrumSamples, " samples"));
  }
  for (int i = 0; i < s.value_size(); ++i) {
    const double w = s.wavelength_nm(i), v = s.value(i);
    if (!std::isfinite(w) || w <= 0) {
      return Invalid(absl::StrCat(field, ".wavelength_nm[", i, "]"),
                     absl::StrCat("must be a positive wavelength, got ", w));
    }
    if (i > 0 && w <= s.wavelength_nm(i - 1)) {
      return Invalid(absl::StrCat(field, ".wavelength_nm[", i, "]"), "must be ascending");
    }
    if (!std::isfinite(v) || v < min_value || v > max_value) {
      return Invalid(absl::StrCat(field, ".value[", i, "]"),
                     absl::StrCat("must be in [", min_value, ", ", max_value, "], got ", v));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateIndex(double n, const std::string& field) {
  if (!std::isfinite(n) || n < 1.0 || n > 10.0) {
    return Invalid(field, absl::StrCat("index of refraction must be in [1, 10], got ", n));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Material> ParseMaterialText(std::string_view text, std::string_view source_name) {
  Material m;
  google::protobuf::TextFormat::Parser parser;
  FirstError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(text), &m)) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(source_name), ":", errors.message()));
  }
  if (absl::Status s = ValidateMaterial(m); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(source_name), ": ", std::string(s.message())));
  }
  return m;
}

absl::StatusOr<Material> LoadMaterialFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot read material file"));
  std::stringstream buf;
  buf << in.rdbuf();
  return ParseMaterialText(buf.str(), path);
}

std::string MaterialToText(const Material& material) {
  std::string out;
  google::protobuf::TextFormat::PrintToString(material, &out);
  return out;
}

double LayerThicknessUm(const Layer& layer) {
  if (layer.has_optical_thickness_nm()) {
    return layer.optical_thickness_nm() / (1000.0 * layer.index());
  }
  return layer.thickness_um();
}

double AmbientIndex(const Material& m) { return m.has_ambient_index() ? m.ambient_index() : 1.0; }
double BackingIndex(const Material& m) {
  return m.backing().has_index() ? m.backing().index() : 1.0;
}
double TileWidthUm(const Material& m) {
  return m.has_tile_width_um() ? m.tile_width_um() : kDefaultTileWidthUm;
}

absl::Status ValidateMaterial(const Material& m) {
  if (m.has_ambient_index()) {
    if (absl::Status s = ValidateIndex(m.ambient_index(), "ambient_index"); !s.ok()) return s;
  }
  if (m.has_tile_width_um() && !(std::isfinite(m.tile_width_um()) && m.tile_width_um() > 0 &&
                                  m.tile_width_um() <= 1e6)) {
    return Invalid("tile_width_um", absl::StrCat("must be in (0, 1e6] um, got ", m.tile_width_um()));
  }
  if (m.layers_size() > kMaxLayers) {
    return Invalid("layers", absl::StrCat("at most ", kMaxLayers, " layers, got ", m.layers_size()));
  }
  for (int i = 0; i < m.layers_size(); ++i) {
    const Layer& l = m.layers(i);
    const std::string f = absl::StrCat("layers[", i, "]");
    if (absl::Status s = ValidateIndex(l.index(), f + ".index"); !s.ok()) return s;
    if (l.thickness_case() == Layer::THICKNESS_NOT_SET) {
      return Invalid(f + ".thickness_um", "a layer needs thickness_um or optical_thickness_nm");
    }
    const double t = l.has_optical_thickness_nm() ? l.optical_thickness_nm() : l.thickness_um();
    const std::string tf = f + (l.has_optical_thickness_nm() ? ".optical_thickness_nm" : ".thickness_um");
    if (!std::isfinite(t) || t <= 0) {
      return Invalid(tf, absl::StrCat("must be positive, got ", t));
    }
    if (LayerThicknessUm(l) > 1e5) return Invalid(tf, "layer thicker than 10 cm");
    if (absl::Status s = ValidateSpectrum(l.absorption(), f + ".absorption", 0.0, 1e6); !s.ok()) {
      return s;
    }
    if (l.top().shape_case() == Interface::kGaussian) {
      return Invalid(f + ".top.gaussian", "rough interfaces are not supported yet");
    }
  }
  const Backing& b = m.backing();
  if (b.has_index()) {
    if (absl::Status s = ValidateIndex(b.index(), "backing.index"); !s.ok()) return s;
  }
  if (b.kind() == Backing::LAMBERTIAN) {
    if (b.reflectance().value_size() == 0) {
      return Invalid("backing.reflectance", "a LAMBERTIAN backing needs a reflectance spectrum");
    }
    if (absl::Status s = ValidateSpectrum(b.reflectance(), "backing.reflectance", 0.0, 1.0);
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

}  // namespace gonio::proto
