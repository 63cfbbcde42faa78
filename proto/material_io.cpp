#include "gonio/proto/material_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "gonio/proto/optical_constants.h"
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

constexpr double kPi = 3.14159265358979323846;

absl::Status ValidateIndex(double n, const std::string& field) {
  if (!std::isfinite(n) || n < 1.0 || n > 10.0) {
    return Invalid(field, absl::StrCat("index of refraction must be in [1, 10], got ", n));
  }
  return absl::OkStatus();
}

// A slot's index: its RefractiveIndex override when set (any form), else the legacy real index
// in [1, 10] (unchanged rules for files without the new fields).
absl::Status ValidateSlot(bool has_override, const RefractiveIndex& override_index,
                          const std::string& override_field, double legacy,
                          const std::string& legacy_field) {
  if (has_override) return ValidateRefractiveIndex(override_index, override_field);
  return ValidateIndex(legacy, legacy_field);
}

// Until the tracer follows them (issue 28), the indices of what rays cross by Fresnel events
// outside a coherent stack -- spheres, platelets, the ambient medium, a rough or scattering
// layer -- must be the same at every wavelength and clear.
absl::Status RequireConstantClear(const RefractiveIndex& r, const std::string& field,
                                  const std::string& why) {
  const bool clear =
      r.form_case() != RefractiveIndex::kTable || r.table().k_size() == 0 ||
      std::all_of(r.table().k().begin(), r.table().k().end(), [](double k) { return k == 0.0; });
  if (!IsConstantIndex(r) || !clear) {
    return Invalid(field,
                   absl::StrCat("must be the same at every wavelength and clear (a constant, "
                                "or a one-row table with k = 0): ",
                                why));
  }
  return absl::OkStatus();
}

// The rough height field's grid (spacing l / 8, a power of two) is capped at 2048 points a side.
constexpr double kMaxTileOverCorrelation = 256.0;

absl::Status Finite(double v, const std::string& field, double lo, double hi, bool open_lo) {
  if (!std::isfinite(v) || v < lo || v > hi || (open_lo && v == lo)) {
    return Invalid(field,
                   absl::StrCat("must be in ", open_lo ? "(" : "[", lo, ", ", hi, "], got ", v));
  }
  return absl::OkStatus();
}

double RmsHeight(const Interface& i) {
  return i.shape_case() == Interface::kGaussian ? i.gaussian().rms_height_um() : 0.0;
}

absl::Status ValidateInterface(const Interface& i, const std::string& field, double tile) {
  if (i.shape_case() != Interface::kGaussian) return absl::OkStatus();
  const GaussianRough& g = i.gaussian();
  const std::string f = field + ".gaussian";
  if (absl::Status s =
          Finite(g.correlation_length_um(), f + ".correlation_length_um", 0.0, 1e5, true);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = Finite(g.rms_height_um(), f + ".rms_height_um", 0.0, 1e4, false); !s.ok()) {
    return s;
  }
  if (tile / g.correlation_length_um() > kMaxTileOverCorrelation) {
    return Invalid(f + ".correlation_length_um",
                   absl::StrCat("must be at least tile_width_um / ", kMaxTileOverCorrelation, " = ",
                                tile / kMaxTileOverCorrelation, " um (the height field's ",
                                "grid, spacing l/8, is capped at 2048 points a side), got ",
                                g.correlation_length_um()));
  }
  if (g.rms_height_um() > g.correlation_length_um()) {
    return Invalid(f + ".rms_height_um",
                   absl::StrCat("must be at most correlation_length_um (Beckmann alpha = 2 rms / "
                                "l <= 2), got ",
                                g.rms_height_um()));
  }
  return absl::OkStatus();
}

