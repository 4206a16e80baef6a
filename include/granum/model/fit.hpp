#pragma once
// Calibration of the model against particle traces (SPEC §5; reference: solvers_and_model.md §B7).
//
// Weighted nonlinear least squares along the particle run's own recorded strain:
//   χ²(θ) = Σ_k w_p (p_k − σ^h_k(θ))² + w_τ (τ_k − τ_k(θ))²
// over K points per cycle (default 80, the seed's number) of the chosen cycles of every replica.
// The model is integrated (odeint.hpp) along the trace's γ from the state (σ^h_0, τ_0, A_0) at the
// first row of the range, which are fitted with the material parameters.
//
// Weights, one per series (p and τ), from the data:
//   replicas  ≥ 2 traces on the same strain path: 1/(variance across replicas, pooled over points);
//   cycles    one trace with ≥ 3 cycles: the cycle-to-cycle scatter at fixed phase, from second
//             differences across cycles, d = x_{c+1} − 2x_c + x_{c−1}, Var(noise) = ⟨d²⟩/6 (the
//             slow transient cancels to second order; the median of |d| estimates it robustly);
//   range     the fallback 1/(max − min)² of each series.
// Minimiser: Levenberg–Marquardt of Eigen's unsupported module (MINPACK's lmder), with positivity
// by reparametrisation (θ = e^ϑ; s_max = logistic(ϑ) ∈ (0, 1)), a central-difference Jacobian and
// several starts (the data-based guess, then log-normal perturbations of it).
// Uncertainties: Cov(θ) = s² D (J_ϑᵀ J_ϑ)⁻¹ D with J_ϑ the Jacobian of the weighted residuals at
// the optimum, D = diag(dθ/dϑ) and s² = χ²/(n − p) (the model's own misfit counts as noise); the
// correlation matrix follows. Directions the data do not constrain (singular values below 1e-10 of
// the largest) are reported as unidentifiable instead of as numbers.
//
// B never enters isochoric data (δε_v = 0): it is not fitted; a value measured on the packing
// (moduli.json of the static solvers) is carried into the result, otherwise the result says so.

#include <Eigen/Dense>
#include <unsupported/Eigen/LevenbergMarquardt>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/model/odeint.hpp"
#include "granum/model/trace.hpp"
#include "granum/model/variants.hpp"

