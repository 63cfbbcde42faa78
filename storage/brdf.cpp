#include "gonio/storage/brdf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/sphere.h"

namespace gonio::storage {
namespace {

constexpr double kMergeAngleTolDeg = 1e-9;
constexpr double kFindAngleTolDeg = 1e-6;

// |a - b| modulo 360, in [0, 180].
double AzimuthDistance(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

bool SameDirection(double theta_a, double phi_a, double theta_b, double phi_b, double tol) {
  if (!(std::abs(theta_a - theta_b) <= tol)) return false;
  return std::abs(theta_a) <= tol || AzimuthDistance(phi_a, phi_b) <= tol;
}

std::string DirText(const proto::Direction& d) {
  return absl::StrCat("(", d.theta_deg(), ", ", d.phi_deg(), ")");
}

bool RecordLess(const proto::CellRecord& x, const proto::CellRecord& y) {
  return std::make_tuple(x.transmitted(), x.key()) < std::make_tuple(y.transmitted(), y.key());
}

// Puts a tree's records in canonical order and checks they are leaves of one partition: no cell
// twice and none inside another of the same flag, so a direction finds at most one record.
absl::Status CanonicalRecords(const std::string& field, size_t bins,
                              google::protobuf::RepeatedPtrField<proto::CellRecord>* records) {
  for (int j = 0; j < records->size(); ++j) {
    const proto::CellRecord& r = records->Get(j);
    if (size_t(r.ratio_size()) != bins) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", j, "].ratio: has ",
                                                     r.ratio_size(), " values, the plan has ",
                                                     bins, " wavelength bins"));
    }
    if (r.variance_size() != 0 && size_t(r.variance_size()) != bins) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", j, "].variance: has ",
                                                     r.variance_size(), " values, the plan has ",
                                                     bins, " wavelength bins"));
    }
    if (KeyLevel(r.key()) > kMaxLevel) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, "[", j, "].key: level ", KeyLevel(r.key()), " is above ", kMaxLevel));
    }
  }
  std::stable_sort(records->begin(), records->end(), RecordLess);
  std::array<std::unordered_set<CellKey>, 2> cells;
  for (const proto::CellRecord& r : *records) {
    if (!cells[r.transmitted()].insert(r.key()).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ": cell ", r.key(), " appears twice (transmitted=",
                       r.transmitted(), ")"));
    }
  }
  for (const proto::CellRecord& r : *records) {
    for (CellKey k = r.key(); KeyLevel(k) > 0;) {
      k = ParentKey(k);
      if (cells[r.transmitted()].count(k)) {
        return absl::InvalidArgumentError(absl::StrCat(field, ": cell ", r.key(),
                                                       " lies inside cell ", k, " (transmitted=",
                                                       r.transmitted(), ")"));
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<proto::BrdfSphere> MergeCaptureTrees(const proto::SamplingPlan& plan_in,
                                                    std::vector<proto::CaptureTree> trees) {
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);

  std::vector<int> slot(dirs.size(), -1);
  for (size_t i = 0; i < trees.size(); ++i) {
    const proto::CaptureTree& t = trees[i];
    const std::string field = absl::StrCat("trees[", i, "]");
    const uint32_t task = t.task_index();
    if (task >= dirs.size()) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".task_index: ", task,
                                                     " is out of range, the plan has ",
                                                     dirs.size(), " incident directions"));
    }
    if (slot[task] >= 0) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".task_index: task ", task,
                                                     " already given by trees[", slot[task],
                                                     "]"));
    }
    slot[task] = int(i);
    const proto::Direction& want = dirs[task];
    if (!SameDirection(t.incident().theta_deg(), t.incident().phi_deg(), want.theta_deg(),
                       want.phi_deg(), kMergeAngleTolDeg)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".incident: ", DirText(t.incident()),
                                                     " is not task ", task, "'s direction ",
                                                     DirText(want)));
    }
    if (t.wavelength_nm_size() != 0) {
      bool same = size_t(t.wavelength_nm_size()) == bins.size();
      for (size_t b = 0; same && b < bins.size(); ++b) {
        same = std::abs(t.wavelength_nm(int(b)) - bins[b].center_nm) <= 1e-9;
      }
      if (!same) {
        return absl::InvalidArgumentError(absl::StrCat(
            field, ".wavelength_nm: not the plan's ", bins.size(), " bin centres"));
      }
    }
    absl::Status s = CanonicalRecords(absl::StrCat(field, ".records"), bins.size(),
                                      trees[i].mutable_records());
    if (!s.ok()) return s;
  }
  for (size_t task = 0; task < dirs.size(); ++task) {
    if (slot[task] < 0) {
      return absl::InvalidArgumentError(absl::StrCat("trees: no tree for task ", task,
                                                     " (incident ", DirText(dirs[task]), ")"));
    }
  }

  proto::BrdfSphere sphere;
  for (const proto::WavelengthBin& b : bins) sphere.add_wavelength_nm(b.center_nm);
  sphere.set_min_nm(plan.min_nm());
  sphere.set_max_nm(plan.max_nm());
  for (size_t task = 0; task < dirs.size(); ++task) {
    proto::CaptureTree& t = trees[slot[task]];
    proto::IncidentSample* inc = sphere.add_incident();
    *inc->mutable_incident() = dirs[task];
    inc->set_rays(t.rays());
    *inc->mutable_energy() = std::move(*t.mutable_energy());
    inc->mutable_records()->Swap(t.mutable_records());
  }
  return sphere;
}

