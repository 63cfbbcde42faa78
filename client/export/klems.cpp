// The Radiance / LBNL WINDOW6 BSDF XML writer in the Klems full basis (145 patches; Klems,
// "A new method for predicting the solar heat gain of complex fenestration systems", ASHRAE
// Trans. 1994; the XML of LBNL's WINDOW6 and Radiance's genBSDF / wrapBSDF, shared/formats.md).
// Written with pugixml (Debian libpugixml-dev).
//
// Directions follow WINDOW6: an incident patch (theta, phi) is the direction light arrives from,
// above the front; an outgoing patch (theta, phi) of "Reflection Front" is the direction
// (theta, phi + 180) above the front, of "Transmission Front" the direction (theta, phi + 180)
// below the back, i.e. measured from the back normal. So the specular reflection and the
// straight-through transmission of patch i are patch i: a clear pane's blocks are diagonal.
// (Radiance's bsdf_m.c reads these labels with front and back swapped -- its front is WINDOW's
// back -- and both sides share x and y: WINDOW's front is Radiance's -z side.)
// ScatteringData lists one line per outgoing patch (row), the incident patches across
// (IncidentDataStructure Columns), in 1/sr. Each entry is the projected-solid-angle average of
// the BRDF/BTDF over the outgoing patch
// for light from the incident patch's centre, so sum_j f(i, j) Lambda_j is the directional-
// hemispherical reflectance (transmittance) of patch i, which is made exactly the query's
// AlbedoAt at the patch's centre. (How it divides among patches is estimated by importance
// sampling storage::BrdfQuery, below.)
//
// What the file holds, as wrapBSDF writes it (its labels: Wavelength "Solar", "Visible",
// "CIE-X", "CIE-Z"; WavelengthDataDirection "Transmission Front", "Transmission Back",
// "Reflection Front", "Reflection Back"; ScatteringDataType "BTDF" for every block, reflection
// included, as WINDOW6 and wrapBSDF write it; Material/Thickness in metres):
// - Visible = CIE Y under D65 (Y white = 1, so a BRDF's Y is in 1/sr); CIE-X and CIE-Z each
//   normalised to its own white over the database's bins (export_util.h), so a flat spectrum
//   gives X = Y = Z: Radiance reduces X, Y, Z to chromaticity x = X / (X + Y + Z), neutral at
//   1/3, and plain D65 tristimulus values (X/Y 0.950, Z/Y 1.089: the D65 white point itself)
//   made neutral glass render tinted.
// - Solar: the broadband value. The database holds the visible bins only (no UV or near IR), so
//   it is the D65-weighted mean of the bins -- the source spectrum wrapBSDF names for its Solar
//   blocks -- not an ASTM air-mass 1.5 solar weighting over 300-2500 nm; for a sample whose
//   near-IR behaviour differs from its visible one (a low-e coating), it is not the solar value
//   WINDOW would compute.
// - Back blocks: the database is traced from the front only. "Transmission Back" is the front
//   transmission by reciprocity (f(wi, wo) = f(wo, wi), exact with the same medium on both sides):
//   T_back(in a, out b) = T_front(in rot(b), out rot(a)), rot turning a patch by 180 degrees in
//   azimuth (derived in WINDOW's convention above), and 0 where the front's incident patch rot(b)
//   lies beyond the sampled thetas (no data there; see entry() below). "Reflection Back" is an
//   assumption, the only
//   data there is: the front reflection block as is, i.e. the back is taken to reflect like the
//   front seen in a mirror through the sample's plane (right for a symmetric pane, a guess for a
//   coated or painted sample).
#include <array>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "export.h"
#include "export_util.h"
#include "gonio/proto/material_io.h"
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

// The patch turned by 180 degrees in azimuth (every band but the single polar patch has an even
// number of patches, the first centred on phi = 0).
int Rotated180(int patch) {
  int first = 0;
  for (const Band& b : kKlemsFull) {
    if (patch < first + b.phis) return first + (patch - first + b.phis / 2) % b.phis;
    first += b.phis;
  }
  return patch;
}

// The sample's thickness in metres from its layers (thickness_um, or optical_thickness_nm / n);
// none when a layer states neither or the sample ends in a transparent half-space of another
// index than air's (it has no back surface then).
std::optional<double> ThicknessMetres(const proto::Material& m) {
  if (m.layers().empty()) return std::nullopt;
  if (m.backing().kind() == proto::Backing::TRANSPARENT && m.backing().has_index() &&
      proto::BackingIndex(m) != 1.0) {
    return std::nullopt;
  }
  double um = 0;
  for (const proto::Layer& l : m.layers()) {
    if (l.thickness_case() == proto::Layer::kThicknessUm) {
      um += l.thickness_um();
    } else if (l.thickness_case() == proto::Layer::kOpticalThicknessNm &&
               proto::LayerIndex(l) > 0) {
      um += l.optical_thickness_nm() / proto::LayerIndex(l) * 1e-3;
    } else {
      return std::nullopt;
    }
  }
  return um * 1e-6;
}

}  // namespace

