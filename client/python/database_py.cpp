// gonio.Database: a BRDF database file read once, then queried through storage::BrdfQuery (the
// code behind `gonio eval`) over NumPy arrays of direction pairs, in parallel with the GIL
// released. The conversions of one pair are those of the CLI, so a pair given as angles gives the
// bits `gonio eval --in T,P --out T,P --json` prints.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "bindings.h"
#include "gonio/proto/material_io.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/vec3.h"

namespace gonio::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using gonio::Vec3;

// Unit vectors are accepted when their length is within this of 1 (float32 input rounds to 6e-8).
constexpr double kUnitTolerance = 1e-6;

// A batch of directions: (N, 3) unit vectors or (N, 2) angles (theta, phi) in degrees; a single
// direction may be given as shape (3,) or (2,).
struct Directions {
  Array array;
  const double* data = nullptr;
  size_t n = 0;
  int k = 0;
  bool single = false;
};

Directions ParseDirections(const char* name, const py::handle& obj) {
  Directions d;
  d.array = Array::ensure(obj);
  if (!d.array) {
    PyErr_Clear();
    throw py::value_error(absl::StrCat(name, ": expected an array of numbers"));
  }
  std::vector<std::string> shape;
  for (py::ssize_t i = 0; i < d.array.ndim(); ++i) shape.push_back(absl::StrCat(d.array.shape(i)));
  const std::string got = absl::StrCat("(", absl::StrJoin(shape, ", "), ")");
  if (d.array.ndim() == 1) {
    d.n = 1;
    d.k = int(d.array.shape(0));
    d.single = true;
  } else if (d.array.ndim() == 2) {
    d.n = size_t(d.array.shape(0));
    d.k = int(d.array.shape(1));
  }
  if ((d.array.ndim() != 1 && d.array.ndim() != 2) || (d.k != 2 && d.k != 3)) {
    throw py::value_error(absl::StrCat(name,
                                       ": expected shape (N, 3) unit vectors or (N, 2) angles "
                                       "(theta, phi) in degrees, got shape ",
                                       got));
  }
  d.data = d.array.data();
  return d;
}

// The number of pairs of two batches: equal sizes, or one of them a single direction.
size_t PairCount(const char* a_name, const Directions& a, const char* b_name, const Directions& b) {
  if (a.n == b.n || b.n == 1) return a.n;
  if (a.n == 1) return b.n;
  throw py::value_error(absl::StrCat(a_name, " and ", b_name, " hold ", a.n, " and ", b.n,
                                     " directions: give as many of each, or one of either"));
}

const double* Row(const Directions& d, size_t i) { return d.data + (d.n == 1 ? 0 : i) * d.k; }

// A direction as the query's incident direction: angles as given (the CLI's --in), a vector
// through AnglesOf (what BrdfQuery's Vec3 overloads do).
absl::StatusOr<proto::Direction> IncidentOf(const Directions& d, size_t i) {
  const double* r = Row(d, i);
  proto::Direction dir;
  if (d.k == 2) {
    if (!std::isfinite(r[0]) || !std::isfinite(r[1])) {
      return absl::InvalidArgumentError("theta and phi must be finite");
    }
    dir.set_theta_deg(r[0]);
    dir.set_phi_deg(r[1]);
    return dir;
  }
  const Vec3 v(r[0], r[1], r[2]);
  const double len = gonio::Length(v);
  if (!(std::abs(len - 1.0) <= kUnitTolerance)) {
    return absl::InvalidArgumentError(absl::StrCat("not a unit vector (length ", len, ")"));
  }
  return storage::AnglesOf(v);
}

// A direction as an outgoing vector: angles checked and converted as EvaluateBrdf does for the
// CLI's --out (theta in [0, 180], DirectionFromAngles), a vector as given.
absl::StatusOr<Vec3> OutgoingOf(const Directions& d, size_t i) {
  const double* r = Row(d, i);
  if (d.k == 2) {
    if (!(r[0] >= 0 && r[0] <= 180)) {
      return absl::InvalidArgumentError(absl::StrCat("theta must be in [0, 180], got ", r[0]));
    }
    if (!std::isfinite(r[1])) return absl::InvalidArgumentError("phi must be finite");
    return gonio::DirectionFromAngles(r[0], r[1]);
  }
  const Vec3 v(r[0], r[1], r[2]);
  const double len = gonio::Length(v);
  if (!(std::abs(len - 1.0) <= kUnitTolerance)) {
    return absl::InvalidArgumentError(absl::StrCat("not a unit vector (length ", len, ")"));
  }
  return v;
}