absl::StatusOr<int> FindIncident(const proto::BrdfSphere& sphere, double theta_deg,
                                 double phi_deg) {
  for (int i = 0; i < sphere.incident_size(); ++i) {
    const proto::Direction& d = sphere.incident(i).incident();
    if (SameDirection(d.theta_deg(), d.phi_deg(), theta_deg, phi_deg, kFindAngleTolDeg)) {
      return i;
    }
  }
  std::string sampled;
  for (int i = 0; i < sphere.incident_size(); ++i) {
    absl::StrAppend(&sampled, i ? ", " : "", DirText(sphere.incident(i).incident()));
  }
  return absl::NotFoundError(absl::StrCat("incident direction (", theta_deg, ", ", phi_deg,
                                          ") was not sampled; sampled (theta, phi): ",
                                          sampled.empty() ? "none" : sampled));
}

absl::StatusOr<Albedo> ComputeAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                     double phi_deg) {
  absl::StatusOr<int> i = FindIncident(sphere, theta_deg, phi_deg);
  if (!i.ok()) return i.status();
  const size_t bins = sphere.wavelength_nm_size();
  Albedo a;
  a.wavelength_nm.assign(sphere.wavelength_nm().begin(), sphere.wavelength_nm().end());
  a.reflectance.assign(bins, 0.0);
  a.transmittance.assign(bins, 0.0);
  for (const proto::CellRecord& r : sphere.incident(*i).records()) {
    std::vector<double>& sum = r.transmitted() ? a.transmittance : a.reflectance;
    for (size_t b = 0; b < bins && b < size_t(r.ratio_size()); ++b) sum[b] += r.ratio(int(b));
  }
  return a;
}

// Eq. 9 with dw_k cos(theta_k) taken exactly, as the projected solid angle of cell k: the
// record's ratio spread uniformly in radiance over the cell. This is the cell-average BRDF; it
// agrees with the cell-centre form to second order in the cell size.
absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in,
                                                 const proto::Direction& out) {
  absl::StatusOr<int> i = FindIncident(sphere, in.theta_deg(), in.phi_deg());
  if (!i.ok()) return i.status();
  if (!(out.theta_deg() >= 0 && out.theta_deg() <= 180)) {
    return absl::InvalidArgumentError(
        absl::StrCat("out.theta_deg: must be in [0, 180], got ", out.theta_deg()));
  }
  if (!std::isfinite(out.phi_deg())) {
    return absl::InvalidArgumentError(
        absl::StrCat("out.phi_deg: must be finite, got ", out.phi_deg()));
  }
  const Vec3 d = DirectionFromAngles(out.theta_deg(), out.phi_deg());
  // Decided by the vector, so that the flag and the cell the direction falls in agree.
  const bool transmitted = d.z < 0;
  std::vector<double> value(sphere.wavelength_nm_size(), 0.0);

  // The cell holding d at every level down to the deepest record, from one descent; a record
  // matches if its key is the one at its own level. The records of one flag do not overlap
  // (checked by the merge), so the first match is the only one.
  const auto& records = sphere.incident(*i).records();
  int deepest = -1;
  for (const proto::CellRecord& r : records) {
    if (r.transmitted() == transmitted) deepest = std::max(deepest, KeyLevel(r.key()));
  }
  if (deepest < 0) return value;
  deepest = std::min(deepest, kMaxLevel);
  std::array<CellKey, kMaxLevel + 1> located;
  located[deepest] = LocateCell(d, deepest);
  for (int l = deepest; l > 0; --l) located[l - 1] = ParentKey(located[l]);
  for (const proto::CellRecord& r : records) {
    if (r.transmitted() != transmitted || KeyLevel(r.key()) > deepest) continue;
    if (located[KeyLevel(r.key())] != r.key()) continue;
    const double projected = CellProjectedSolidAngle(r.key());
    if (!(projected > 0)) break;
    for (size_t b = 0; b < value.size() && b < size_t(r.ratio_size()); ++b) {
      value[b] = r.ratio(int(b)) / projected;
    }
    break;
  }
  return value;
}

}  // namespace gonio::storage