absl::Status WriteKlems(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                        bool reflection, bool transmission, const Options& options,
                        const std::string& path) {
  absl::StatusOr<std::vector<client::Xyz>> weights = internal::WhiteNormalisedXyzWeights(db.sphere);
  if (!weights.ok()) return weights.status();
  absl::StatusOr<std::vector<double>> solar = internal::D65MeanWeights(db.sphere);
  if (!solar.ok()) return solar.status();
  const std::vector<Patch> patches = KlemsPatches();
  const int bins = query.bins();

  // value[block][channel][out * 145 + in], channel 0..3 = X, Y, Z, Solar; block 0 reflection, 1
  // transmission. Patch integrals by importance sampling the query (BrdfQuery::Sample draws in
  // proportion to the records' flux, so a specular spike lands in its patch however small its
  // cell): int_patch f |cos| dw = E[f |cos| / pdf ; out in patch].
  std::vector<double> xyz[2][4];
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
        double sol = 0;
        for (int b = 0; b < bins; ++b) sol += (*solar)[b] * acc[t][size_t(j) * bins + b];
        xyz[t][3][size_t(j) * kPatches + i] = sol * norm;
      }
    }
  });
  // The blocks: front as computed, back from them (see the top of the file).
  struct Block {
    const char* direction;
    bool transmitted, back;
  };
  std::vector<Block> blocks;
  if (transmission) {
    blocks.push_back({"Transmission Front", true, false});
    blocks.push_back({"Transmission Back", true, true});
  }
  if (reflection) {
    blocks.push_back({"Reflection Front", false, false});
    blocks.push_back({"Reflection Back", false, true});
  }
  // An incident patch whose centre lies outside the sampled theta range: its column holds the
  // nearest sampled theta's data (ClampIncident), not the material's at that angle.
  auto clamped = [&](int patch) {
    return patches[patch].theta_c < query.min_theta_deg() - 1e-9 ||
           patches[patch].theta_c > query.max_theta_deg() + 1e-9;
  };
  // Entry (out j, in i) of a block and channel. Transmission Back by reciprocity takes the front
  // column of incident patch rot(j); where that column is a clamped copy its transposed values
  // are not the material's and do not conserve energy (a clear pane sampled to 60 degrees got
  // 2.5 x its transmittance from the back at 60: the copies' straight-through peaks, transposed,
  // fill a row), so those entries are 0: no data. The back's transmittance then lacks what
  // leaves the front beyond the sampled range (a diffuser sampled to 60 degrees loses up to a
  // quarter of it, to 80 degrees 3%).
  auto entry = [&](const Block& block, int c, int j, int i) {
    const std::vector<double>& v = xyz[block.transmitted][c];
    if (block.back && block.transmitted) {
      if (clamped(Rotated180(j))) return 0.0;
      return v[size_t(Rotated180(i)) * kPatches + Rotated180(j)];
    }
    return v[size_t(j) * kPatches + i];
  };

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
          "so specular blocks are diagonal. Values are patch averages in 1/sr. CIE-X and CIE-Z "
          "are normalised to their own white (a flat spectrum gives X = Y = Z). Solar is the "
          "D65-weighted mean of the visible bins (no near-IR data). Traced from the front "
          "only: Transmission Back is Transmission Front by reciprocity, Reflection Back is "
          "assumed equal to Reflection Front. ");
  AddText(root, "WindowElementType", "System");
  AddText(root, "FileType", "BSDF");
  pugi::xml_node layer = root.append_child("Optical").append_child("Layer");
  pugi::xml_node material = layer.append_child("Material");
  AddText(material, "Name", db.material.name().empty() ? "gonio material" : db.material.name());
  AddText(material, "Manufacturer", "gonio (simulated)");
  if (const std::optional<double> t = ThicknessMetres(db.material)) {
    pugi::xml_node thickness = material.append_child("Thickness");
    thickness.append_attribute("unit") = "meter";
    thickness.text().set(absl::StrFormat("%.9g", *t).c_str());
  }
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
  // Solar, then Visible (CIE Y, what Radiance's matrix reader loads), CIE-X and CIE-Z (as
  // genBSDF's +C writes them), each with wrapBSDF's source and detector names.
  struct Channel {
    int index;
    const char *wavelength, *detector;
  };
  const Channel kChannels[] = {{3, "Solar", "None"},
                               {1, "Visible", "ASTM E308 1931 Y.dsp"},
                               {0, "CIE-X", "ASTM E308 1931 X.dsp"},
                               {2, "CIE-Z", "ASTM E308 1931 Z.dsp"}};
  for (const Channel& ch : kChannels) {
    for (const Block& block : blocks) {
      pugi::xml_node wd = layer.append_child("WavelengthData");
      AddText(wd, "LayerNumber", "System");
      pugi::xml_node wl = wd.append_child("Wavelength");
      wl.append_attribute("unit") = "Integral";
      wl.text().set(ch.wavelength);
      AddText(wd, "SourceSpectrum", "CIE Illuminant D65 1nm.ssp");
      AddText(wd, "DetectorSpectrum", ch.detector);
      pugi::xml_node wdb = wd.append_child("WavelengthDataBlock");
      AddText(wdb, "WavelengthDataDirection", block.direction);
      AddText(wdb, "ColumnAngleBasis", "LBNL/Klems Full");
      AddText(wdb, "RowAngleBasis", "LBNL/Klems Full");
      AddText(wdb, "ScatteringDataType", "BTDF");
      std::string data = "\n";
      for (int j = 0; j < kPatches; ++j) {
        for (int i = 0; i < kPatches; ++i) {
          // 8 digits: X = Y = Z of a flat spectrum survives the printing to ~1e-8.
          absl::StrAppendFormat(&data, "%.8g%s", std::max(0.0, entry(block, ch.index, j, i)),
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