absl::Status ValidateSpheres(const PigmentSpheres& p, const std::string& f, double room,
                             double tile, double max_n) {
  if (absl::Status s = Finite(p.diameter_um(), f + ".diameter_um", 0.0, 1e5, true); !s.ok()) {
    return s;
  }
  if (absl::Status s = Finite(p.diameter_spread(), f + ".diameter_spread", 0.0, 0.5, false);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = ValidateSlot(p.has_refractive_index(), p.refractive_index(),
                                    f + ".refractive_index", p.index(), f + ".index");
      !s.ok()) {
    return s;
  }
  if (p.has_refractive_index()) {
    if (absl::Status s = RequireConstantClear(p.refractive_index(), f + ".refractive_index",
                                              "a sphere's refraction is not yet per bin");
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = ValidateSpectrum(p.absorption(), f + ".absorption", 0.0, 1e6); !s.ok()) {
    return s;
  }
  // The largest diameter drawn is about d (1 + 3 spread).
  const double d_max = p.diameter_um() * (1.0 + 3.0 * p.diameter_spread());
  if (d_max >= room) {
    return Invalid(f + ".diameter_um",
                   absl::StrCat("spheres up to ", d_max, " um across do not fit in the ", room,
                                " um of the layer clear of its rough interfaces"));
  }
  if (d_max >= tile) {
    return Invalid(f + ".diameter_um", absl::StrCat("must be smaller than tile_width_um (", tile,
                                                    " um), got spheres up to ", d_max, " um"));
  }
  const double volume = kPi / 6.0 * p.diameter_um() * p.diameter_um() * p.diameter_um();
  switch (p.amount_case()) {
    case PigmentSpheres::kCount:
      if (p.count() < 1) return Invalid(f + ".count", "must be at least 1, got 0");
      if (p.count() > max_n) {
        return Invalid(f + ".count",
                       absl::StrCat("at most ", max_n, " spheres per tile, got ", p.count()));
      }
      return absl::OkStatus();
    case PigmentSpheres::kVolumeFraction: {
      if (absl::Status s = Finite(p.volume_fraction(), f + ".volume_fraction", 0.0, 0.6, true);
          !s.ok()) {
        return s;
      }
      const double n = p.volume_fraction() * tile * tile * room / volume;
      if (n > max_n) {
        return Invalid(f + ".volume_fraction", absl::StrCat("gives ~", static_cast<int64_t>(n),
                                                            " spheres per tile, at most ", max_n,
                                                            " allowed (shrink the tile)"));
      }
      return absl::OkStatus();
    }
    default:
      return Invalid(f + ".count", "pigment spheres need count or volume_fraction");
  }
}

absl::Status ValidatePlatelets(const Platelets& p, const std::string& f, double room, double tile,
                               double max_n) {
  if (absl::Status s = Finite(p.width_um(), f + ".width_um", 0.0, 1e5, true); !s.ok()) return s;
  if (p.width_um() >= tile) {
    return Invalid(f + ".width_um", absl::StrCat("must be smaller than tile_width_um (", tile,
                                                 " um), got ", p.width_um()));
  }
  if (absl::Status s = Finite(p.coating_optical_thickness_nm(), f + ".coating_optical_thickness_nm",
                              0.0, 1e5, true);
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          ValidateSlot(p.has_coating_refractive_index(), p.coating_refractive_index(),
                       f + ".coating_refractive_index", p.coating_index(), f + ".coating_index");
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          ValidateSlot(p.has_mica_refractive_index(), p.mica_refractive_index(),
                       f + ".mica_refractive_index", p.mica_index(), f + ".mica_index");
      !s.ok()) {
    return s;
  }
  if (absl::Status s =
          Finite(p.mica_min_thickness_nm(), f + ".mica_min_thickness_nm", 0.0, 1e5, false);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = Finite(p.mica_max_thickness_nm(), f + ".mica_max_thickness_nm",
                              p.mica_min_thickness_nm(), 1e5, false);
      !s.ok()) {
    return s;
  }
  if (absl::Status s = Finite(p.tilt_sigma_deg(), f + ".tilt_sigma_deg", 0.0, 30.0, false);
      !s.ok()) {
    return s;
  }
  const double thick_um =
      (2.0 * p.coating_optical_thickness_nm() / CoatingIndex(p) + p.mica_max_thickness_nm()) /
      1000.0;
  if (thick_um >= room) {
    return Invalid(f + ".mica_max_thickness_nm",
                   absl::StrCat("platelets up to ", thick_um, " um thick do not fit in the ", room,
                                " um of the layer clear of its rough interfaces"));
  }
  switch (p.amount_case()) {
    case Platelets::kCount:
      if (p.count() < 1) return Invalid(f + ".count", "must be at least 1, got 0");
      if (p.count() > max_n) {
        return Invalid(f + ".count",
                       absl::StrCat("at most ", max_n, " platelets per tile, got ", p.count()));
      }
      return absl::OkStatus();
    case Platelets::kVolumeFraction: {
      if (absl::Status s = Finite(p.volume_fraction(), f + ".volume_fraction", 0.0, 0.6, true);
          !s.ok()) {
        return s;
      }
      const double mean_um = (2.0 * p.coating_optical_thickness_nm() / CoatingIndex(p) +
                              0.5 * (p.mica_min_thickness_nm() + p.mica_max_thickness_nm())) /
                             1000.0;
      const double n =
          p.volume_fraction() * tile * tile * room / (p.width_um() * p.width_um() * mean_um);
      if (n > max_n) {
        return Invalid(f + ".volume_fraction",
                       absl::StrCat("gives ~", static_cast<int64_t>(n), " platelets per tile, at ",
                                    "most ", max_n, " allowed (shrink the tile)"));
      }
      return absl::OkStatus();
    }
    default:
      return Invalid(f + ".count", "platelets need count or volume_fraction");
  }
}

absl::Status ValidateFlakes(const Flakes& p, const std::string& f, double room, double tile,
                            double max_n) {
  if (absl::Status s = Finite(p.width_um(), f + ".width_um", 0.0, 1e5, true); !s.ok()) return s;
  if (p.width_um() >= tile) {
    return Invalid(f + ".width_um", absl::StrCat("must be smaller than tile_width_um (", tile,
                                                 " um), got ", p.width_um()));
  }
  if (absl::Status s = Finite(p.thickness_um(), f + ".thickness_um", 0.0, 1e3, true); !s.ok()) {
    return s;
  }
  if (p.thickness_um() >= room) {
    return Invalid(f + ".thickness_um",
                   absl::StrCat("flakes ", p.thickness_um(), " um thick do not fit in the ", room,
                                " um of the layer clear of its rough interfaces"));
  }
  if (!p.has_refractive_index()) {
    return Invalid(f + ".refractive_index", "flakes need an index (e.g. library: \"Al\")");
  }
  if (absl::Status s = ValidateRefractiveIndex(p.refractive_index(), f + ".refractive_index");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = Finite(p.tilt_sigma_deg(), f + ".tilt_sigma_deg", 0.0, 30.0, false);
      !s.ok()) {
    return s;
  }
  switch (p.amount_case()) {
    case Flakes::kCount:
      if (p.count() < 1) return Invalid(f + ".count", "must be at least 1, got 0");
      if (p.count() > max_n) {
        return Invalid(f + ".count",
                       absl::StrCat("at most ", max_n, " flakes per tile, got ", p.count()));
      }
      return absl::OkStatus();
    case Flakes::kVolumeFraction: {
      if (absl::Status s = Finite(p.volume_fraction(), f + ".volume_fraction", 0.0, 0.6, true);
          !s.ok()) {
        return s;
      }
      const double n = p.volume_fraction() * tile * tile * room /
                       (p.width_um() * p.width_um() * p.thickness_um());
      if (n > max_n) {
        return Invalid(f + ".volume_fraction",
                       absl::StrCat("gives ~", static_cast<int64_t>(n), " flakes per tile, at ",
                                    "most ", max_n, " allowed (shrink the tile)"));
      }
      return absl::OkStatus();
    }
    default:
      return Invalid(f + ".count", "flakes need count or volume_fraction");
  }
}

}  // namespace

