#include "gonio/storage/brdf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "interpolation.h"
#include "query_index.h"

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
                              google::protobuf::RepeatedPtrField<proto::CellRecord>* records,
                              proto::CellFrame* frame) {
  *frame = records->empty() ? proto::CELL_FRAME_SURFACE : records->Get(0).frame();
  for (int j = 0; j < records->size(); ++j) {
    const proto::CellRecord& r = records->Get(j);
    if (r.frame() != *frame) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, "[", j, "].frame: ", proto::CellFrame_Name(r.frame()), ", but records[0] is ",
          proto::CellFrame_Name(*frame), "; one tree has one frame"));
    }
    if (size_t(r.ratio_size()) != bins) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", j, "].ratio: has ", r.ratio_size(),
                                                     " values, the plan has ", bins,
                                                     " wavelength bins"));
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
  for (proto::CellRecord& r : *records) r.clear_frame();  // IncidentSample.frame holds it
  std::stable_sort(records->begin(), records->end(), RecordLess);
  std::array<std::unordered_set<CellKey>, 2> cells;
  for (const proto::CellRecord& r : *records) {
    if (!cells[r.transmitted()].insert(r.key()).second) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": cell ", r.key(), " appears twice (transmitted=", r.transmitted(), ")"));
    }
  }
  for (const proto::CellRecord& r : *records) {
    for (CellKey k = r.key(); KeyLevel(k) > 0;) {
      k = ParentKey(k);
      if (cells[r.transmitted()].count(k)) {
        return absl::InvalidArgumentError(absl::StrCat(field, ": cell ", r.key(),
                                                       " lies inside cell ", k,
                                                       " (transmitted=", r.transmitted(), ")"));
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
  std::vector<proto::CellFrame> frames(dirs.size(), proto::CELL_FRAME_SURFACE);
  for (size_t i = 0; i < trees.size(); ++i) {
    const proto::CaptureTree& t = trees[i];
    const std::string field = absl::StrCat("trees[", i, "]");
    const uint32_t task = t.task_index();
    if (task >= dirs.size()) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".task_index: ", task,
                                                     " is out of range, the plan has ", dirs.size(),
                                                     " incident directions"));
    }
    if (slot[task] >= 0) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".task_index: task ", task,
                                                     " already given by trees[", slot[task], "]"));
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
        return absl::InvalidArgumentError(
            absl::StrCat(field, ".wavelength_nm: not the plan's ", bins.size(), " bin centres"));
      }
    }
    absl::Status s = CanonicalRecords(absl::StrCat(field, ".records"), bins.size(),
                                      trees[i].mutable_records(), &frames[task]);
    if (!s.ok()) return s;
  }
  for (size_t task = 0; task < dirs.size(); ++task) {
    if (slot[task] < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("trees: no tree for task ", task, " (incident ", DirText(dirs[task]), ")"));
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
    inc->set_frame(frames[task]);
  }
  return sphere;
}