namespace granum::model {

enum class variant_kind { original, improved };
enum class ratio_kind { current, steady };

/// The model variant chosen at run time (the example programs' --variant and --stress-ratio).
struct model_choice {
  variant_kind variant = variant_kind::improved;
  ratio_kind ratio = ratio_kind::steady;
};

inline std::string describe(const model_choice& c) {
  return detail::concat(c.variant == variant_kind::improved ? "improved" : "original", " (S from ",
                        c.ratio == ratio_kind::steady ? "steady" : "current", " pressure)");
}

/// Calls fn(model) with the model type that `choice` names, built from `p`.
template <class Fn>
decltype(auto) with_model(const model_choice& choice, const parameter_set& p, Fn&& fn) {
  if (choice.variant == variant_kind::improved) {
    if (choice.ratio == ratio_kind::steady) return fn(improved_model<steady_pressure>(p));
    return fn(improved_model<current_pressure>(p));
  }
  if (choice.ratio == ratio_kind::steady) return fn(original_model<steady_pressure>(p));
  return fn(original_model<current_pressure>(p));
}

enum class weighting { automatic, replicas, cycles, range };

inline const char* to_string(weighting w) {
  switch (w) {
    case weighting::automatic:
      return "automatic";
    case weighting::replicas:
      return "replicas";
    case weighting::cycles:
      return "cycles";
    case weighting::range:
      return "range";
  }
  return "unknown";
}

/// Names of the fit parameters, in the order of fit_result::names.
inline const std::vector<std::string>& fit_parameter_names() {
  static const std::vector<std::string> names = {
      "G", "s_max", "A_max", "beta_A", "beta_p", "sigma_steady", "sigma0", "tau0", "A0"};
  return names;
}

struct fit_options {
  model_choice model;
  int first_cycle = 0;
  int last_cycle = -1;        ///< −1: through the last cycle of the traces
  int points_per_cycle = 80;  ///< K compared points per cycle; must divide the trace's samples
  int starts = 4;             ///< the data-based guess and starts − 1 perturbations of it
  std::uint64_t seed = 20130701;
  weighting weights = weighting::automatic;
  std::map<std::string, double> start;  ///< start values by name, overriding the data's guesses
  std::vector<std::string> fixed;       ///< names held at their start values
  std::optional<double> bulk_modulus;   ///< B of the packing (moduli.json): reported, not fitted
  integration_options integration = {stepping::adaptive, 1e-11, 1e-10, 1e-5};
  int max_evaluations = 400;  ///< residual evaluations per start (Jacobians not counted)
};

/// One replica restricted to the cycle range: the path through all its rows, the compared rows.
struct fit_series {
  load_path path;
  std::vector<double> shear_strain;  ///< γ at every row of the range
  std::vector<int> cycle;            ///< cycle of every row
  std::vector<double> pressure;      ///< data at every row
  std::vector<double> shear_stress;
  std::vector<std::size_t> compared;  ///< rows entering χ²
};

struct fit_start {
  std::vector<double> initial;  ///< the start, all parameters in fit_parameter_names() order
  double chi2 = 0;              ///< at the end of its minimisation (∞ if the model failed)
  std::string status;
  int evaluations = 0;
};

struct fit_result {
  model_choice model;
  parameter_set parameters;             ///< the best fit (convention: granum's, SPEC §3)
  std::vector<std::string> names;       ///< fit_parameter_names()
  std::vector<double> values;           ///< by name
  std::vector<char> free;               ///< fitted (1) or held (0: fixed or tied)
  std::vector<double> uncertainties;    ///< 1σ; 0 for held, NaN for unidentifiable; the tied
                                        ///< β_A of the improved model gets the propagated 1σ
  std::vector<std::string> free_names;  ///< rows/columns of `correlation`
  Eigen::MatrixXd covariance;           ///< of the free parameters
  Eigen::MatrixXd correlation;
  std::vector<std::string> unidentifiable;  ///< free parameters the data do not constrain
  double chi2 = 0;                          ///< weighted, at the optimum
  double reduced_chi2 = 0;                  ///< χ²/(n − p)
  double rms_pressure = 0;                  ///< unweighted RMS of p − σ^h [N/m]
  double rms_shear_stress = 0;              ///< unweighted RMS of τ_data − τ_model [N/m]
  std::size_t residuals = 0;                ///< n = 2 × compared points
  weighting weighting_used = weighting::range;
  double noise_pressure = 0;  ///< 1/sqrt(w_p): the standard deviation the weights imply
  double noise_shear_stress = 0;
  bool converged = false;
  std::string status;   ///< the best start's Levenberg–Marquardt status
  int evaluations = 0;  ///< residual evaluations over all starts
  std::vector<fit_start> starts;
  std::optional<double> bulk_modulus;  ///< B from the packing, if given; never fitted
  std::string bulk_modulus_note;
  int first_cycle = 0, last_cycle = 0, points_per_cycle = 0, samples_per_cycle = 0;
  std::vector<fit_series> series;                      ///< the data as fitted
  std::vector<std::vector<model_point>> model_curves;  ///< the best model at every row, per series
};

namespace detail {

enum class transform { log, logistic, identity };

inline transform transform_of(std::size_t index) {
  switch (index) {
    case 1:
      return transform::logistic;  // s_max ∈ (0, 1)
    case 7:
    case 8:
      return transform::identity;  // τ_0, A_0 of either sign
    default:
      return transform::log;  // moduli, rates, pressures > 0
  }
}

inline double to_internal(transform t, double v) {
  if (t == transform::log) return std::log(v);
  if (t == transform::logistic) return std::log(v / (1 - v));
  return v;
}
inline double from_internal(transform t, double u) {
  if (t == transform::log) return std::exp(u);
  if (t == transform::logistic) return 1 / (1 + std::exp(-u));
  return u;
}
/// dθ/dϑ at ϑ = u.
inline double internal_slope(transform t, double u) {
  if (t == transform::log) return std::exp(u);
  if (t == transform::logistic) {
    const double v = 1 / (1 + std::exp(-u));
    return v * (1 - v);
  }
  return 1;
}

inline double get_parameter(const parameter_set& p, std::size_t index) {
  switch (index) {
    case 0:
      return p.shear_modulus;
    case 1:
      return p.max_stress_ratio;
    case 2:
      return p.max_anisotropy;
    case 3:
      return p.anisotropy_rate;
    case 4:
      return p.pressure_rate;
    case 5:
      return p.steady_pressure;
    case 6:
      return p.initial.pressure;
    case 7:
      return p.initial.shear_stress;
    default:
      return p.initial.anisotropy;
  }
}
inline void set_parameter(parameter_set& p, std::size_t index, double v) {
  switch (index) {
    case 0:
      p.shear_modulus = v;
      return;
    case 1:
      p.max_stress_ratio = v;
      return;
    case 2:
      p.max_anisotropy = v;
      return;
    case 3:
      p.anisotropy_rate = v;
      return;
    case 4:
      p.pressure_rate = v;
      return;
    case 5:
      p.steady_pressure = v;
      return;
    case 6:
      p.initial.pressure = v;
      return;
    case 7:
      p.initial.shear_stress = v;
      return;
    default:
      p.initial.anisotropy = v;
      return;
  }
}
inline std::size_t parameter_index(const std::string& name) {
  const auto& names = fit_parameter_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return i;
  std::string known;
  for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
  throw invalid_input(concat("unknown fit parameter '", name, "' (known: ", known, ")"));
}

/// Which parameters the variant has: β_A is tied in the improved model, β_p absent in the
/// original one, σ^h_steady absent in the original model with S from the current pressure.
inline bool variant_has(const model_choice& c, std::size_t index) {
  if (index == 3) return c.variant == variant_kind::original;
  if (index == 4) return c.variant == variant_kind::improved;
  if (index == 5) return c.variant == variant_kind::improved || c.ratio == ratio_kind::steady;
  return true;
}

/// Cuts a trace to the cycle range and finds the compared rows.
inline fit_series select_range(const trace_data& t, int first, int last, int k,
                               int& samples_per_cycle) {
  fit_series s;
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.cycle[i] >= first && t.cycle[i] <= last) rows.push_back(i);
  // The first row of the next cycle closes the range's last cycle.
  if (!rows.empty() && rows.back() + 1 < t.size() && t.cycle[rows.back() + 1] == last + 1) {
    rows.push_back(rows.back() + 1);
  }
  if (rows.size() < 2) {
    throw invalid_input(concat("trace '", t.source, "' has ", rows.size(), " rows in cycles ",
                               first, " to ", last, "; a fit needs at least two"));
  }
  // Samples per cycle: rows of each complete cycle of the range must agree.
  std::map<int, int> count;
  for (std::size_t r : rows) ++count[t.cycle[r]];
  int samples = 0;
  for (const auto& [c, n] : count) {
    if (c > last || (c == count.rbegin()->first && n == 1)) continue;  // closing row only
    if (samples == 0) samples = n;
    if (n != samples) {
      throw invalid_input(concat("trace '", t.source, "': cycle ", c, " has ", n, " rows, cycle ",
                                 count.begin()->first, " has ", samples,
                                 "; the fit needs the same number of samples in every cycle"));
    }
  }
  if (samples == 0) samples = static_cast<int>(rows.size()) - 1;
  if (k > samples || samples % k != 0) {
    throw invalid_input(concat("points per cycle K = ", k, " must divide the trace's ", samples,
                               " samples per cycle (trace '", t.source, "')"));
  }
  samples_per_cycle = samples;
  const int stride = samples / k;
  std::vector<double> gamma;
  for (std::size_t j = 0; j < rows.size(); ++j) {
    const std::size_t r = rows[j];
    gamma.push_back(t.shear_strain[r]);
    s.cycle.push_back(t.cycle[r]);
    s.pressure.push_back(t.pressure[r]);
    s.shear_stress.push_back(t.shear_stress[r]);
    if (j % static_cast<std::size_t>(stride) == 0) s.compared.push_back(j);
  }
  s.shear_strain = gamma;
  s.path = make_path(gamma);
  return s;
}

/// Noise variance of one series from second differences across cycles at fixed phase. The median
/// of |d| (scaled for a Gaussian: median |d| = 0.6745 sqrt(6) σ) keeps the fast early transient,
/// where the loops still change from cycle to cycle, from counting as noise.
inline double cycle_scatter(const fit_series& s, const std::vector<double>& x, int samples) {
  std::vector<double> d;
  const std::size_t k = static_cast<std::size_t>(samples);
  for (std::size_t j = k; j + k < x.size(); ++j) {
    if (s.cycle[j + k] == s.cycle[j] + 1 && s.cycle[j - k] + 1 == s.cycle[j]) {
      d.push_back(std::abs(x[j + k] - 2 * x[j] + x[j - k]));
    }
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  const double sigma = d[d.size() / 2] / (0.6744897501960817 * std::sqrt(6.0));
  return sigma * sigma;
}

inline double range_of(const std::vector<double>& x) {
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  return *hi - *lo;
}

/// The weighted least-squares problem in the internal (reparametrised) coordinates.
struct fit_problem {
  model_choice choice;
  parameter_set base;             // held values
  std::vector<std::size_t> free;  // indices of the fitted parameters
  const std::vector<fit_series>* series = nullptr;
  double sqrt_weight_pressure = 1, sqrt_weight_shear_stress = 1;
  integration_options integration;
  std::size_t count = 0;  // residuals
  mutable int evaluations = 0;

  parameter_set assemble(const Eigen::VectorXd& u) const {
    parameter_set p = base;
    for (std::size_t i = 0; i < free.size(); ++i) {
      set_parameter(p, free[i],
                    from_internal(transform_of(free[i]), u[static_cast<Eigen::Index>(i)]));
    }
    return p;
  }

  /// The model at every row of every series; false if the model left its domain.
  bool curves(const parameter_set& p, std::vector<std::vector<model_point>>& out) const {
    out.assign(series->size(), {});
    try {
      with_model(choice, p, [&](const auto& model) {
        for (std::size_t s = 0; s < series->size(); ++s) {
          out[s] = integrate(model, (*series)[s].path, integration);
        }
      });
    } catch (const granum::run_error&) {
      return false;
    } catch (const granum::invalid_input&) {
      return false;
    }
    return true;
  }

  bool residuals(const Eigen::VectorXd& u, Eigen::VectorXd& r) const {
    ++evaluations;
    r.resize(static_cast<Eigen::Index>(count));
    std::vector<std::vector<model_point>> model;
    if (!curves(assemble(u), model)) return false;
    Eigen::Index k = 0;
    for (std::size_t s = 0; s < series->size(); ++s) {
      const fit_series& data = (*series)[s];
      for (std::size_t j : data.compared) {
        r[k++] = sqrt_weight_pressure * (model[s][j].pressure - data.pressure[j]);
        r[k++] = sqrt_weight_shear_stress * (model[s][j].shear_stress - data.shear_stress[j]);
      }
    }
    return r.allFinite();
  }

  /// Central differences; one-sided where one side leaves the model's domain.
  bool jacobian(const Eigen::VectorXd& u, Eigen::MatrixXd& j) const {
    const Eigen::Index n = u.size();
    j.resize(static_cast<Eigen::Index>(count), n);
    Eigen::VectorXd r0, plus, minus;
    bool have_r0 = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double h = 1e-5 * std::max(1.0, std::abs(u[i]));
      Eigen::VectorXd up = u, down = u;
      up[i] += h;
      down[i] -= h;
      const bool ok_plus = residuals(up, plus);
      const bool ok_minus = residuals(down, minus);
      if (ok_plus && ok_minus) {
        j.col(i) = (plus - minus) / (2 * h);
        continue;
      }
      if (!have_r0) {
        if (!residuals(u, r0)) return false;
        have_r0 = true;
      }
      if (ok_plus)
        j.col(i) = (plus - r0) / h;
      else if (ok_minus)
        j.col(i) = (r0 - minus) / h;
      else
        return false;
    }
    return true;
  }
};

/// Eigen's LM functor over fit_problem. A failed model evaluation returns large residuals, so the
/// step is rejected and the trust region shrinks.
struct lm_functor : Eigen::DenseFunctor<double> {
  const fit_problem* problem;
  lm_functor(const fit_problem& p, int inputs, int values)
      : Eigen::DenseFunctor<double>(inputs, values), problem(&p) {}
  int operator()(const InputType& u, ValueType& r) const {
    if (!problem->residuals(u, r)) r.setConstant(values(), 1e10);
    return 0;
  }
  int df(const InputType& u, JacobianType& j) const { return problem->jacobian(u, j) ? 0 : -1; }
};

inline const char* lm_status(Eigen::LevenbergMarquardtSpace::Status s) {
  using namespace Eigen::LevenbergMarquardtSpace;
  switch (s) {
    case RelativeReductionTooSmall:
      return "relative reduction of chi2 below ftol";
    case RelativeErrorTooSmall:
      return "relative change of parameters below xtol";
    case RelativeErrorAndReductionTooSmall:
      return "chi2 and parameters converged";
    case CosinusTooSmall:
      return "residuals orthogonal to the Jacobian (gtol)";
    case TooManyFunctionEvaluation:
      return "too many evaluations";
    case FtolTooSmall:
      return "no further reduction possible (ftol at machine precision)";
    case XtolTooSmall:
      return "no further improvement possible (xtol at machine precision)";
    case GtolTooSmall:
      return "gtol at machine precision";
    case UserAsked:
      return "the Jacobian could not be evaluated";
    case ImproperInputParameters:
      return "improper input parameters";
    default:
      return "not started";
  }
}
inline bool lm_converged(Eigen::LevenbergMarquardtSpace::Status s) {
  using namespace Eigen::LevenbergMarquardtSpace;
  return s == RelativeReductionTooSmall || s == RelativeErrorTooSmall ||
         s == RelativeErrorAndReductionTooSmall || s == CosinusTooSmall || s == FtolTooSmall ||
         s == XtolTooSmall || s == GtolTooSmall;
}

/// A start from the data: σ^h_0, τ_0 from the first row, σ^h_steady from the last cycle start,
/// s_max above the largest |τ/p|, G and A_max from the steepest slopes, β_p from the e-folding
/// of the cycle-start pressure along the accumulated |γ|; A_0 = 0 (an isotropic start).
inline std::vector<double> data_guess(const fit_series& s) {
  const std::size_t n = s.pressure.size();
  std::vector<double> guess(9);
  double max_ratio = 0, max_dtau = 0, max_dp = 0;
  for (std::size_t j = 0; j < n; ++j) {
    if (s.pressure[j] > 0)
      max_ratio = std::max(max_ratio, std::abs(s.shear_stress[j] / s.pressure[j]));
    if (j > 0) {
      const double dg = s.shear_strain[j] - s.shear_strain[j - 1];
      if (std::abs(dg) > 0) {
        max_dtau = std::max(max_dtau, std::abs((s.shear_stress[j] - s.shear_stress[j - 1]) / dg));
        max_dp = std::max(max_dp, std::abs((s.pressure[j] - s.pressure[j - 1]) / dg));
      }
    }
  }
  std::vector<std::size_t> cycle_starts;
  for (std::size_t j = 0; j < n; ++j)
    if (j == 0 || s.cycle[j] != s.cycle[j - 1]) cycle_starts.push_back(j);
  const double p_first = s.pressure.front();
  const double steady = std::max(s.pressure[cycle_starts.back()], 1e-6 * std::abs(p_first));
  const double s_max = std::clamp(1.3 * max_ratio, 1e-3, 0.9);
  const double g = std::max(max_dtau / (2 * (1 + max_ratio / s_max)), 1e-9);
  double accumulated = 0, efold_strain = 0;
  for (std::size_t j = 1; j < n; ++j) {
    accumulated += std::abs(s.shear_strain[j] - s.shear_strain[j - 1]);
    const bool start_of_cycle = s.cycle[j] != s.cycle[j - 1];
    if (efold_strain == 0 && start_of_cycle &&
        std::abs(s.pressure[j] - steady) < std::abs(p_first - steady) / std::exp(1.0)) {
      efold_strain = accumulated;
    }
  }
  if (efold_strain == 0) efold_strain = std::max(accumulated, 1e-12);
  guess[0] = g;
  guess[1] = s_max;
  guess[2] = std::max(max_dp / 2, 1e-6 * g);
  guess[3] = 2 * g / (steady * s_max);
  guess[4] = 1 / efold_strain;
  guess[5] = steady;
  guess[6] = std::max(p_first, 1e-12);
  guess[7] = s.shear_stress.front();
  guess[8] = 0;
  return guess;
}

}  // namespace detail

