#include "gonio/design/design.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>

#include "Eigen/QR"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "gonio/storage/brdf.h"

namespace gonio::design {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

absl::StatusOr<Variable> ParseVary(const std::string& spec) {
  auto bad = [&spec](absl::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("--vary '", spec, "': ", what));
  };
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) return bad("expected FIELD=LO:HI");
  Variable v;
  v.field = spec.substr(0, eq);
  const std::string range = spec.substr(eq + 1);
  const size_t colon = range.find(':');
  if (colon == std::string::npos) return bad("expected LO:HI after '='");
  if (!absl::SimpleAtod(range.substr(0, colon), &v.lo) ||
      !absl::SimpleAtod(range.substr(colon + 1), &v.hi) || !std::isfinite(v.lo) ||
      !std::isfinite(v.hi)) {
    return bad("LO and HI must be numbers");
  }
  if (!(v.lo < v.hi)) return bad("an empty range: LO must be below HI");
  return v;
}

absl::StatusOr<double> BrdfDistance(const storage::BrdfQuery& a, const storage::BrdfQuery& t) {
  if (a.bins() != t.bins()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the databases have ", a.bins(), " and ", t.bins(), " bins"));
  }
  double albedo_sum = 0, brdf_sum = 0;
  int64_t albedo_n = 0, brdf_n = 0;
  std::vector<double> fa(a.bins()), ft(t.bins());
  for (const proto::IncidentSample& s : t.sphere().incident()) {
    const proto::Direction& in = s.incident();
    if (!storage::FindIncident(a.sphere(), in.theta_deg(), in.phi_deg()).ok()) {
      return absl::FailedPreconditionError(absl::StrCat("no sampled incident direction (",
                                                        in.theta_deg(), ", ", in.phi_deg(),
                                                        ") of the target"));
    }
    absl::StatusOr<storage::Albedo> aa = a.AlbedoAt(in), at = t.AlbedoAt(in);
    if (!aa.ok()) return aa.status();
    if (!at.ok()) return at.status();
    for (int b = 0; b < a.bins(); ++b) {
      const double dr = aa->reflectance[b] - at->reflectance[b];
      const double dt = aa->transmittance[b] - at->transmittance[b];
      albedo_sum += dr * dr + dt * dt;
      albedo_n += 2;
    }
    // pi f over the plane of incidence: polar angle p from -85 (the source's side) to 85 (the
    // mirror's), skipping the mirror's own +-2.5 degrees.
    const double phi = in.phi_deg() * kPi / 180;
    for (int p = -85; p <= 85; p += 5) {
      if (std::abs(p - in.theta_deg()) < 2.5) continue;
      const double r = p * kPi / 180;
      // Positive p lies opposite the source (phi + 180).
      const Vec3 out(-std::sin(r) * std::cos(phi), -std::sin(r) * std::sin(phi), std::cos(r));
      if (!a.Evaluate(in, out, fa.data()).ok() || !t.Evaluate(in, out, ft.data()).ok()) continue;
      for (int b = 0; b < a.bins(); ++b) {
        const double d = kPi * (fa[b] - ft[b]);
        brdf_sum += d * d;
        ++brdf_n;
      }
    }
  }
  double r = albedo_n > 0 ? std::sqrt(albedo_sum / albedo_n) : 0.0;
  if (brdf_n > 0) r += std::sqrt(brdf_sum / brdf_n);
  return r;
}