// The first failure of a parallel loop, by index, so the message does not depend on scheduling.
class FirstError {
 public:
  void Record(size_t index, absl::Status status) {
    std::lock_guard<std::mutex> lock(mu_);
    if (status_.ok() || index < index_) {
      index_ = index;
      status_ = std::move(status);
    }
  }
  // Raises (with the GIL held) naming the pair.
  void RaiseIfAny(const char* what) const {
    if (status_.ok()) return;
    ThrowStatus(
        absl::Status(status_.code(), absl::StrCat(what, "[", index_, "]: ", status_.message())));
  }

 private:
  std::mutex mu_;
  size_t index_ = 0;
  absl::Status status_;
};

// Runs body(i) for i in [0, n) on all cores (TBB) with the GIL released.
template <typename Body>
void ParallelFor(size_t n, const Body& body) {
  py::gil_scoped_release release;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i != r.end(); ++i) body(i);
                    });
}

py::dict EnergyDict(const proto::EnergyBalance& e) {
  auto vec = [](const google::protobuf::RepeatedField<double>& v) {
    return std::vector<double>(v.begin(), v.end());
  };
  py::dict d;
  d["reflected"] = vec(e.reflected());
  d["transmitted"] = vec(e.transmitted());
  d["absorbed"] = vec(e.absorbed());
  d["cut_off"] = vec(e.cut_off());
  d["lost"] = vec(e.lost());
  return d;
}

class Database {
 public:
  explicit Database(const std::string& path) : path_(path) {
    absl::Status status;
    {
      py::gil_scoped_release release;
      status = Load();
    }
    if (!status.ok()) ThrowStatus(status);
  }

  const std::string& path() const { return path_; }
  int bins() const { return query_->bins(); }

  py::array_t<double> wavelengths() const {
    const std::vector<double>& nm = query_->wavelength_nm();
    py::array_t<double> out(py::ssize_t(nm.size()));
    std::copy(nm.begin(), nm.end(), out.mutable_data());
    return out;
  }

  py::dict Info() const {
    const proto::BrdfSphere& sphere = db_.sphere;
    py::dict d;
    d["path"] = path_;
    d["bytes"] = info_.file_bytes;
    d["sha256"] = sha256_;
    d["format_version"] = info_.format_version;
    d["material"] = db_.material.name();
    d["description"] = db_.material.description();
    d["material_text"] = proto::MaterialToText(db_.material);
    py::dict plan;
    plan["theta_deg"] =
        std::vector<double>(db_.plan.theta_deg().begin(), db_.plan.theta_deg().end());
    plan["phi_deg"] = std::vector<double>(db_.plan.phi_deg().begin(), db_.plan.phi_deg().end());
    plan["rays"] = db_.plan.rays();
    plan["wavelengths"] = db_.plan.wavelengths();
    plan["min_nm"] = db_.plan.min_nm();
    plan["max_nm"] = db_.plan.max_nm();
    plan["seed"] = db_.plan.seed();
    d["plan"] = plan;
    d["wavelengths_nm"] = query_->wavelength_nm();
    d["min_nm"] = sphere.min_nm();
    d["max_nm"] = sphere.max_nm();
    py::list incident;
    for (const proto::IncidentSample& s : sphere.incident()) {
      py::dict i;
      i["theta_deg"] = s.incident().theta_deg();
      i["phi_deg"] = s.incident().phi_deg();
      i["rays"] = s.rays();
      i["records"] = s.records_size();
      i["energy"] = EnergyDict(s.energy());
      incident.append(i);
    }
    d["incident"] = incident;
    d["records"] = info_.records;
    d["reflected_records"] = info_.reflected_records;
    d["transmitted_records"] = info_.transmitted_records;
    d["cells"] = info_.cells;
    d["cells_per_level"] = info_.cells_per_level;
    d["records_per_level"] = info_.records_per_level;
    d["frame"] = info_.frame;
    d["min_theta_deg"] = query_->min_theta_deg();
    d["max_theta_deg"] = query_->max_theta_deg();
    return d;
  }

