#include "export.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "export_util.h"

namespace gonio::exports {
namespace {

bool HasRecords(const proto::BrdfSphere& sphere, bool transmitted) {
  for (const proto::IncidentSample& s : sphere.incident()) {
    for (const proto::CellRecord& r : s.records()) {
      if (r.transmitted() == transmitted) return true;
    }
  }
  return false;
}

}  // namespace

absl::StatusOr<Format> ParseFormat(std::string_view name) {
  if (name == "rgl") return Format::kRgl;
  if (name == "merl") return Format::kMerl;
  if (name == "klems") return Format::kKlems;
  if (name == "csv") return Format::kCsv;
  if (name == "rgl-rgb") return Format::kRglRgb;
  if (name == "pbsdf") return Format::kPbsdf;
  return absl::InvalidArgumentError(
      absl::StrCat("--format: unknown format '", std::string(name),
                   "' (known: rgl, merl, klems, csv, rgl-rgb, pbsdf)"));
}

absl::StatusOr<Side> ParseSide(std::string_view name) {
  if (name == "reflection") return Side::kReflection;
  if (name == "transmission") return Side::kTransmission;
  if (name == "both") return Side::kBoth;
  return absl::InvalidArgumentError(absl::StrCat("--side: unknown side '", std::string(name),
                                                 "' (known: reflection, transmission, both)"));
}

std::string FormatName(Format f) {
  switch (f) {
    case Format::kRgl:
      return "rgl";
    case Format::kMerl:
      return "merl";
    case Format::kKlems:
      return "klems";
    case Format::kCsv:
      return "csv";
    case Format::kRglRgb:
      return "rgl-rgb";
    case Format::kPbsdf:
      return "pbsdf";
  }
  return "?";
}

std::string FormatSummary(Format f) {
  switch (f) {
    case Format::kRgl:
      return "rgl: RGL .bsdf (Dupuy & Jakob 2018; Mitsuba 3 `measured`, pbrt-v4 measured BxDF): "
             "keeps the full spectrum at every bin and the incident-angle dependence; loses "
             "transmission and the back side (reflection only, front side: the format's limit), "
             "anything sharper than its 96 x 96 warped grid, and backscatter beyond the sampled "
             "thetas (continued from the largest). Isotropic when the database has one phi "
             "(one phi_i slice). rgl-rgb: the same with linear sRGB (D65) in place of the "
             "spectrum, for Mitsuba 3's RGB variants.";
    case Format::kMerl:
      return "merl: MERL binary (Matusik et al. 2003): keeps reflection as linear sRGB (CIE 1931, "
             "D65) on the 90 x 90 x 180 half/difference table; loses the spectrum, "
             "transmission, anisotropy (phi_h = 0 only) and the sampled range (directions "
             "beyond it use the nearest sampled theta).";
    case Format::kKlems:
      return "klems: Radiance / WINDOW6 BSDF XML, LBNL/Klems Full basis: keeps reflection and "
             "transmission as 145 x 145 patch averages in CIE Y (Visible), X and Z (as genBSDF "
             "+C, each normalised to its own white: a flat spectrum gives X = Y = Z) and Solar "
             "(the D65 mean of the visible bins), with the layers' thickness; the back blocks "
             "are the front ones by reciprocity (transmission) or assumption (reflection); "
             "loses the spectrum and everything finer than a patch (a specular peak is spread "
             "over its patch).";
    case Format::kCsv:
      return "csv: one row per incident direction, outgoing cell and bin with the BRDF/BTDF "
             "(gonio eval at the cell's centre), its standard error and the record's ratio: "
             "keeps everything at the sampled directions; loses nothing but the cell shapes.";
    case Format::kRglRgb:
      return "rgl-rgb: the rgl file with linear sRGB (CIE 1931, D65; a flat spectrum gives "
             "r = g = b) in place of the spectrum, for Mitsuba 3's RGB variants; loses the "
             "spectrum as well.";
    case Format::kPbsdf:
      return "pbsdf: Mitsuba 3's `measured_polarized` tensor file (Baek et al. 2020): keeps the "
             "Mueller pBRDF (1/sr, Stokes frames in the plane of reflection) of a polarimetric "
             "database (gonio run --polarimetric) on a phi_d x theta_d x theta_h grid "
             "(37 x 46 x 46) at five wavelengths spanning the bins (the plugin reads five); "
             "loses transmission, anisotropy and anything finer than the grid.";
  }
  return "";
}

int MinIncidentThetas(Format f) { return f == Format::kCsv ? 1 : 2; }

absl::Status Export(const storage::BrdfDatabase& db, const storage::BrdfQuery& query, Format f,
                    const Options& options, const std::string& path) {
  const std::vector<double> thetas = internal::SampledThetas(db.sphere);
  if (int(thetas.size()) < MinIncidentThetas(f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--format ", FormatName(f), " needs at least ", MinIncidentThetas(f),
        " sampled incident thetas (its readers interpolate over incident angle); the database has ",
        thetas.size(), " (", absl::StrJoin(thetas, ", "), "): run it with e.g. --theta 0,30,60"));
  }
  if (f == Format::kPbsdf && !query.polarimetric()) {
    return absl::InvalidArgumentError(
        "--format pbsdf needs a polarimetric database (Mueller matrices per record): the "
        "database has power only; trace it with gonio run --polarimetric");
  }
  const bool reflection_only =
      f == Format::kRgl || f == Format::kRglRgb || f == Format::kMerl || f == Format::kPbsdf;
  Side side = options.side;
  if (side == Side::kDefault) side = reflection_only ? Side::kReflection : Side::kBoth;
  if (reflection_only && side != Side::kReflection) {
    return absl::InvalidArgumentError(
        absl::StrCat("--side: the ", FormatName(f), " format holds reflection only (front side); ",
                     side == Side::kTransmission ? "transmission" : "both sides",
                     " cannot be written to it (use --format klems or csv for transmission)"));
  }
  const bool has_r = HasRecords(db.sphere, false), has_t = HasRecords(db.sphere, true);
  if (side == Side::kTransmission && !has_t) {
    return absl::InvalidArgumentError(
        "--side transmission: the database has no transmitted light (opaque backing?)");
  }
  if (side == Side::kReflection && !has_r) {
    return absl::InvalidArgumentError("--side reflection: the database has no reflected light");
  }
  const bool want_r = side != Side::kTransmission;
  const bool want_t = side != Side::kReflection && (side == Side::kTransmission || has_t);
  switch (f) {
    case Format::kRgl:
      return WriteRgl(db, query, options, path);
    case Format::kMerl:
      return WriteMerl(db, query, path);
    case Format::kKlems:
      return WriteKlems(db, query, want_r, want_t, options, path);
    case Format::kCsv:
      return WriteCsv(db, query, want_r, want_t, path);
    case Format::kPbsdf:
      return WritePbsdf(db, query, options, path);
    case Format::kRglRgb: {
      Options rgb = options;
      rgb.rgl_rgb = true;
      return WriteRgl(db, query, rgb, path);
    }
  }
  return absl::InternalError("unknown format");
}

}  // namespace gonio::exports