absl::StatusOr<ReadingsResidual> ReadingsDistance(const instruments::Readings& a,
                                                  const instruments::Readings& target) {
  ReadingsResidual r;
  if (target.multiangle) {
    if (!a.multiangle) return absl::FailedPreconditionError("no multi-angle readings to compare");
    double sum = 0;
    const instruments::MultiAngle& t = *target.multiangle;
    for (size_t i = 0; i < t.aspecular_deg.size(); ++i) {
      const auto& asp = a.multiangle->aspecular_deg;
      const auto it = std::find(asp.begin(), asp.end(), t.aspecular_deg[i]);
      if (it == asp.end()) {
        return absl::FailedPreconditionError(
            absl::StrCat("no reading at aspecular ", t.aspecular_deg[i], " degrees"));
      }
      const double d = client::DeltaE2000(a.multiangle->lab[size_t(it - asp.begin())], t.lab[i]);
      sum += d * d;
    }
    r.colour = std::sqrt(sum / double(t.aspecular_deg.size()));
  }
  for (const auto& [angle, gu] : target.gloss) {
    const auto it = a.gloss.find(angle);
    if (it == a.gloss.end()) {
      return absl::FailedPreconditionError(absl::StrCat("no gloss reading at ", angle, " degrees"));
    }
    r.gloss += std::abs(it->second - gu) / kGlossUnitsPerDeltaE;
  }
  // Haze units are on the gloss scale (100 times a ratio to the same standard): the same weight.
  if (target.haze && a.haze) {
    r.gloss += std::abs(a.haze->e430_20 - target.haze->e430_20) / kGlossUnitsPerDeltaE;
  }
  return r;
}

absl::StatusOr<DesignResult> Minimise(const std::vector<Variable>& variables,
                                      const Objective& objective, const DesignOptions& options) {
  return Minimise(variables,
                  BatchObjective([&objective](const std::vector<std::vector<double>>& xs)
                                     -> absl::StatusOr<std::vector<double>> {
                    std::vector<double> values;
                    for (const std::vector<double>& x : xs) {
                      absl::StatusOr<double> v = objective(x);
                      if (!v.ok()) return v.status();
                      values.push_back(*v);
                    }
                    return values;
                  }),
                  options);
}

absl::StatusOr<DesignResult> Minimise(const std::vector<Variable>& variables,
                                      const BatchObjective& objective,
                                      const DesignOptions& options) {
  const size_t n = variables.size();
  if (n == 0) return absl::InvalidArgumentError("--vary: give at least one FIELD=LO:HI");
  const int g = std::max(2, options.grid_points);
  double points = 1;
  for (size_t k = 0; k < n; ++k) points *= g;
  if (points > 10000) return absl::InvalidArgumentError("the global grid exceeds 10000 points");
  DesignResult result;
  result.residual = HUGE_VAL;
  absl::Status failure = absl::OkStatus();
  auto record = [&](const std::vector<double>& x, double r, const char* stage) {
    ++result.evaluations;
    result.path.push_back({x, r, stage});
    if (r < result.residual) {
      result.residual = r;
      result.x = x;
    }
  };
  auto evaluate = [&](const std::vector<double>& x, const char* stage) -> double {
    if (!failure.ok()) return HUGE_VAL;
    absl::StatusOr<std::vector<double>> r = objective({x});
    if (!r.ok()) {
      ++result.evaluations;
      failure = r.status();
      return HUGE_VAL;
    }
    record(x, r->at(0), stage);
    return r->at(0);
  };
  // The global pass: cell centres of a g^n grid over the box, all in one call.
  std::vector<std::vector<double>> grid;
  std::vector<int> at(n, 0);
  for (int i = 0; i < int(points); ++i) {
    std::vector<double> x(n);
    for (size_t k = 0; k < n; ++k) {
      const Variable& v = variables[k];
      x[k] = v.lo + (v.hi - v.lo) * (at[k] + 0.5) / g;
    }
    grid.push_back(x);
    for (size_t k = n; k-- > 0;) {
      if (++at[k] < g) break;
      at[k] = 0;
    }
  }
  absl::StatusOr<std::vector<double>> values = objective(grid);
  if (!values.ok()) return values.status();
  if (values->size() != grid.size()) {
    return absl::InternalError(absl::StrCat("the objective gave ", values->size(), " values for ",
                                            grid.size(), " points"));
  }
  for (size_t i = 0; i < grid.size(); ++i) record(grid[i], (*values)[i], "grid");
  // The local pass: BOBYQA (Powell 2009) in a box of one grid step about the best grid point.
  nlopt::opt local(nlopt::LN_BOBYQA, unsigned(n));
  std::vector<double> lo(n), hi(n), x = result.x, step(n);
  for (size_t k = 0; k < n; ++k) {
    const Variable& v = variables[k];
    const double h = (v.hi - v.lo) / g;
    lo[k] = std::max(v.lo, x[k] - h);
    hi[k] = std::min(v.hi, x[k] + h);
    step[k] = 0.25 * h;
  }
  local.set_lower_bounds(lo);
  local.set_upper_bounds(hi);
  local.set_initial_step(step);
  local.set_maxeval(std::max(1, options.max_local));
  std::vector<double> xtol(n);
  for (size_t k = 0; k < n; ++k)
    xtol[k] = options.x_tolerance * (variables[k].hi - variables[k].lo);
  local.set_xtol_abs(xtol);
  struct Context {
    decltype(evaluate)* f;
  } context{&evaluate};
  local.set_min_objective(
      [](const std::vector<double>& xs, std::vector<double>&, void* data) {
        return (*static_cast<Context*>(data)->f)(xs, "bobyqa");
      },
      &context);
  double value = 0;
  try {
    local.optimize(x, value);
  } catch (const std::exception&) {
    // NLopt throws on a forced stop or a roundoff-limited step; the best point so far stands.
  }
  if (!failure.ok()) return failure;
  return result;
}