  // storage::InterpolatedAlbedo, the function behind `gonio albedo`.
  py::tuple Albedo(double theta, double phi) const {
    absl::StatusOr<storage::Albedo> a = storage::InterpolatedAlbedo(db_.sphere, theta, phi);
    if (!a.ok()) ThrowStatus(a.status());
    return py::make_tuple(ToArray(a->reflectance), ToArray(a->transmittance));
  }

  py::array_t<double> Eval(const py::handle& wi_obj, const py::handle& wo_obj) const {
    return EvalPairs("eval", wi_obj, wo_obj, {py::ssize_t(query_->bins())},
                     [&](const proto::Direction& in, const Vec3& o, double* value) {
                       return query_->Evaluate(in, o, value);
                     });
  }

  // BrdfQuery::EvaluateMueller (issue 32), what `gonio eval --mueller --json` prints: shape
  // (N, bins, 4, 4) in 1/sr, (bins, 4, 4) for one pair; frames of storage/mueller.h.
  py::array_t<double> EvalMueller(const py::handle& wi_obj, const py::handle& wo_obj) const {
    if (!query_->polarimetric()) {
      ThrowStatus(absl::FailedPreconditionError(
          "eval_mueller: the database holds no Mueller matrices (run it with --polarimetric)"));
    }
    return EvalPairs("eval_mueller", wi_obj, wo_obj, {py::ssize_t(query_->bins()), 4, 4},
                     [&](const proto::Direction& in, const Vec3& o, double* value) {
                       return query_->EvaluateMueller(in, o, value);
                     });
  }

  // The density in solid angle over wi with which Sample(wo, u) returns wi: the query looks out
  // from wo (reciprocity, paper 3.5), so this is BrdfQuery::Pdf(wo, wi).
  py::object Pdf(const py::handle& wi_obj, const py::handle& wo_obj) const {
    const Directions wi = ParseDirections("wi", wi_obj), wo = ParseDirections("wo", wo_obj);
    const size_t n = PairCount("wi", wi, "wo", wo);
    py::array_t<double> out = (wi.single && wo.single) ? py::array_t<double>(py::ssize_t(1))
                                                       : py::array_t<double>(py::ssize_t(n));
    double* pdf = out.mutable_data();
    FirstError error;
    const storage::BrdfQuery& q = *query_;
    ParallelFor(n, [&](size_t i) {
      absl::StatusOr<proto::Direction> view = IncidentOf(wo, i);
      if (!view.ok()) return error.Record(i, view.status());
      absl::StatusOr<Vec3> light = OutgoingOf(wi, i);
      if (!light.ok()) return error.Record(i, light.status());
      absl::StatusOr<double> p = q.Pdf(*view, *light);
      if (!p.ok()) return error.Record(i, p.status());
      pdf[i] = *p;
    });
    error.RaiseIfAny("pdf: pair");
    if (wi.single && wo.single) return py::float_(pdf[0]);
    return out;
  }