absl::Status CheckCaptureTree(const proto::SamplingPlan& plan_in, uint32_t task_index,
                              const proto::CaptureTree& tree) {
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  // One direction, not the job's list (issue 27: building it made each completion cost the
  // size of its job).
  const uint64_t ndirs = proto::IncidentDirectionCount(plan);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  auto bad = [](const std::string& field, const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
  };
  if (task_index >= ndirs) {
    return bad("task_index", absl::StrCat(task_index, " is out of range, the plan has ", ndirs,
                                          " incident directions"));
  }
  if (tree.task_index() != task_index) {
    return bad("task_index", absl::StrCat("result is for task ", tree.task_index(),
                                          ", the lease is for task ", task_index));
  }
  const proto::Direction want = proto::IncidentDirection(plan, task_index);
  if (!SameDirection(tree.incident().theta_deg(), tree.incident().phi_deg(), want.theta_deg(),
                     want.phi_deg(), kMergeAngleTolDeg)) {
    return bad("incident", absl::StrCat(DirText(tree.incident()), " is not task ", task_index,
                                        "'s direction ", DirText(want)));
  }
  if (plan.target_error() > 0) {  // issue 31: rounds of whole kTargetErrorRoundRays
    const uint64_t first = proto::TargetErrorRays(plan, 0),
                   limit = proto::TargetErrorRays(plan, proto::kTargetErrorMaxDoublings);
    if (tree.rays() < first || tree.rays() > limit ||
        tree.rays() % proto::kTargetErrorRoundRays != 0) {
      return bad("rays", absl::StrCat(tree.rays(), " is no round of the plan's target error (",
                                      "a multiple of ", proto::kTargetErrorRoundRays, " from ",
                                      first, " to ", limit, ")"));
    }
  } else if (tree.rays() != plan.rays()) {
    return bad("rays", absl::StrCat(tree.rays(), ", the plan traces ", plan.rays()));
  }
  if (size_t(tree.wavelength_nm_size()) != bins.size()) {
    return bad("wavelength_nm",
               absl::StrCat(tree.wavelength_nm_size(), " bins, the plan has ", bins.size()));
  }
  for (size_t b = 0; b < bins.size(); ++b) {
    if (!(std::abs(tree.wavelength_nm(int(b)) - bins[b].center_nm) <= 1e-9)) {
      return bad(absl::StrCat("wavelength_nm[", b, "]"),
                 absl::StrCat(tree.wavelength_nm(int(b)), " is not the plan's bin centre ",
                              bins[b].center_nm));
    }
  }
  // Keys: the bits below the level's path must be clear, or two keys name one cell.
  std::vector<std::array<double, 2>> sums(bins.size(), {0.0, 0.0});
  for (int j = 0; j < tree.records_size(); ++j) {
    const proto::CellRecord& r = tree.records(j);
    const std::string f = absl::StrCat("records[", j, "]");
    const int level = KeyLevel(r.key());
    if (level > kMaxLevel) {
      return bad(f + ".key", absl::StrCat("level ", level, " is above ", kMaxLevel));
    }
    const uint64_t path_mask = level == 0 ? 0 : ((uint64_t(1) << (2 * level)) - 1);
    if ((r.key() & ((uint64_t(1) << 56) - 1) & ~path_mask) != 0) {
      return bad(f + ".key",
                 absl::StrCat(r.key(), " has bits set below its level-", level, " path"));
    }
    if (r.ray_count() < 1) return bad(f + ".ray_count", "a record needs at least one ray");
    if (size_t(r.ratio_size()) != bins.size()) {
      return bad(f + ".ratio", absl::StrCat(r.ratio_size(), " values, the plan has ", bins.size(),
                                            " wavelength bins"));
    }
    for (int b = 0; b < r.ratio_size(); ++b) {
      const double v = r.ratio(b);
      if (!(std::isfinite(v) && v >= 0.0 && v <= kMaxPlausibleRatio)) {
        return bad(absl::StrCat(f, ".ratio[", b, "]"),
                   absl::StrCat(v, " is outside [0, ", kMaxPlausibleRatio, "]"));
      }
      sums[b][r.transmitted()] += v;
    }
    if ((r.mueller_size() != 0 && size_t(r.mueller_size()) != 16 * bins.size()) ||
        r.mueller_variance_size() != r.mueller_size()) {
      return bad(f + ".mueller",
                 absl::StrCat(r.mueller_size(), "/", r.mueller_variance_size(),
                              " values (mueller/mueller_variance), not 16 per bin"));
    }
    for (int k = 0; k < r.mueller_size(); ++k) {
      if (!std::isfinite(r.mueller(k)) || !(r.mueller_variance(k) >= 0.0) ||
          !std::isfinite(r.mueller_variance(k))) {
        return bad(absl::StrCat(f, ".mueller[", k, "]"), "not finite");
      }
    }
    for (int b = 0; b < r.variance_size(); ++b) {
      if (!(std::isfinite(r.variance(b)) && r.variance(b) >= 0.0 &&
            r.variance(b) <= kMaxPlausibleVariance)) {
        return bad(
            absl::StrCat(f, ".variance[", b, "]"),
            absl::StrCat(r.variance(b), " is not a variance in [0, ", kMaxPlausibleVariance, "]"));
      }
    }
  }
  // The energy ledger (DESIGN.md: energy balance is reported, not assumed).
  const proto::EnergyBalance& e = tree.energy();
  const std::array<std::pair<const char*, const google::protobuf::RepeatedField<double>*>, 5> parts{
      {{"reflected", &e.reflected()},
       {"transmitted", &e.transmitted()},
       {"absorbed", &e.absorbed()},
       {"cut_off", &e.cut_off()},
       {"lost", &e.lost()}}};
  for (const auto& [name, values] : parts) {
    if (size_t(values->size()) != bins.size()) {
      return bad(absl::StrCat("energy.", name),
                 absl::StrCat(values->size(), " values, the plan has ", bins.size(), " bins"));
    }
  }
  for (size_t b = 0; b < bins.size(); ++b) {
    double total = 0.0;
    for (const auto& [name, values] : parts) {
      const double v = values->Get(int(b));
      if (!(std::isfinite(v) && v >= -kLedgerTolerance && v <= 1.0 + kLedgerTolerance)) {
        return bad(absl::StrCat("energy.", name, "[", b, "]"),
                   absl::StrCat(v, " is not a fraction of the incident power"));
      }
      total += v;
    }
    if (!(std::abs(total - 1.0) <= kLedgerTolerance)) {
      return bad(absl::StrCat("energy[", b, "]"),
                 absl::StrCat("the ledger sums to ", total, ", not 1"));
    }
    for (int flag = 0; flag < 2; ++flag) {
      const double ledger = flag ? e.transmitted(int(b)) : e.reflected(int(b));
      if (!(std::abs(sums[b][flag] - ledger) <= kLedgerTolerance * std::max(1.0, ledger))) {
        return bad(absl::StrCat("records.ratio[", b, "]"),
                   absl::StrCat(flag ? "transmitted" : "reflected", " ratios sum to ",
                                sums[b][flag], ", the energy ledger says ", ledger));
      }
    }
  }
  // Last, the merge's own checks on a copy: no cell twice or nested, one frame.
  google::protobuf::RepeatedPtrField<proto::CellRecord> records = tree.records();
  proto::CellFrame frame;
  return CanonicalRecords("records", bins.size(), &records, &frame);
}

