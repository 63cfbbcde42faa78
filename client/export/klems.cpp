// The Radiance / LBNL WINDOW6 BSDF XML writer in the Klems full basis (145 patches; Klems,
// "A new method for predicting the solar heat gain of complex fenestration systems", ASHRAE
// Trans. 1994; the XML of LBNL's WINDOW6 and Radiance's genBSDF, shared/formats.md). Written with
// pugixml (Debian libpugixml-dev).
//
// Directions follow WINDOW6: an incident patch (theta, phi) is the direction light arrives from,
// above the front; an outgoing patch (theta, phi) of "Reflection Front" is the direction
// (theta, phi + 180) above the front, of "Transmission Front" the direction (theta, phi + 180)
// below the back, i.e. measured from the back normal. So the specular reflection and the
// straight-through transmission of patch i are patch i: a clear pane's blocks are diagonal.
// ScatteringData lists one line per outgoing patch (row), the incident patches across
// (IncidentDataStructure Columns), in 1/sr. Each entry is the projected-solid-angle average of
// the BRDF/BTDF over the outgoing patch
// for light from the incident patch's centre, so sum_j f(i, j) Lambda_j is the directional-
// hemispherical reflectance (transmittance) of patch i, which is made exactly the query's
// AlbedoAt at the patch's centre. (How it divides among patches is estimated by importance
// sampling storage::BrdfQuery, below.)
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "export.h"
#include "export_util.h"
#include "pugixml.hpp"