absl::StatusOr<ReadingVector> FlattenReadings(const instruments::Readings& a,
                                              const instruments::Readings& target) {
  ReadingVector v;
  auto add = [&v](std::string name, double value) {
    v.names.push_back(std::move(name));
    v.values.push_back(value);
  };
  auto add_lab = [&add](const std::string& name, const client::Lab& c) {
    add(absl::StrCat("L* ", name), c.l);
    add(absl::StrCat("a* ", name), c.a);
    add(absl::StrCat("b* ", name), c.b);
  };
  for (const auto& [angle, gu] : target.gloss) {
    const auto it = a.gloss.find(angle);
    if (it == a.gloss.end()) {
      return absl::FailedPreconditionError(absl::StrCat("no gloss reading at ", angle, " degrees"));
    }
    add(absl::StrCat("ln gloss ", angle), std::log(std::max(it->second, 0.01)));
  }
  if (target.haze) {
    if (!a.haze) return absl::FailedPreconditionError("no haze reading to compare");
    add("ln haze", std::log(std::max(a.haze->e430_20, 0.01)));
  }
  if (target.multiangle) {
    if (!a.multiangle) return absl::FailedPreconditionError("no multi-angle readings to compare");
    const instruments::MultiAngle& t = *target.multiangle;
    const auto& asp = a.multiangle->aspecular_deg;
    for (double angle : t.aspecular_deg) {
      const auto it = std::find(asp.begin(), asp.end(), angle);
      if (it == asp.end()) {
        return absl::FailedPreconditionError(
            absl::StrCat("no reading at aspecular ", angle, " degrees"));
      }
      add_lab(absl::StrCat(angle), a.multiangle->lab[size_t(it - asp.begin())]);
    }
  }
  if (target.hemispherical) {
    if (!a.hemispherical) {
      return absl::FailedPreconditionError("no hemispherical colour reading to compare");
    }
    add_lab("hemispherical", a.hemispherical->lab);
  }
  if (v.values.empty()) return absl::InvalidArgumentError("target: no readings");
  return v;
}