  // Directions wi drawn for each wo from u (N, 3) uniform numbers in [0, 1): BrdfQuery::Sample
  // looking out from wo. Returns (wi (N, 3), value (N, bins) = eval(wi, wo) by reciprocity for
  // reflection, pdf (N,) = pdf(wi, wo)); where no direction can be drawn (no light, or the
  // query's rare horizon rounding) wi and value are 0 and pdf is 0.
  py::tuple Sample(const py::handle& wo_obj, const py::handle& u_obj) const {
    const Directions wo = ParseDirections("wo", wo_obj);
    Array u = Array::ensure(u_obj);
    if (!u) {
      PyErr_Clear();
      throw py::value_error("u: expected an array of numbers");
    }
    const bool u_single = u.ndim() == 1;
    if (!((u.ndim() == 1 && u.shape(0) == 3) || (u.ndim() == 2 && u.shape(1) == 3))) {
      throw py::value_error("u: expected shape (N, 3) uniform numbers in [0, 1)");
    }
    const size_t nu = u_single ? 1 : size_t(u.shape(0));
    if (!(wo.n == nu || wo.n == 1 || nu == 1)) {
      throw py::value_error(absl::StrCat("wo and u hold ", wo.n, " and ", nu,
                                         " rows: give as many of each, or one of either"));
    }
    const size_t n = std::max(wo.n, nu);
    const size_t bins = size_t(query_->bins());
    const bool single = wo.single && u_single;
    py::array_t<double> dirs =
        single ? py::array_t<double>(3) : py::array_t<double>({py::ssize_t(n), py::ssize_t(3)});
    py::array_t<double> values = single ? py::array_t<double>(py::ssize_t(bins))
                                        : py::array_t<double>({py::ssize_t(n), py::ssize_t(bins)});
    py::array_t<double> pdfs(single ? 1 : py::ssize_t(n));
    double *d = dirs.mutable_data(), *v = values.mutable_data(), *p = pdfs.mutable_data();
    const double* ud = u.data();
    FirstError error;
    const storage::BrdfQuery& q = *query_;
    ParallelFor(n, [&](size_t i) {
      const double* ur = ud + (nu == 1 ? 0 : i) * 3;
      std::fill(d + 3 * i, d + 3 * i + 3, 0.0);
      std::fill(v + bins * i, v + bins * (i + 1), 0.0);
      p[i] = 0;
      for (int c = 0; c < 3; ++c) {
        if (!(ur[c] >= 0 && ur[c] < 1)) {
          return error.Record(
              i, absl::InvalidArgumentError(absl::StrCat("u must be in [0, 1), got ", ur[c])));
        }
      }
      absl::StatusOr<proto::Direction> view = IncidentOf(wo, i);
      if (!view.ok()) return error.Record(i, view.status());
      absl::StatusOr<storage::BrdfSample> s = q.Sample(*view, ur[0], ur[1], ur[2]);
      if (s.status().code() == absl::StatusCode::kNotFound) return;
      if (!s.ok()) return error.Record(i, s.status());
      d[3 * i] = s->direction.x;
      d[3 * i + 1] = s->direction.y;
      d[3 * i + 2] = s->direction.z;
      std::copy(s->value.begin(), s->value.end(), v + bins * i);
      p[i] = s->pdf;
    });
    error.RaiseIfAny("sample: row");
    if (single) return py::make_tuple(dirs, values, py::float_(p[0]));
    return py::make_tuple(dirs, values, pdfs);
  }