namespace gonio::exports {
namespace {

struct Band {
  double lo_deg, hi_deg;
  int phis;
};
constexpr std::array<Band, 9> kKlemsFull = {{{0, 5, 1},
                                             {5, 15, 8},
                                             {15, 25, 16},
                                             {25, 35, 20},
                                             {35, 45, 24},
                                             {45, 55, 24},
                                             {55, 65, 24},
                                             {65, 75, 16},
                                             {75, 90, 12}}};
constexpr int kPatches = 145;

struct Patch {
  double theta_lo, theta_hi, theta_c;  // degrees
  double phi_c, phi_width;             // degrees
};

std::vector<Patch> KlemsPatches() {
  std::vector<Patch> p;
  for (const Band& b : kKlemsFull) {
    const double w = 360.0 / b.phis;
    const double centre = b.lo_deg == 0 ? 0 : 0.5 * (b.lo_deg + b.hi_deg);
    for (int k = 0; k < b.phis; ++k) p.push_back({b.lo_deg, b.hi_deg, centre, k * w, w});
  }
  return p;
}

// Lambda = pi (sin^2 theta_hi - sin^2 theta_lo) / n_phi.
double ProjectedSolidAngle(const Patch& p) {
  return kPi *
         (std::pow(std::sin(Radians(p.theta_hi)), 2) - std::pow(std::sin(Radians(p.theta_lo)), 2)) *
         (p.phi_width / 360.0);
}

// The patch holding (theta, phi) in degrees (theta in [0, 90]); -1 past the horizon.
int PatchOf(const std::vector<Patch>& patches, double theta, double phi) {
  if (theta < 0 || theta > 90) return -1;
  for (size_t i = 0; i < patches.size(); ++i) {
    const Patch& p = patches[i];
    if (theta < p.theta_lo || (theta >= p.theta_hi && p.theta_hi < 90)) continue;
    double d = std::remainder(phi - p.phi_c, 360.0);
    if (std::abs(d) <= 0.5 * p.phi_width) return int(i);
  }
  return -1;
}

void AddText(pugi::xml_node parent, const char* name, const std::string& text) {
  parent.append_child(name).text().set(text.c_str());
}

}  // namespace

absl::Status WriteKlems(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                        bool reflection, bool transmission, const Options& options,
                        const std::string& path) {
  absl::StatusOr<std::vector<client::Xyz>> weights = internal::XyzWeights(db.sphere);
  if (!weights.ok()) return weights.status();
  const std::vector<Patch> patches = KlemsPatches();
  const int bins = query.bins();

  // value[block][channel][out * 145 + in], channel 0..2 = X, Y, Z; block 0 reflection, 1
  // transmission. Patch integrals by importance sampling the query (BrdfQuery::Sample draws in
  // proportion to the records' flux, so a specular spike lands in its patch however small its
  // cell): int_patch f |cos| dw = E[f |cos| / pdf ; out in patch].
  std::vector<double> xyz[2][3];
  for (auto& block : xyz) {
    for (auto& c : block) c.assign(kPatches * kPatches, 0.0);
  }
  const int samples = std::max(16, options.klems_samples);
  internal::ParallelFor(kPatches, [&](int i) {
    const Patch& pi = patches[i];
    const Vec3 in = query.ClampIncident(DirectionFromAngles(pi.theta_c, pi.phi_c));
    std::vector<double> acc[2];
    for (auto& a : acc) a.assign(size_t(kPatches) * bins, 0.0);
    for (int k = 0; k < samples; ++k) {
      // A stratified first number and the R2 sequence (Roberts 2018) for the other two.
      const double u0 = (k + 0.5) / samples;
      const double u1 = std::fmod(0.5 + k * 0.7548776662466927, 1.0);
      const double u2 = std::fmod(0.5 + k * 0.5698402909980532, 1.0);
      absl::StatusOr<storage::BrdfSample> s = query.Sample(in, u0, u1, u2);
      if (!s.ok() || !(s->pdf > 0)) continue;
      const bool transmitted = s->direction.z < 0;
      const proto::Direction a = storage::AnglesOf(s->direction);
      const double theta = transmitted ? 180 - a.theta_deg() : a.theta_deg();
      const int j = PatchOf(patches, theta, a.phi_deg() - 180);
      if (j < 0) continue;
      const double w = std::abs(s->direction.z) / s->pdf;
      for (int b = 0; b < bins; ++b) acc[transmitted][size_t(j) * bins + b] += s->value[b] * w;
    }
    // The draws give how the light divides among the patches; the totals per side and bin are
    // the query's own albedo (AlbedoAt = `gonio albedo`), which the draws' f |cos| / pdf only
    // estimate (between sampled thetas they were seen to run high by several per cent).
    absl::StatusOr<storage::Albedo> albedo = query.AlbedoAt(in);
    for (int t = 0; t < 2; ++t) {
      for (int b = 0; b < bins && albedo.ok(); ++b) {
        double total = 0;
        for (int j = 0; j < kPatches; ++j) total += acc[t][size_t(j) * bins + b];
        const double target =
            (t ? albedo->transmittance[b] : albedo->reflectance[b]) * double(samples);
        if (total > 0) {
          for (int j = 0; j < kPatches; ++j) acc[t][size_t(j) * bins + b] *= target / total;
        }
      }
      for (int j = 0; j < kPatches; ++j) {
        // The patch average: the integral over the patch divided by its projected solid angle.
        const double norm = 1.0 / (double(samples) * ProjectedSolidAngle(patches[j]));
        const client::Xyz c = internal::ToXyz(*weights, &acc[t][size_t(j) * bins]);
        xyz[t][0][size_t(j) * kPatches + i] = c.x * norm;
        xyz[t][1][size_t(j) * kPatches + i] = c.y * norm;
        xyz[t][2][size_t(j) * kPatches + i] = c.z * norm;
      }
    }
  });
  struct Block {
    bool transmitted;
    const std::vector<double>* xyz;
  };
  std::vector<Block> blocks;
  if (reflection) blocks.push_back({false, xyz[0]});
  if (transmission) blocks.push_back({true, xyz[1]});

  pugi::xml_document doc;
  pugi::xml_node decl = doc.append_child(pugi::node_declaration);
  decl.append_attribute("version") = "1.0";
  decl.append_attribute("encoding") = "UTF-8";
  pugi::xml_node root = doc.append_child("WindowElement");
  root.append_attribute("xmlns") = "http://windows.lbl.gov";
  root.append_attribute("version") = "1.0";
  root.append_child(pugi::node_comment)
      .set_value(
          " Exported by gonio. Directions as WINDOW6: outgoing patch (theta, phi) leaves "
          "towards phi + 180 (reflection above the front, transmission below the back), "
          "so specular blocks are diagonal. Values are patch averages in 1/sr. ");
  AddText(root, "WindowElementType", "System");
  AddText(root, "FileType", "BSDF");
  pugi::xml_node layer = root.append_child("Optical").append_child("Layer");
  pugi::xml_node material = layer.append_child("Material");
  AddText(material, "Name", db.material.name().empty() ? "gonio material" : db.material.name());
  AddText(material, "Manufacturer", "gonio (simulated)");
  AddText(material, "DeviceType", "Other");
  pugi::xml_node def = layer.append_child("DataDefinition");
  AddText(def, "IncidentDataStructure", "Columns");
  pugi::xml_node basis = def.append_child("AngleBasis");
  AddText(basis, "AngleBasisName", "LBNL/Klems Full");
  for (const Band& b : kKlemsFull) {
    pugi::xml_node block = basis.append_child("AngleBasisBlock");
    AddText(block, "Theta", absl::StrCat(b.lo_deg == 0 ? 0 : 0.5 * (b.lo_deg + b.hi_deg)));
    AddText(block, "nPhis", absl::StrCat(b.phis));
    pugi::xml_node bounds = block.append_child("ThetaBounds");
    AddText(bounds, "LowerTheta", absl::StrCat(b.lo_deg));
    AddText(bounds, "UpperTheta", absl::StrCat(b.hi_deg));
  }
  // Y is genBSDF's "Visible" (what Radiance's matrix reader loads); X and Z as its +C option.
  const char* kWavelength[3] = {"CIE-X", "Visible", "CIE-Z"};
  const char* kDetector[3] = {"ASTM E308 1931 X.dsp", "ASTM E308 1931 Y.dsp",
                              "ASTM E308 1931 Z.dsp"};
  for (int c : {1, 0, 2}) {
    for (const Block& block : blocks) {
      pugi::xml_node wd = layer.append_child("WavelengthData");
      AddText(wd, "LayerNumber", "System");
      pugi::xml_node wl = wd.append_child("Wavelength");
      wl.append_attribute("unit") = "Integral";
      wl.text().set(kWavelength[c]);
      AddText(wd, "SourceSpectrum", "CIE Illuminant D65 1nm.ssp");
      AddText(wd, "DetectorSpectrum", kDetector[c]);
      pugi::xml_node wdb = wd.append_child("WavelengthDataBlock");
      AddText(wdb, "WavelengthDataDirection",
              block.transmitted ? "Transmission Front" : "Reflection Front");
      AddText(wdb, "ColumnAngleBasis", "LBNL/Klems Full");
      AddText(wdb, "RowAngleBasis", "LBNL/Klems Full");
      AddText(wdb, "ScatteringDataType", block.transmitted ? "BTDF" : "BRDF");
      std::string data = "\n";
      for (int j = 0; j < kPatches; ++j) {
        for (int i = 0; i < kPatches; ++i) {
          absl::StrAppendFormat(&data, "%.6g%s",
                                std::max(0.0, block.xyz[c][size_t(j) * kPatches + i]),
                                i + 1 < kPatches ? ", " : (j + 1 < kPatches ? ",\n" : "\n"));
        }
      }
      AddText(wdb, "ScatteringData", data);
    }
  }
  if (!doc.save_file(path.c_str(), "  ")) {
    return absl::InternalError(absl::StrCat(path, ": cannot write the XML file"));
  }
  return absl::OkStatus();
}

}  // namespace gonio::exports