absl::StatusOr<Material> ParseMaterialText(std::string_view text, std::string_view source_name) {
  Material m;
  google::protobuf::TextFormat::Parser parser;
  FirstError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(text), &m)) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(source_name), ":", errors.message()));
  }
  if (absl::Status s = ValidateMaterial(m); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(source_name), ": ", std::string(s.message())));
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

bool IsFlatLayerStack(const Material& material) {
  if (material.sides() != Material::TILE) return false;
  if (material.backing().kind() == Backing::LAMBERTIAN) return false;
  return std::none_of(material.layers().begin(), material.layers().end(), [](const Layer& l) {
    const bool rough_top = l.top().has_gaussian() && l.top().gaussian().rms_height_um() > 0.0;
    return rough_top || l.has_spheres() || l.has_platelets() || l.has_flakes();
  });
}

double LayerThicknessUm(const Layer& layer) {
  if (layer.has_optical_thickness_nm()) {
    return layer.optical_thickness_nm() / (1000.0 * LayerIndex(layer));
  }
  return layer.thickness_um();
}

namespace {
double RealIndex(bool has_override, const RefractiveIndex& r, double legacy) {
  return has_override ? EvaluateIndex(r, kReferenceWavelengthNm).n : legacy;
}
}  // namespace

double AmbientIndex(const Material& m) {
  if (m.has_ambient_refractive_index()) {
    return EvaluateIndex(m.ambient_refractive_index(), kReferenceWavelengthNm).n;
  }
  return m.has_ambient_index() ? m.ambient_index() : 1.0;
}
double BackingIndex(const Material& m) {
  if (m.backing().has_refractive_index()) {
    return EvaluateIndex(m.backing().refractive_index(), kReferenceWavelengthNm).n;
  }
  return m.backing().has_index() ? m.backing().index() : 1.0;
}
double LayerIndex(const Layer& l) {
  return RealIndex(l.has_refractive_index(), l.refractive_index(), l.index());
}
double SpheresIndex(const PigmentSpheres& p) {
  return RealIndex(p.has_refractive_index(), p.refractive_index(), p.index());
}
double CoatingIndex(const Platelets& p) {
  return RealIndex(p.has_coating_refractive_index(), p.coating_refractive_index(),
                   p.coating_index());
}
double MicaIndex(const Platelets& p) {
  return RealIndex(p.has_mica_refractive_index(), p.mica_refractive_index(), p.mica_index());
}
double TileWidthUm(const Material& m) {
  return m.has_tile_width_um() ? m.tile_width_um() : kDefaultTileWidthUm;
}

