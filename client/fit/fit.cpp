// FitBrdf: weighted least squares of the model of microfacet.h against a database's cells (fit.h),
// solved with Ceres.
#include "gonio/fit/fit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>

#include "absl/strings/str_cat.h"
#include "ceres/ceres.h"
#include "ceres/jet.h"

namespace gonio::fit {
namespace {

using Jet2 = ceres::Jet<double, 2>;

// The residuals of one cell at one incident direction, one per bin:
//   r_b = P (s + rho_b / pi - f_b) / sigma_b,
// s the quadrature of the specular lobe over the cell (with its derivatives in alpha and eta
// from dual numbers), P the projected solid angle, f_b the captured cell mean and sigma_b the
// flux's standard error (fit.h). Parameter blocks: {alpha, eta} and rho[bins].
class CellCost final : public ceres::CostFunction {
 public:
  CellCost(Distribution d, const Vec3& in, const FitCell* cell, std::vector<double> inv_sigma)
      : d_(d), in_(in), cell_(cell), inv_sigma_(std::move(inv_sigma)) {
    set_num_residuals(static_cast<int>(inv_sigma_.size()));
    mutable_parameter_block_sizes()->push_back(2);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(inv_sigma_.size()));
  }

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Jet2 alpha(p[0][0], 0), eta(p[0][1], 1);
    Jet2 s(0.0);
    for (size_t j = 0; j < cell_->points.size(); ++j) {
      s += cell_->weights[j] * SpecularBrdf(d_, in_, cell_->points[j], alpha, eta);
    }
    if (!std::isfinite(s.a)) return false;
    const int bins = static_cast<int>(inv_sigma_.size());
    const double P = cell_->projected;
    for (int b = 0; b < bins; ++b) {
      residuals[b] = P * (s.a + p[1][b] / kPi - cell_->value[b]) * inv_sigma_[b];
    }
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      for (int b = 0; b < bins; ++b) {
        jacobians[0][2 * b] = P * s.v[0] * inv_sigma_[b];
        jacobians[0][2 * b + 1] = P * s.v[1] * inv_sigma_[b];
      }
    }
    if (jacobians[1] != nullptr) {
      std::fill(jacobians[1], jacobians[1] + bins * bins, 0.0);
      for (int b = 0; b < bins; ++b) jacobians[1][b * bins + b] = P / kPi * inv_sigma_[b];
    }
    return true;
  }

 private:
  Distribution d_;
  Vec3 in_;
  const FitCell* cell_;
  std::vector<double> inv_sigma_;
};

double CellSpecular(Distribution d, const Vec3& in, const FitCell& cell, double alpha, double eta) {
  double s = 0;
  for (size_t j = 0; j < cell.points.size(); ++j) {
    s += cell.weights[j] * SpecularBrdf(d, in, cell.points[j], alpha, eta);
  }
  return s;
}

struct Solution {
  double params[2] = {0, 0};
  std::vector<double> rho;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
};

// 1 / sigma per (incident, cell, bin) from the fluxes `flux` gives each cell and bin (fit.h: a
// Poisson count of exits of the bin's mean exit power, floored at min_exits). A bin with no
// reflected light carries no information (weight 0).
using Weights = std::vector<std::vector<std::vector<double>>>;
Weights PoissonWeights(const FitData& data, const FitOptions& options,
                       const std::function<double(const FitIncident&, const FitCell&, int)>& flux) {
  const int bins = static_cast<int>(data.wavelength_nm.size());
  Weights inv_sigma(data.incident.size());
  for (size_t k = 0; k < data.incident.size(); ++k) {
    const FitIncident& inc = data.incident[k];
    const double rays = std::max<double>(1.0, static_cast<double>(inc.rays));
    for (const FitCell& cell : inc.cells) {
      std::vector<double> w(bins, 0.0);
      for (int b = 0; b < bins; ++b) {
        const double power = b < int(inc.reflectance.size()) ? inc.reflectance[b] / rays : 0.0;
        if (!(power > 0)) continue;
        const double variance = std::max(flux(inc, cell, b), options.min_exits * power) * power;
        w[b] = 1.0 / std::sqrt(variance);
      }
      inv_sigma[k].push_back(std::move(w));
    }
  }
  return inv_sigma;
}

// One Levenberg-Marquardt solve from `start` with fixed weights.
Solution Solve(const FitData& data, const FitOptions& options, const Weights& inv_sigma,
               const std::vector<bool>& lit, Solution sol) {
  const int bins = static_cast<int>(data.wavelength_nm.size());
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t k = 0; k < data.incident.size(); ++k) {
    const FitIncident& inc = data.incident[k];
    for (size_t c = 0; c < inc.cells.size(); ++c) {
      problem.AddResidualBlock(
          new CellCost(options.distribution, inc.in, &inc.cells[c], inv_sigma[k][c]), nullptr,
          sol.params, sol.rho.data());
    }
  }
  problem.SetParameterLowerBound(sol.params, 0, kMinAlpha);
  problem.SetParameterUpperBound(sol.params, 0, kMaxAlpha);
  problem.SetParameterLowerBound(sol.params, 1, kMinEta);
  problem.SetParameterUpperBound(sol.params, 1, kMaxEta);
  for (int b = 0; b < bins; ++b) {
    sol.rho[b] = lit[b] ? std::clamp(sol.rho[b], 0.0, 1.0) : 0.0;
    problem.SetParameterLowerBound(sol.rho.data(), b, 0.0);
    problem.SetParameterUpperBound(sol.rho.data(), b, lit[b] ? 1.0 : 1e-12);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 100;
  solver.num_threads = std::max(1, options.threads);
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    sol.cost = std::numeric_limits<double>::infinity();
    return sol;
  }
  sol.cost = summary.final_cost;
  sol.iterations = static_cast<int>(summary.iterations.size());
  sol.converged = summary.termination_type == ceres::CONVERGENCE;
  return sol;
}

}  // namespace

