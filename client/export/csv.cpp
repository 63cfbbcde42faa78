// The CSV writer: one row per sampled incident direction, outgoing cell (record) and wavelength
// bin. The outgoing direction is the cell's centre taken back to the surface frame (the inverse
// of Tr / Tt, paper 3.3); brdf_per_sr is storage::BrdfQuery::Evaluate there (= `gonio eval`);
// stderr_per_sr is the record's Monte Carlo standard error sqrt(variance) of its ratio over the
// cell's projected solid angle at its centre (eq. 9: f = ratio / (dw cos theta)). Cells whose
// centre lies past the horizon of their side are left out (their light is in the clipped part
// of the cell, which the neighbouring rows' directions see).
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "export.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"

namespace gonio::exports {

absl::Status WriteCsv(const storage::BrdfDatabase& db, const storage::BrdfQuery& query,
                      bool reflection, bool transmission, const std::string& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat(path, ": cannot open for writing"));
  out << "theta_i_deg,phi_i_deg,side,cell_key,cell_level,theta_o_deg,phi_o_deg,wavelength_nm,"
         "brdf_per_sr,stderr_per_sr,ratio,ray_count\n";
  const proto::BrdfSphere& sphere = db.sphere;
  const int bins = query.bins();
  std::vector<double> f(bins);
  std::string line;
  for (const proto::IncidentSample& s : sphere.incident()) {
    storage::CaptureFrame frame;
    frame.theta_deg = s.incident().theta_deg();
    frame.phi_deg = s.incident().phi_deg();
    frame.n_ambient = sphere.ambient_index() > 0 ? sphere.ambient_index() : 1.0;
    frame.n_backing = sphere.backing_index() > 0 ? sphere.backing_index() : frame.n_ambient;
    frame.specular = s.frame() == proto::CELL_FRAME_SPECULAR;
    for (const proto::CellRecord& r : s.records()) {
      if (r.transmitted() ? !transmission : !reflection) continue;
      const Vec3 dir =
          frame.ExitTransform(r.transmitted()).ApplyInverse(storage::CellCenter(r.key()));
      if (r.transmitted() ? dir.z >= 0 : dir.z <= 0) continue;
      if (absl::Status st = query.Evaluate(s.incident(), dir, f.data()); !st.ok()) return st;
      const proto::Direction o = storage::AnglesOf(dir);
      const double projected = storage::CellSolidAngle(r.key()) * std::abs(dir.z);
      for (int b = 0; b < bins; ++b) {
        const double var = b < r.variance_size() ? r.variance(b) : 0.0;
        line.clear();
        absl::StrAppendFormat(&line, "%.10g,%.10g,%s,%u,%d,%.10g,%.10g,%.10g,%.10g,%.6g,%.10g,%u\n",
                              s.incident().theta_deg(), s.incident().phi_deg(),
                              r.transmitted() ? "transmission" : "reflection", r.key(),
                              storage::KeyLevel(r.key()), o.theta_deg(), o.phi_deg(),
                              query.wavelength_nm()[b], f[b],
                              std::sqrt(std::max(0.0, var)) / projected,
                              b < r.ratio_size() ? r.ratio(b) : 0.0, r.ray_count());
        out << line;
      }
    }
  }
  out.close();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace gonio::exports