namespace {

// The quadratic's basis at `x`: 1, u_k, u_k u_l (k <= l), u scaled to [-1, 1] over the box.
std::vector<double> QuadraticBasis(const std::vector<Variable>& box, const std::vector<double>& x) {
  const size_t n = box.size();
  std::vector<double> u(n), b = {1.0};
  for (size_t k = 0; k < n; ++k) {
    u[k] = 2 * (x[k] - box[k].lo) / (box[k].hi - box[k].lo) - 1;
    b.push_back(u[k]);
  }
  for (size_t k = 0; k < n; ++k) {
    for (size_t l = k; l < n; ++l) b.push_back(u[k] * u[l]);
  }
  return b;
}

}  // namespace

double Quadratic::operator()(const std::vector<double>& x) const {
  const std::vector<double> b = QuadraticBasis(box, x);
  double y = 0;
  for (size_t j = 0; j < b.size(); ++j) y += coefficients[j] * b[j];
  return y;
}

absl::StatusOr<Quadratic> FitQuadratic(const std::vector<Variable>& box,
                                       const std::vector<std::vector<double>>& x,
                                       const std::vector<double>& y) {
  const size_t n = box.size(), terms = 1 + n + n * (n + 1) / 2;
  if (x.size() != y.size() || x.size() <= terms) {
    return absl::InvalidArgumentError(absl::StrCat("a quadratic in ", n,
                                                   " variables needs more than ", terms,
                                                   " points; ", x.size(), " given"));
  }
  // Least squares by Eigen's column-pivoting Householder QR (in the build with Ceres, which
  // client/fit uses); a rank below the terms' count is a grid that does not determine them.
  Eigen::MatrixXd a(Eigen::Index(x.size()), Eigen::Index(terms));
  Eigen::VectorXd rhs(Eigen::Index(x.size()));
  for (size_t i = 0; i < x.size(); ++i) {
    const std::vector<double> basis = QuadraticBasis(box, x[i]);
    for (size_t j = 0; j < terms; ++j) a(Eigen::Index(i), Eigen::Index(j)) = basis[j];
    rhs(Eigen::Index(i)) = y[i];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < Eigen::Index(terms)) {
    return absl::InvalidArgumentError("the points do not determine a quadratic");
  }
  const Eigen::VectorXd c = qr.solve(rhs);
  Quadratic q{box, std::vector<double>(c.data(), c.data() + c.size())};
  return q;
}

double ChiSquare(const SurfaceResult& r, const std::vector<double>& values) {
  double sum = 0;
  for (size_t i = 0; i < r.readings.size(); ++i) {
    const double z = (values[i] - r.readings[i].target) / r.readings[i].sigma;
    sum += z * z;
  }
  return r.readings.empty() ? 0.0 : sum / double(r.readings.size());
}