absl::StatusOr<FitResult> FitBrdf(const FitData& data, const FitOptions& options) {
  const int bins = static_cast<int>(data.wavelength_nm.size());
  int cells = 0;
  for (const FitIncident& inc : data.incident) cells += static_cast<int>(inc.cells.size());
  if (cells == 0 || bins == 0) return absl::InvalidArgumentError("fit: no cells to fit");

  // First the weights of the captured fluxes themselves...
  Weights inv_sigma =
      PoissonWeights(data, options, [](const FitIncident&, const FitCell& cell, int b) {
        return cell.value[b] * cell.projected;
      });
  std::vector<bool> lit(bins, false);
  int weighted = 0;
  for (const auto& per_incident : inv_sigma) {
    for (const std::vector<double>& w : per_incident) {
      for (int b = 0; b < bins; ++b) {
        if (w[b] > 0) lit[b] = true, ++weighted;
      }
    }
  }
  if (weighted == 0) return absl::InvalidArgumentError("fit: the database reflects no light");

  // Start the diffuse albedo at what the database reflects beyond a typical specular share.
  std::vector<double> rho0(bins, 0.0);
  for (int b = 0; b < bins; ++b) {
    double r = 0;
    for (const FitIncident& inc : data.incident) r += inc.reflectance[b];
    rho0[b] = std::clamp(0.5 * r / data.incident.size(), 0.0, 1.0);
  }
  Solution best;
  for (double alpha0 : {0.06, 0.2, 0.6}) {
    Solution start;
    start.params[0] = alpha0;
    start.params[1] = 1.5;
    start.rho = rho0;
    Solution sol = Solve(data, options, inv_sigma, lit, std::move(start));
    if (sol.cost < best.cost) best = std::move(sol);
  }
  if (!std::isfinite(best.cost)) {
    return absl::InternalError("fit: the solver found no usable solution from any start");
  }
  // ... then, iteratively reweighted, those of the fitted model's fluxes: a weight from the
  // captured flux favours cells that came out low by chance (the fit is biased low by about one
  // exit per cell), a weight from the model does not; the fixed point is the Poisson maximum
  // likelihood fit.
  for (int pass = 0; pass < options.reweight_passes; ++pass) {
    inv_sigma =
        PoissonWeights(data, options, [&](const FitIncident& inc, const FitCell& cell, int b) {
          return cell.projected *
                 (CellSpecular(options.distribution, inc.in, cell, best.params[0], best.params[1]) +
                  best.rho[b] / kPi);
        });
    Solution sol = Solve(data, options, inv_sigma, lit, best);
    if (!std::isfinite(sol.cost)) break;
    best = std::move(sol);
  }

  FitResult r;
  r.distribution = options.distribution;
  r.alpha = best.params[0];
  r.eta = best.params[1];
  r.index = r.eta * data.ambient_index;
  r.wavelength_nm = data.wavelength_nm;
  r.diffuse = best.rho;
  r.iterations = best.iterations;
  r.converged = best.converged;
  r.alpha_at_bound = r.alpha <= kMinAlpha * (1 + 1e-6) || r.alpha >= kMaxAlpha * (1 - 1e-6);
  r.eta_at_bound = r.eta <= kMinEta * (1 + 1e-6) || r.eta >= kMaxEta * (1 - 1e-6);
  r.cells = cells;
  r.residuals = weighted;
  double err2 = 0, ref2 = 0, projected = 0;
  for (const FitIncident& inc : data.incident) {
    for (const FitCell& cell : inc.cells) {
      const double s = CellSpecular(r.distribution, inc.in, cell, r.alpha, r.eta);
      for (int b = 0; b < bins; ++b) {
        const double e = s + r.diffuse[b] / kPi - cell.value[b];
        err2 += cell.projected * e * e;
        ref2 += cell.projected * cell.value[b] * cell.value[b];
        projected += cell.projected;
      }
    }
    AlbedoComparison a;
    a.theta_deg = inc.direction.theta_deg();
    a.phi_deg = inc.direction.phi_deg();
    a.database = inc.reflectance;
    a.fit = FitAlbedo(r, inc.in);
    r.albedo.push_back(std::move(a));
  }
  r.rms_error = ref2 > 0 ? std::sqrt(err2 / ref2) : 0.0;
  r.rms_error_per_sr = projected > 0 ? std::sqrt(err2 / projected) : 0.0;
  const int dof = std::max(1, weighted - 2 - bins);
  r.chi2_per_dof = 2.0 * best.cost / dof;
  return r;
}

std::vector<double> EvaluateFit(const FitResult& fit, const Vec3& in, const Vec3& out) {
  std::vector<double> v(fit.diffuse.size(), 0.0);
  if (in.z <= 0 || out.z <= 0) return v;
  const double s = SpecularBrdf(fit.distribution, in, out, fit.alpha, fit.eta);
  for (size_t b = 0; b < v.size(); ++b) v[b] = s + fit.diffuse[b] / kPi;
  return v;
}

std::vector<double> FitAlbedo(const FitResult& fit, const Vec3& in) {
  std::vector<double> a(fit.diffuse.size(), 0.0);
  if (in.z <= 0) return a;
  const double s = SpecularAlbedo(fit.distribution, in, fit.alpha, fit.eta);
  for (size_t b = 0; b < a.size(); ++b) a[b] = s + fit.diffuse[b];
  return a;
}

}  // namespace gonio::fit