absl::Status ValidateMaterial(const Material& m, const MaterialLimits& limits) {
  const int max_layers = std::min(limits.max_layers, kMaxLayers);
  const double max_n =
      std::min<double>(double(limits.max_inclusions_per_tile), double(kMaxInclusionsPerTile));
  if (m.has_ambient_refractive_index()) {
    if (absl::Status s =
            ValidateRefractiveIndex(m.ambient_refractive_index(), "ambient_refractive_index");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = RequireConstantClear(
            m.ambient_refractive_index(), "ambient_refractive_index",
            "the medium above the sample carries the incident and the measured light");
        !s.ok()) {
      return s;
    }
  } else if (m.has_ambient_index()) {
    if (absl::Status s = ValidateIndex(m.ambient_index(), "ambient_index"); !s.ok()) return s;
  }
  if (m.has_tile_width_um() &&
      !(std::isfinite(m.tile_width_um()) && m.tile_width_um() > 0 && m.tile_width_um() <= 1e6)) {
    return Invalid("tile_width_um",
                   absl::StrCat("must be in (0, 1e6] um, got ", m.tile_width_um()));
  }
  if (m.name().size() > kMaxNameBytes) {
    return Invalid("name",
                   absl::StrCat("at most ", kMaxNameBytes, " bytes, got ", m.name().size()));
  }
  if (m.description().size() > kMaxDescriptionBytes) {
    return Invalid("description", absl::StrCat("at most ", kMaxDescriptionBytes, " bytes, got ",
                                               m.description().size()));
  }
  if (m.layers_size() > max_layers) {
    return Invalid("layers",
                   absl::StrCat("at most ", max_layers, " layers, got ", m.layers_size()));
  }
  for (int i = 0; i < m.layers_size(); ++i) {
    const Layer& l = m.layers(i);
    const std::string f = absl::StrCat("layers[", i, "]");
    if (l.name().size() > kMaxNameBytes) {
      return Invalid(f + ".name",
                     absl::StrCat("at most ", kMaxNameBytes, " bytes, got ", l.name().size()));
    }
    if (absl::Status s = ValidateSlot(l.has_refractive_index(), l.refractive_index(),
                                      f + ".refractive_index", l.index(), f + ".index");
        !s.ok()) {
      return s;
    }
    if (l.has_refractive_index() && l.has_optical_thickness_nm() &&
        !IsConstantIndex(l.refractive_index())) {
      return Invalid(f + ".optical_thickness_nm",
                     "a layer whose refractive_index varies with wavelength has no single n d: "
                     "give thickness_um");
    }
    // Rays cross a rough interface, and a layer's inclusions, by Fresnel events of one index.
    const bool rough_below = i + 1 < m.layers_size() && RmsHeight(m.layers(i + 1).top()) > 0.0;
    if (l.has_refractive_index() && (RmsHeight(l.top()) > 0.0 || rough_below || l.has_spheres() ||
                                     l.has_platelets() || l.has_flakes())) {
      if (absl::Status s = RequireConstantClear(
              l.refractive_index(), f + ".refractive_index",
              "a layer with a rough interface or inclusions is not yet traced per bin");
          !s.ok()) {
        return s;
      }
    }
    if (l.thickness_case() == Layer::THICKNESS_NOT_SET) {
      return Invalid(f + ".thickness_um", "a layer needs thickness_um or optical_thickness_nm");
    }
    const double t = l.has_optical_thickness_nm() ? l.optical_thickness_nm() : l.thickness_um();
    const std::string tf =
        f + (l.has_optical_thickness_nm() ? ".optical_thickness_nm" : ".thickness_um");
    if (!std::isfinite(t) || t <= 0) {
      return Invalid(tf, absl::StrCat("must be positive, got ", t));
    }
    if (LayerThicknessUm(l) > 1e5) return Invalid(tf, "layer thicker than 10 cm");
    // Issue 13, B9: a 1e-300 um layer passed here and failed on every worker. The tracer keeps a
    // gap of kMinLayerThicknessUm between a layer's boundaries (worker/inclusions.h), and a film
    // thinner than that (10 nm) is a few atoms: refuse it here, naming the field.
    if (!(LayerThicknessUm(l) > kMinLayerThicknessUm)) {
      return Invalid(tf, absl::StrCat("the layer is ", LayerThicknessUm(l),
                                      " um thick; layers must be thicker than ",
                                      kMinLayerThicknessUm, " um (10 nm)"));
    }
    if (absl::Status s = ValidateSpectrum(l.absorption(), f + ".absorption", 0.0, 1e6); !s.ok()) {
      return s;
    }
    if (absl::Status s = ValidateInterface(l.top(), f + ".top", TileWidthUm(m)); !s.ok()) {
      return s;
    }
  }
  // Inclusions and roughness against the layers' thicknesses (the tracer checks the realised
  // height fields again; 5 sigma bounds a Gaussian field's excursions on any practical tile).
  for (int i = 0; i < m.layers_size(); ++i) {
    const Layer& l = m.layers(i);
    const std::string f = absl::StrCat("layers[", i, "]");
    const std::string tf =
        f + (l.has_optical_thickness_nm() ? ".optical_thickness_nm" : ".thickness_um");
    const double rough = 5.0 * (RmsHeight(l.top()) +
                                (i + 1 < m.layers_size() ? RmsHeight(m.layers(i + 1).top()) : 0.0));
    const double thickness = LayerThicknessUm(l);
    if (rough > 0.0 && thickness <= rough) {
      return Invalid(tf, absl::StrCat("must exceed 5 x the RMS heights of the layer's rough "
                                      "interfaces, ",
                                      rough, " um; got ", thickness, " um"));
    }
    const double room = thickness - rough;
    if (l.has_spheres()) {
      if (absl::Status s =
              ValidateSpheres(l.spheres(), f + ".spheres", room, TileWidthUm(m), max_n);
          !s.ok()) {
        return s;
      }
    }
    if (l.has_platelets()) {
      if (absl::Status s =
              ValidatePlatelets(l.platelets(), f + ".platelets", room, TileWidthUm(m), max_n);
          !s.ok()) {
        return s;
      }
    }
    if (l.has_flakes()) {
      if (l.has_platelets()) {
        return Invalid(f + ".flakes", "a layer holds platelets or flakes, not both");
      }
      if (absl::Status s = ValidateFlakes(l.flakes(), f + ".flakes", room, TileWidthUm(m), max_n);
          !s.ok()) {
        return s;
      }
    }
  }
  const Backing& b = m.backing();
  if (b.has_refractive_index()) {
    if (b.kind() == Backing::LAMBERTIAN) {
      return Invalid("backing.refractive_index", "a LAMBERTIAN backing has no index");
    }
    if (absl::Status s = ValidateRefractiveIndex(b.refractive_index(), "backing.refractive_index");
        !s.ok()) {
      return s;
    }
  } else if (b.has_index()) {
    if (absl::Status s = ValidateIndex(b.index(), "backing.index"); !s.ok()) return s;
  }
  if (b.kind() == Backing::LAMBERTIAN && b.reflectance().value_size() == 0) {
    return Invalid("backing.reflectance", "a LAMBERTIAN backing needs a reflectance spectrum");
  }
  // Checked whatever the kind: another kind ignores it, but a file that carries a NaN there must
  // still be refused rather than fail to read back what it wrote (found by Fuzz.material).
  if (b.has_reflectance()) {
    if (absl::Status s = ValidateSpectrum(b.reflectance(), "backing.reflectance", 0.0, 1.0);
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateMaterialOver(const Material& m, double min_nm, double max_nm) {
  auto over = [&](bool has, const RefractiveIndex& r, const std::string& field) {
    return has ? ValidateRefractiveIndexOver(r, field, min_nm, max_nm) : absl::OkStatus();
  };
  if (absl::Status s = over(m.has_ambient_refractive_index(), m.ambient_refractive_index(),
                            "ambient_refractive_index");
      !s.ok()) {
    return s;
  }
  for (int i = 0; i < m.layers_size(); ++i) {
    const Layer& l = m.layers(i);
    const std::string f = absl::StrCat("layers[", i, "]");
    if (absl::Status s =
            over(l.has_refractive_index(), l.refractive_index(), f + ".refractive_index");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = over(l.spheres().has_refractive_index(), l.spheres().refractive_index(),
                              f + ".spheres.refractive_index");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = over(l.flakes().has_refractive_index(), l.flakes().refractive_index(),
                              f + ".flakes.refractive_index");
        !s.ok()) {
      return s;
    }
    if (absl::Status s = over(l.platelets().has_coating_refractive_index(),
                              l.platelets().coating_refractive_index(),
                              f + ".platelets.coating_refractive_index");
        !s.ok()) {
      return s;
    }
    if (absl::Status s =
            over(l.platelets().has_mica_refractive_index(), l.platelets().mica_refractive_index(),
                 f + ".platelets.mica_refractive_index");
        !s.ok()) {
      return s;
    }
  }
  return over(m.backing().has_refractive_index(), m.backing().refractive_index(),
              "backing.refractive_index");
}

}  // namespace gonio::proto