absl::StatusOr<proto::BrdfSphere> MergeCaptureTrees(const proto::Material& material,
                                                    const proto::SamplingPlan& plan,
                                                    std::vector<proto::CaptureTree> trees) {
  absl::StatusOr<proto::BrdfSphere> sphere = MergeCaptureTrees(plan, std::move(trees));
  if (!sphere.ok()) return sphere;
  const CaptureFrame f = CaptureFrameFor(material, proto::Direction());
  sphere->set_ambient_index(f.n_ambient);
  sphere->set_backing_index(f.n_backing);
  sphere->set_orientation(proto::OrientationOf(material, plan));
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
  return absl::NotFoundError(absl::StrCat(
      "incident direction (", theta_deg, ", ", phi_deg,
      ") was not sampled; sampled (theta, phi): ", sampled.empty() ? "none" : sampled));
}

absl::StatusOr<Albedo> ComputeAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                     double phi_deg) {
  // The weights of BrdfQuery (the same IncidentGrid), without building its index: the albedo
  // needs no transform, so it works on spheres whose Tt indices are unknown.
  absl::StatusOr<internal::IncidentGrid> grid = internal::IncidentGrid::Create(sphere);
  if (!grid.ok()) return grid.status();
  absl::StatusOr<internal::Bracket> q = grid->Locate(theta_deg, phi_deg);
  if (!q.ok()) return q.status();
  const size_t bins = sphere.wavelength_nm_size();
  Albedo a;
  a.wavelength_nm.assign(sphere.wavelength_nm().begin(), sphere.wavelength_nm().end());
  a.reflectance.assign(bins, 0.0);
  a.transmittance.assign(bins, 0.0);
  std::vector<double> r, t;
  for (const internal::BracketEntry& e : q->entries) {
    internal::RatioSums(sphere.incident(e.incident), bins, &r, &t);
    for (size_t b = 0; b < bins; ++b) {
      a.reflectance[b] += e.weight * r[b];
      a.transmittance[b] += e.weight * t[b];
    }
  }
  return a;
}

absl::StatusOr<Albedo> InterpolatedAlbedo(const proto::BrdfSphere& sphere, double theta_deg,
                                          double phi_deg) {
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = internal::CachedQuery(sphere);
  if (!q.ok()) return ComputeAlbedo(sphere, theta_deg, phi_deg);
  proto::Direction in;
  in.set_theta_deg(theta_deg);
  in.set_phi_deg(phi_deg);
  return (*q)->AlbedoAt(in);
}

absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in,
                                                 const proto::Direction& out) {
  if (!(out.theta_deg() >= 0 && out.theta_deg() <= 180)) {
    return absl::InvalidArgumentError(
        absl::StrCat("out.theta_deg: must be in [0, 180], got ", out.theta_deg()));
  }
  if (!std::isfinite(out.phi_deg())) {
    return absl::InvalidArgumentError(
        absl::StrCat("out.phi_deg: must be finite, got ", out.phi_deg()));
  }
  return EvaluateBrdf(sphere, in, DirectionFromAngles(out.theta_deg(), out.phi_deg()));
}

absl::StatusOr<std::vector<double>> EvaluateBrdf(const proto::BrdfSphere& sphere,
                                                 const proto::Direction& in, const Vec3& out) {
  // One implementation: BrdfQuery's, on an index cached for this sphere.
  absl::StatusOr<internal::IncidentGrid> grid = internal::IncidentGrid::Create(sphere);
  if (!grid.ok()) return grid.status();
  absl::Status range = grid->Locate(in.theta_deg(), in.phi_deg()).status();
  if (!range.ok()) return range;
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = internal::CachedQuery(sphere);
  if (!q.ok()) return q.status();
  std::vector<double> value(sphere.wavelength_nm_size(), 0.0);
  absl::Status s = (*q)->Evaluate(in, out, value.data());
  if (!s.ok()) return s;
  return value;
}

}  // namespace gonio::storage