  // The same pairs as Eval, evaluated on one thread with no Python in the loop: the C++ figure
  // that the benchmark prints beside Eval's (tests/bench/python_eval_bench.py). (N, 2) angles
  // only; returns the seconds the loop took.
  double TimeSerialEval(const py::handle& wi_obj, const py::handle& wo_obj) const {
    const Directions wi = ParseDirections("wi", wi_obj), wo = ParseDirections("wo", wo_obj);
    const size_t n = PairCount("wi", wi, "wo", wo);
    std::vector<double> value(size_t(query_->bins()));
    py::gil_scoped_release release;
    const auto start = std::chrono::steady_clock::now();
    for (size_t i = 0; i < n; ++i) {
      absl::StatusOr<proto::Direction> in = IncidentOf(wi, i);
      absl::StatusOr<Vec3> o = OutgoingOf(wo, i);
      if (in.ok() && o.ok()) query_->Evaluate(*in, *o, value.data()).IgnoreError();
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  // eval and eval_mueller: the pairs of wi and wo (one each, or N of one and N or 1 of the
  // other) evaluated in parallel into an array of shape (N, *shape), or `shape` for one pair;
  // the first bad pair raises, naming `what` and its index.
  template <typename F>
  py::array_t<double> EvalPairs(const char* what, const py::handle& wi_obj,
                                const py::handle& wo_obj, std::vector<py::ssize_t> shape,
                                F evaluate) const {
    const Directions wi = ParseDirections("wi", wi_obj), wo = ParseDirections("wo", wo_obj);
    const size_t n = PairCount("wi", wi, "wo", wo);
    size_t per_pair = 1;
    for (py::ssize_t d : shape) per_pair *= size_t(d);
    if (!(wi.single && wo.single)) shape.insert(shape.begin(), py::ssize_t(n));
    py::array_t<double> out(shape);
    double* value = out.mutable_data();
    FirstError error;
    ParallelFor(n, [&](size_t i) {
      absl::StatusOr<proto::Direction> in = IncidentOf(wi, i);
      if (!in.ok()) return error.Record(i, in.status());
      absl::StatusOr<Vec3> o = OutgoingOf(wo, i);
      if (!o.ok()) return error.Record(i, o.status());
      if (absl::Status s = evaluate(*in, *o, value + i * per_pair); !s.ok()) error.Record(i, s);
    });
    error.RaiseIfAny(absl::StrCat(what, ": pair").c_str());
    return out;
  }

  static py::array_t<double> ToArray(const std::vector<double>& v) {
    py::array_t<double> out(py::ssize_t(v.size()));
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
  }

  absl::Status Load() {
    absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path_);
    if (!db.ok()) return db.status();
    db_ = *std::move(db);
    absl::StatusOr<storage::DatabaseInfo> info = storage::InspectBrdfDatabase(path_);
    if (!info.ok()) return info.status();
    info_ = *std::move(info);
    absl::StatusOr<std::string> sha = storage::FileSha256(path_);
    if (!sha.ok()) return sha.status();
    sha256_ = *std::move(sha);
    absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
        storage::BrdfQuery::Create(db_.sphere);
    if (!q.ok()) return q.status();
    query_ = *std::move(q);
    return absl::OkStatus();
  }

  std::string path_;
  storage::BrdfDatabase db_;
  storage::DatabaseInfo info_;
  std::string sha256_;
  std::shared_ptr<const storage::BrdfQuery> query_;
};

}  // namespace

void BindDatabase(py::module_& m) {
  py::class_<Database>(m, "Database", R"(A BRDF database file (gonio run / download), read once.

Directions are NumPy arrays of shape (N, 3) unit vectors in the surface frame, pointing away from
the surface (z < 0: transmitted), or (N, 2) angles (theta, phi) in degrees; a single direction
may be given as shape (3,) or (2,). One of wi / wo may be a single direction for a batch of the
other. The loops release the GIL and run on all cores.)")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def_property_readonly("path", &Database::path)
      .def_property_readonly("bins", &Database::bins)
      .def_property_readonly("wavelengths", &Database::wavelengths,
                             "bin centres in nm (a NumPy array)")
      .def("info", &Database::Info,
           "what `gonio info --json` prints, as a dict (material, plan, wavelengths_nm, "
           "incident, cells, ...)")
      .def("albedo", &Database::Albedo, py::arg("theta"), py::arg("phi") = 0.0,
           "(reflectance, transmittance) spectra at incident (theta, phi) degrees, as "
           "`gonio albedo --json`")
      .def("eval", &Database::Eval, py::arg("wi"), py::arg("wo"),
           "BRDF/BTDF f(wi, wo) in 1/sr, shape (N, bins), as `gonio eval --in wi --out wo`")
      .def("eval_mueller", &Database::EvalMueller, py::arg("wi"), py::arg("wo"),
           "Mueller BRDF in 1/sr, shape (N, bins, 4, 4), as `gonio eval --mueller` (a database "
           "run with --polarimetric)")
      .def("pdf", &Database::Pdf, py::arg("wi"), py::arg("wo"),
           "density in solid angle with which sample(wo, u) returns wi, shape (N,)")
      .def("sample", &Database::Sample, py::arg("wo"), py::arg("u"),
           "(wi (N, 3), value (N, bins), pdf (N,)) drawn looking out from wo with u (N, 3) in "
           "[0, 1); rows where nothing can be drawn have pdf 0")
      .def("_time_serial_eval", &Database::TimeSerialEval, py::arg("wi"), py::arg("wo"));
}

}  // namespace gonio::python