/// Fits the chosen variant to the traces (replicas of one protocol, or a single run).
inline fit_result fit(const std::vector<trace_data>& traces, const fit_options& options) {
  if (traces.empty()) throw invalid_input("the fit needs at least one trace");
  if (options.points_per_cycle < 1) {
    throw invalid_input(
        detail::concat("points per cycle must be positive, got ", options.points_per_cycle));
  }
  if (options.starts < 1) {
    throw invalid_input(detail::concat("the fit needs at least one start, got ", options.starts));
  }
  if (options.first_cycle < 0) {
    throw invalid_input(
        detail::concat("first cycle must be non-negative, got ", options.first_cycle));
  }
  int last = options.last_cycle;
  if (last < 0) {
    last = 0;
    for (const auto& t : traces) last = std::max(last, t.cycle.back());
  }
  if (last < options.first_cycle) {
    throw invalid_input(
        detail::concat("the cycle range ", options.first_cycle, " to ", last, " is empty"));
  }
  for (const auto& t : traces) {
    for (double ev : t.volumetric_strain) {
      if (std::abs(ev) > 1e-8) {
        throw invalid_input(detail::concat("trace '", t.source,
                                           "' is not isochoric (eps_xx + eps_yy = ", ev,
                                           "): the fit integrates the model with delta eps_v = 0"));
      }
    }
  }
  fit_result result;
  result.model = options.model;
  result.names = fit_parameter_names();
  result.first_cycle = options.first_cycle;
  result.last_cycle = last;
  result.points_per_cycle = options.points_per_cycle;
  for (const auto& t : traces) {
    int samples = 0;
    result.series.push_back(
        detail::select_range(t, options.first_cycle, last, options.points_per_cycle, samples));
    if (result.samples_per_cycle != 0 && samples != result.samples_per_cycle) {
      throw invalid_input("the replicas have different numbers of samples per cycle");
    }
    result.samples_per_cycle = samples;
  }
  const auto& series = result.series;

  // Weights.
  std::vector<double> all_p, all_tau;
  for (const auto& s : series)
    for (std::size_t j : s.compared)
      all_p.push_back(s.pressure[j]), all_tau.push_back(s.shear_stress[j]);
  double var_p = 0, var_tau = 0;
  weighting used = weighting::range;
  const bool aligned = series.size() >= 2 && [&] {
    for (const auto& s : series) {
      if (s.shear_strain.size() != series[0].shear_strain.size()) return false;
      for (std::size_t j = 0; j < s.shear_strain.size(); ++j)
        if (std::abs(s.shear_strain[j] - series[0].shear_strain[j]) > 1e-9) return false;
    }
    return true;
  }();
  const auto try_replicas = [&] {
    const double m = static_cast<double>(series.size());
    std::size_t n = 0;
    double sp = 0, st = 0;
    for (std::size_t j : series[0].compared) {
      double mp = 0, mt = 0;
      for (const auto& s : series) mp += s.pressure[j] / m, mt += s.shear_stress[j] / m;
      for (const auto& s : series) {
        sp += (s.pressure[j] - mp) * (s.pressure[j] - mp) / (m - 1);
        st += (s.shear_stress[j] - mt) * (s.shear_stress[j] - mt) / (m - 1);
      }
      ++n;
    }
    var_p = sp / static_cast<double>(n);
    var_tau = st / static_cast<double>(n);
    used = weighting::replicas;
  };
  const auto try_cycles = [&] {
    double sp = 0, st = 0;
    for (const auto& s : series) {
      sp += detail::cycle_scatter(s, s.pressure, result.samples_per_cycle);
      st += detail::cycle_scatter(s, s.shear_stress, result.samples_per_cycle);
    }
    var_p = sp / static_cast<double>(series.size());
    var_tau = st / static_cast<double>(series.size());
    used = weighting::cycles;
  };
  const int cycles_in_range = last - options.first_cycle + 1;
  switch (options.weights) {
    case weighting::replicas:
      if (!aligned) {
        throw invalid_input("replica weights need at least two traces on the same strain path");
      }
      try_replicas();
      break;
    case weighting::cycles:
      if (cycles_in_range < 3) throw invalid_input("cycle weights need at least three cycles");
      try_cycles();
      break;
    case weighting::range:
      break;
    case weighting::automatic:
      if (aligned)
        try_replicas();
      else if (cycles_in_range >= 3)
        try_cycles();
      break;
  }
  const double range_p = detail::range_of(all_p), range_tau = detail::range_of(all_tau);
  const double tiny = 1e-24;
  if (!(var_p > tiny * range_p * range_p) || !(var_tau > tiny * range_tau * range_tau)) {
    used = weighting::range;  // noise-free data: the scatter says nothing
  }
  if (used == weighting::range) {
    var_p = range_p > 0 ? range_p * range_p : 1;
    var_tau = range_tau > 0 ? range_tau * range_tau : 1;
  }
  result.weighting_used = used;
  result.noise_pressure = std::sqrt(var_p);
  result.noise_shear_stress = std::sqrt(var_tau);

  // B: not identifiable from isochoric data.
  result.bulk_modulus = options.bulk_modulus;
  result.bulk_modulus_note =
      options.bulk_modulus
          ? "B measured on the packing (moduli file); not fitted: isochoric data (delta eps_v = 0) "
            "do not depend on B"
          : "B is not identifiable from isochoric data (delta eps_v = 0, B never enters); give "
            "the packing's moduli to carry it";

  // Start, free set.
  std::vector<double> guess = detail::data_guess(series[0]);
  for (const auto& [name, value] : options.start) guess[detail::parameter_index(name)] = value;
  std::vector<char> free(9, 0);
  for (std::size_t i = 0; i < 9; ++i) free[i] = detail::variant_has(options.model, i) ? 1 : 0;
  for (const auto& name : options.fixed) free[detail::parameter_index(name)] = 0;
  if (options.model.variant == variant_kind::original) guess[4] = 0;
  detail::fit_problem problem;
  problem.choice = options.model;
  problem.series = &series;
  problem.sqrt_weight_pressure = 1 / std::sqrt(var_p);
  problem.sqrt_weight_shear_stress = 1 / std::sqrt(var_tau);
  problem.integration = options.integration;
  for (const auto& s : series) problem.count += 2 * s.compared.size();
  for (std::size_t i = 0; i < 9; ++i)
    if (free[i]) problem.free.push_back(i);
  if (problem.free.empty()) throw invalid_input("every fit parameter is fixed: nothing to fit");
  if (problem.count <= problem.free.size()) {
    throw invalid_input(detail::concat("the fit has ", problem.count, " residuals for ",
                                       problem.free.size(), " parameters"));
  }
  parameter_set base;
  base.bulk_modulus = options.bulk_modulus;
  for (std::size_t i = 0; i < 9; ++i) detail::set_parameter(base, i, guess[i]);
  for (std::size_t i : problem.free) {
    const double v = guess[i];
    const detail::transform t = detail::transform_of(i);
    if ((t == detail::transform::log && !(v > 0)) ||
        (t == detail::transform::logistic && !(v > 0 && v < 1)) || !std::isfinite(v)) {
      throw invalid_input(
          detail::concat("start value of ", result.names[i], " is ", v, ", outside its range"));
    }
  }
  problem.base = base;
  const int p = static_cast<int>(problem.free.size());
  const int m = static_cast<int>(problem.count);

  // Starts.
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd best_u;
  double best_chi2 = std::numeric_limits<double>::infinity();
  Eigen::LevenbergMarquardtSpace::Status best_status = Eigen::LevenbergMarquardtSpace::NotStarted;
  for (int start = 0; start < options.starts; ++start) {
    Eigen::VectorXd u(p);
    fit_start record;
    record.initial = guess;
    for (int i = 0; i < p; ++i) {
      const std::size_t index = problem.free[static_cast<std::size_t>(i)];
      double value = guess[index];
      if (start > 0) {
        const detail::transform t = detail::transform_of(index);
        if (t == detail::transform::identity)
          value += 0.3 * normal(rng) * (std::abs(value) + 1e-3);
        else if (t == detail::transform::logistic)
          value = std::clamp(value * std::exp(0.3 * normal(rng)), 1e-4, 0.95);
        else
          value *= std::exp(0.5 * normal(rng));
      }
      record.initial[index] = value;
      u[i] = detail::to_internal(detail::transform_of(index), value);
    }
    const int before = problem.evaluations;
    detail::lm_functor functor(problem, p, m);
    Eigen::LevenbergMarquardt<detail::lm_functor> lm(functor);
    lm.setMaxfev(options.max_evaluations);
    lm.setFtol(1e-12);
    lm.setXtol(1e-10);
    const Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(u);
    Eigen::VectorXd r;
    const bool ok = problem.residuals(u, r);
    record.chi2 = ok ? r.squaredNorm() : std::numeric_limits<double>::infinity();
    record.status = detail::lm_status(status);
    record.evaluations = problem.evaluations - before;
    result.starts.push_back(record);
    if (record.chi2 < best_chi2) {
      best_chi2 = record.chi2;
      best_u = u;
      best_status = status;
    }
  }
  result.evaluations = problem.evaluations;
  if (!std::isfinite(best_chi2)) {
    throw run_error("the fit failed: the model left its domain from every start");
  }
  result.status = detail::lm_status(best_status);
  result.converged = detail::lm_converged(best_status);
  result.parameters = problem.assemble(best_u);
  // The variant's own view (the improved model fills in the tied β_A).
  with_model(options.model, result.parameters,
             [&](const auto& model) { result.parameters = model.parameters(); });
  result.parameters.bulk_modulus = options.bulk_modulus;
  for (std::size_t i = 0; i < 9; ++i)
    result.values.push_back(detail::get_parameter(result.parameters, i));
  result.free = free;
  result.chi2 = best_chi2;
  result.residuals = problem.count;
  result.reduced_chi2 = best_chi2 / static_cast<double>(m - p);

  // Covariance from the weighted Jacobian in internal coordinates.
  Eigen::MatrixXd jac;
  result.uncertainties.assign(9, 0.0);
  for (std::size_t i : problem.free) result.free_names.push_back(result.names[i]);
  if (problem.jacobian(best_u, jac)) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(jac, Eigen::ComputeThinV);
    const Eigen::VectorXd sv = svd.singularValues();
    const double cutoff = 1e-10 * sv[0];
    Eigen::VectorXd inverse_square(sv.size());
    std::vector<bool> weak(static_cast<std::size_t>(p), false);
    for (Eigen::Index k = 0; k < sv.size(); ++k) {
      if (sv[k] > cutoff) {
        inverse_square[k] = 1 / (sv[k] * sv[k]);
      } else {
        inverse_square[k] = 0;
        for (Eigen::Index i = 0; i < p; ++i)
          if (std::abs(svd.matrixV()(i, k)) > 0.1) weak[static_cast<std::size_t>(i)] = true;
      }
    }
    const Eigen::MatrixXd v = svd.matrixV();
    const Eigen::MatrixXd cov_internal =
        result.reduced_chi2 * v * inverse_square.asDiagonal() * v.transpose();
    Eigen::VectorXd slope(p);
    for (int i = 0; i < p; ++i) {
      const std::size_t index = problem.free[static_cast<std::size_t>(i)];
      slope[i] = detail::internal_slope(detail::transform_of(index), best_u[i]);
    }
    result.covariance = slope.asDiagonal() * cov_internal * slope.asDiagonal();
    result.correlation = Eigen::MatrixXd::Identity(p, p);
    for (int i = 0; i < p; ++i) {
      const std::size_t index = problem.free[static_cast<std::size_t>(i)];
      const double sd = std::sqrt(result.covariance(i, i));
      result.uncertainties[index] =
          weak[static_cast<std::size_t>(i)] ? std::numeric_limits<double>::quiet_NaN() : sd;
      if (weak[static_cast<std::size_t>(i)]) result.unidentifiable.push_back(result.names[index]);
      for (int j = 0; j < p; ++j) {
        const double d = std::sqrt(result.covariance(i, i) * result.covariance(j, j));
        result.correlation(i, j) = d > 0 ? result.covariance(i, j) / d : (i == j ? 1.0 : 0.0);
      }
    }
    // The improved model's tied β_A = 2G/(σ^h_steady s_max): propagate (G, s_max, σ^h_steady).
    if (options.model.variant == variant_kind::improved) {
      Eigen::VectorXd gradient = Eigen::VectorXd::Zero(p);
      const double beta = result.values[3];
      for (int i = 0; i < p; ++i) {
        const std::size_t index = problem.free[static_cast<std::size_t>(i)];
        if (index == 0) gradient[i] = beta / result.values[0];
        if (index == 1) gradient[i] = -beta / result.values[1];
        if (index == 5) gradient[i] = -beta / result.values[5];
      }
      result.uncertainties[3] = std::sqrt(gradient.dot(result.covariance * gradient));
    }
  } else {
    for (std::size_t i : problem.free) {
      result.uncertainties[i] = std::numeric_limits<double>::quiet_NaN();
      result.unidentifiable.push_back(result.names[i]);
    }
  }

  // Unweighted misfit and the model at every row, for plots.
  problem.curves(result.parameters, result.model_curves);
  double sp = 0, st = 0;
  std::size_t n = 0;
  for (std::size_t s = 0; s < series.size(); ++s) {
    for (std::size_t j : series[s].compared) {
      const double dp = result.model_curves[s][j].pressure - series[s].pressure[j];
      const double dt = result.model_curves[s][j].shear_stress - series[s].shear_stress[j];
      sp += dp * dp;
      st += dt * dt;
      ++n;
    }
  }
  result.rms_pressure = std::sqrt(sp / static_cast<double>(n));
  result.rms_shear_stress = std::sqrt(st / static_cast<double>(n));
  return result;
}

}  // namespace granum::model