absl::StatusOr<SurfaceResult> MinimiseSurface(const std::vector<Variable>& variables,
                                              const ReadingsObjective& readings,
                                              const ReadingVector& target,
                                              const SurfaceOptions& options) {
  const size_t n = variables.size();
  if (n == 0) return absl::InvalidArgumentError("--vary: give at least one FIELD=LO:HI");
  const int g = options.grid_points;
  if (g < 3) return absl::InvalidArgumentError("--grid: the surface needs at least 3 points");
  double points = 1;
  for (size_t k = 0; k < n; ++k) points *= g;
  if (points > 10000) return absl::InvalidArgumentError("the grid exceeds 10000 points");
  std::vector<std::vector<double>> grid;
  std::vector<int> at(n, 0);
  for (int i = 0; i < int(points); ++i) {
    std::vector<double> x(n);
    for (size_t k = 0; k < n; ++k) {
      x[k] = variables[k].lo + (variables[k].hi - variables[k].lo) * (at[k] + 0.5) / g;
    }
    grid.push_back(x);
    for (size_t k = n; k-- > 0;) {
      if (++at[k] < g) break;
      at[k] = 0;
    }
  }
  const size_t m = target.values.size();
  absl::StatusOr<std::vector<std::vector<double>>> values = readings(grid, 0);
  if (!values.ok()) return values.status();
  std::vector<double> centre(n);
  for (size_t k = 0; k < n; ++k) centre[k] = 0.5 * (variables[k].lo + variables[k].hi);
  absl::StatusOr<std::vector<std::vector<double>>> pair0 = readings({centre}, 0);
  if (!pair0.ok()) return pair0.status();
  absl::StatusOr<std::vector<std::vector<double>>> pair1 = readings({centre}, 1);
  if (!pair1.ok()) return pair1.status();
  for (const auto* set : {&*values, &*pair0, &*pair1}) {
    for (const std::vector<double>& v : *set) {
      if (v.size() != m) {
        return absl::InternalError(
            absl::StrCat("a run gave ", v.size(), " readings for the target's ", m));
      }
    }
  }
  SurfaceResult result;
  std::vector<Quadratic> fits;
  const size_t terms = 1 + n + n * (n + 1) / 2;
  for (size_t i = 0; i < m; ++i) {
    std::vector<double> y;
    for (const std::vector<double>& v : *values) y.push_back(v[i]);
    absl::StatusOr<Quadratic> q = FitQuadratic(variables, grid, y);
    if (!q.ok()) return q.status();
    double ss = 0;
    for (size_t p = 0; p < grid.size(); ++p) ss += std::pow(y[p] - (*q)(grid[p]), 2);
    const double fit_sigma = std::sqrt(ss / double(grid.size() - terms));
    const double seed_sigma = std::abs((*pair0)[0][i] - (*pair1)[0][i]) / std::sqrt(2.0);
    const double sigma = options.noise_weighted ? std::max({fit_sigma, seed_sigma, 0.02}) : 1.0;
    result.readings.push_back({target.names[i], target.values[i], 0.0, sigma});
    fits.push_back(*q);
  }
  for (size_t p = 0; p < grid.size(); ++p) {
    result.path.push_back({grid[p], ChiSquare(result, (*values)[p]), "grid"});
  }
  result.path.push_back({centre, ChiSquare(result, (*pair0)[0]), "noise"});
  result.path.push_back({centre, ChiSquare(result, (*pair1)[0]), "noise"});
  result.evaluations = int(grid.size()) + 2;
  auto surrogate = [&](const std::vector<double>& x) {
    std::vector<double> f(m);
    for (size_t i = 0; i < m; ++i) f[i] = fits[i](x);
    return ChiSquare(result, f);
  };
  // BOBYQA (Powell 2009) on the fitted chi-square from every grid point: the fits cost nothing
  // to evaluate, and a sum of squared quadratics can have more than one minimum in the box.
  std::vector<double> lo(n), hi(n), step(n), xtol(n);
  for (size_t k = 0; k < n; ++k) {
    lo[k] = variables[k].lo;
    hi[k] = variables[k].hi;
    step[k] = 0.25 * (hi[k] - lo[k]) / g;
    xtol[k] = 1e-6 * (hi[k] - lo[k]);
  }
  struct Context {
    decltype(surrogate)* f;
  } context{&surrogate};
  result.residual = HUGE_VAL;
  for (const std::vector<double>& start : grid) {
    nlopt::opt local(nlopt::LN_BOBYQA, unsigned(n));
    local.set_lower_bounds(lo);
    local.set_upper_bounds(hi);
    local.set_initial_step(step);
    local.set_maxeval(500);
    local.set_xtol_abs(xtol);
    local.set_min_objective([](const std::vector<double>& xs, std::vector<double>&,
                               void* data) { return (*static_cast<Context*>(data)->f)(xs); },
                            &context);
    std::vector<double> x = start;
    double value = surrogate(x);
    try {
      local.optimize(x, value);
    } catch (const std::exception&) {
      // A roundoff-limited step: the best point so far stands.
    }
    value = surrogate(x);
    if (value < result.residual) {
      result.residual = value;
      result.x = x;
    }
  }
  for (size_t i = 0; i < m; ++i) result.readings[i].fitted = fits[i](result.x);
  return result;
}

}  // namespace gonio::design
