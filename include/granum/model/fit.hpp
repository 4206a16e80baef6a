#pragma once
/// @file
/// Calibration of the model against particle traces (SPEC §5; reference: solvers_and_model.md
/// §B7), for any FittableModel.
///
/// Weighted nonlinear least squares along the particle run's own recorded strain:
///   χ²(θ) = Σ_k w_p (p_k − σ^h_k(θ))² + w_τ (τ_k − τ_k(θ))²
/// over K points per cycle (default 80, the seed's number) of the chosen cycles of every replica.
/// The model is integrated (odeint.hpp) along the trace's γ from the state (σ^h_0, τ_0, A_0) at
/// the first row of the range, which are fitted with the material parameters.
///
/// Weights, one per series (p and τ), from the data:
///   replicas  ≥ 2 traces on the same strain path: 1/(variance across replicas, pooled over
///   points); cycles    one trace with ≥ 3 cycles: the cycle-to-cycle scatter at fixed phase, from
///   second
///             differences across cycles, d = x_{c+1} − 2x_c + x_{c−1}, Var(noise) = ⟨d²⟩/6 (the
///             slow transient cancels to second order; the median of |d| estimates it robustly);
///   range     the fallback 1/(max − min)² of each series.
/// Parameters: the rows of parameter_fields() (parameters.hpp) that the variant fits
/// (M::fit_roles()), with their bounds and transforms (positive ones in log, s_max in logit);
/// the minimiser and the covariance are least_squares.hpp's. A tied parameter (β_A of the
/// improved model) gets the uncertainty propagated through the model's own tie, gᵀ Cov g with g
/// its gradient by central differences.
///
/// B never enters isochoric data (δε_v = 0): it is not fitted; a value measured on the packing
/// (moduli.json of the static solvers) is carried into the result, otherwise the result says so.

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/model/concepts.hpp"
#include "granum/model/least_squares.hpp"
#include "granum/model/odeint.hpp"
#include "granum/model/trace.hpp"
#include "granum/model/variants.hpp"

namespace granum::model {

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

/// Names of the model parameters in output files, in the order of fit_result::names.
inline const std::vector<std::string>& fit_parameter_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : parameter_fields()) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

struct fit_options {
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

using fit_start = least_squares_start;

struct fit_result {
  std::string model;                    ///< the variant's name()
  parameter_set parameters;             ///< the best fit (convention: granum's, SPEC §3)
  std::vector<std::string> names;       ///< fit_parameter_names()
  std::vector<std::string> units;       ///< by name
  std::vector<double> values;           ///< by name
  std::vector<char> free;               ///< fitted (1) or held (0: fixed, tied or absent)
  std::vector<char> tied;               ///< derived by the model from fitted ones (1)
  std::vector<double> uncertainties;    ///< 1σ; 0 for held, NaN for unidentifiable; tied ones
                                        ///< get the propagated 1σ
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

  /// The value of parameter `name` (fit_parameter_names()).
  double value(const std::string& name) const { return values[index(name)]; }
  double uncertainty(const std::string& name) const { return uncertainties[index(name)]; }
  bool is_free(const std::string& name) const { return free[index(name)] != 0; }
  bool is_tied(const std::string& name) const { return tied[index(name)] != 0; }

 private:
  std::size_t index(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return i;
    throw invalid_input(detail::concat("fit_result has no parameter '", name, "'"));
  }
};

namespace detail {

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

/// The noise variances of p and τ that weight χ², and how they were estimated.
struct fit_weights {
  double variance_pressure = 1, variance_shear_stress = 1;
  weighting used = weighting::range;
};

/// Replica scatter, cycle scatter or range (see the file comment), as `requested` allows.
inline fit_weights estimate_weights(const std::vector<fit_series>& series, weighting requested,
                                    int cycles_in_range, int samples_per_cycle) {
  fit_weights w;
  const bool aligned = series.size() >= 2 && [&] {
    for (const auto& s : series) {
      if (s.shear_strain.size() != series[0].shear_strain.size()) return false;
      for (std::size_t j = 0; j < s.shear_strain.size(); ++j)
        if (std::abs(s.shear_strain[j] - series[0].shear_strain[j]) > 1e-9) return false;
    }
    return true;
  }();
  const auto from_replicas = [&] {
    const double m = static_cast<double>(series.size());
    double sp = 0, st = 0;
    for (std::size_t j : series[0].compared) {
      double mp = 0, mt = 0;
      for (const auto& s : series) mp += s.pressure[j] / m, mt += s.shear_stress[j] / m;
      for (const auto& s : series) {
        sp += (s.pressure[j] - mp) * (s.pressure[j] - mp) / (m - 1);
        st += (s.shear_stress[j] - mt) * (s.shear_stress[j] - mt) / (m - 1);
      }
    }
    const double n = static_cast<double>(series[0].compared.size());
    w = {sp / n, st / n, weighting::replicas};
  };
  const auto from_cycles = [&] {
    double sp = 0, st = 0;
    for (const auto& s : series) {
      sp += cycle_scatter(s, s.pressure, samples_per_cycle);
      st += cycle_scatter(s, s.shear_stress, samples_per_cycle);
    }
    const double n = static_cast<double>(series.size());
    w = {sp / n, st / n, weighting::cycles};
  };
  switch (requested) {
    case weighting::replicas:
      if (!aligned) {
        throw invalid_input("replica weights need at least two traces on the same strain path");
      }
      from_replicas();
      break;
    case weighting::cycles:
      if (cycles_in_range < 3) throw invalid_input("cycle weights need at least three cycles");
      from_cycles();
      break;
    case weighting::range:
      break;
    case weighting::automatic:
      if (aligned)
        from_replicas();
      else if (cycles_in_range >= 3)
        from_cycles();
      break;
  }
  std::vector<double> all_p, all_tau;
  for (const auto& s : series)
    for (std::size_t j : s.compared)
      all_p.push_back(s.pressure[j]), all_tau.push_back(s.shear_stress[j]);
  const double range_p = range_of(all_p), range_tau = range_of(all_tau);
  const double tiny = 1e-24;
  if (!(w.variance_pressure > tiny * range_p * range_p) ||
      !(w.variance_shear_stress > tiny * range_tau * range_tau)) {
    w.used = weighting::range;  // noise-free data: the scatter says nothing
  }
  if (w.used == weighting::range) {
    w.variance_pressure = range_p > 0 ? range_p * range_p : 1;
    w.variance_shear_stress = range_tau > 0 ? range_tau * range_tau : 1;
  }
  return w;
}

/// The model M with parameters p along every series; false if p is outside M's domain or the
/// model leaves it on the way.
template <FittableModel M>
bool model_curves(const parameter_set& p, const std::vector<fit_series>& series,
                  const integration_options& integration,
                  std::vector<std::vector<model_point>>& out) {
  out.assign(series.size(), {});
  try {
    const M model(p);
    for (std::size_t s = 0; s < series.size(); ++s)
      out[s] = integrate(model, series[s].path, integration);
  } catch (const granum::run_error&) {
    return false;
  } catch (const granum::invalid_input&) {
    return false;
  }
  return true;
}

/// Checks the options and cuts every trace to the cycle range; returns the last cycle.
inline int select_series(const std::vector<trace_data>& traces, const fit_options& options,
                         fit_result& result) {
  if (traces.empty()) throw invalid_input("the fit needs at least one trace");
  if (options.points_per_cycle < 1) {
    throw invalid_input(
        concat("points per cycle must be positive, got ", options.points_per_cycle));
  }
  if (options.first_cycle < 0) {
    throw invalid_input(concat("first cycle must be non-negative, got ", options.first_cycle));
  }
  int last = options.last_cycle;
  if (last < 0) {
    last = 0;
    for (const auto& t : traces) last = std::max(last, t.cycle.back());
  }
  if (last < options.first_cycle) {
    throw invalid_input(concat("the cycle range ", options.first_cycle, " to ", last, " is empty"));
  }
  for (const auto& t : traces) {
    for (double ev : t.volumetric_strain) {
      if (std::abs(ev) > 1e-8) {
        throw invalid_input(concat("trace '", t.source, "' is not isochoric (eps_xx + eps_yy = ",
                                   ev, "): the fit integrates the model with delta eps_v = 0"));
      }
    }
  }
  for (const auto& t : traces) {
    int samples = 0;
    result.series.push_back(
        select_range(t, options.first_cycle, last, options.points_per_cycle, samples));
    if (result.samples_per_cycle != 0 && samples != result.samples_per_cycle) {
      throw invalid_input("the replicas have different numbers of samples per cycle");
    }
    result.samples_per_cycle = samples;
  }
  result.first_cycle = options.first_cycle;
  result.last_cycle = last;
  result.points_per_cycle = options.points_per_cycle;
  return last;
}

inline bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

/// A start from the data: σ^h_0, τ_0 from the first row, σ^h_steady from the last cycle start,
/// s_max above the largest |τ/p|, G and A_max from the steepest slopes, β_p from the e-folding
/// of the cycle-start pressure along the accumulated |γ|; A_0 = 0 (an isotropic start).
inline parameter_set data_guess(const fit_series& s) {
  const std::size_t n = s.pressure.size();
  parameter_set guess;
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
  guess.shear_modulus = g;
  guess.max_stress_ratio = s_max;
  guess.max_anisotropy = std::max(max_dp / 2, 1e-6 * g);
  guess.anisotropy_rate = 2 * g / (steady * s_max);
  guess.pressure_rate = 1 / efold_strain;
  guess.steady_pressure = steady;
  guess.initial = {std::max(p_first, 1e-12), s.shear_stress.front(), 0};
  return guess;
}

}  // namespace detail

/// Fits the variant M to the traces (replicas of one protocol, or a single run).
template <FittableModel M>
fit_result fit(const std::vector<trace_data>& traces, const fit_options& options) {
  fit_result result;
  const int last = detail::select_series(traces, options, result);
  const auto& series = result.series;
  const detail::fit_weights weights = detail::estimate_weights(
      series, options.weights, last - options.first_cycle + 1, result.samples_per_cycle);
  result.weighting_used = weights.used;
  result.noise_pressure = std::sqrt(weights.variance_pressure);
  result.noise_shear_stress = std::sqrt(weights.variance_shear_stress);

  // The start: the data's guess for what the variant fits or ties, 0 for what it does not have,
  // then the user's values.
  const fit_roles roles = M::fit_roles();
  const parameter_set guess = detail::data_guess(series[0]);
  parameter_set start;
  for (const auto& f : parameter_fields()) {
    if (detail::contains(roles.fitted, f.name) || detail::contains(roles.tied, f.name))
      f.of(start) = f.get(guess);
  }
  for (const auto& [name, value] : options.start) {
    if (detail::contains(roles.tied, name)) {
      throw invalid_input(detail::concat(
          name, " is tied to other parameters by the model: it takes no start value"));
    }
    parameter_field_named(name).of(start) = value;
  }
  for (const auto& name : options.fixed) parameter_field_named(name);  // refuses unknown names
  start.bulk_modulus = options.bulk_modulus;

  // The table: the fitted fields, in parameter_fields() order.
  std::vector<fit_parameter> table;
  std::vector<const parameter_field*> fields;
  for (const auto& f : parameter_fields()) {
    if (!detail::contains(roles.fitted, f.name)) continue;
    table.push_back(f.row(start, detail::contains(options.fixed, f.name)));
    fields.push_back(&f);
  }
  std::size_t count = 0;
  for (const auto& s : series) count += 2 * s.compared.size();
  const double wp = 1 / std::sqrt(weights.variance_pressure);
  const double wt = 1 / std::sqrt(weights.variance_shear_stress);
  const auto assemble = [&](std::span<const double> values) {
    parameter_set p = start;
    for (std::size_t i = 0; i < fields.size(); ++i) fields[i]->of(p) = values[i];
    return p;
  };
  std::vector<std::vector<model_point>> curves;
  const auto residuals = [&](std::span<const double> values, Eigen::VectorXd& r) {
    if (!detail::model_curves<M>(assemble(values), series, options.integration, curves))
      return false;
    Eigen::Index k = 0;
    for (std::size_t s = 0; s < series.size(); ++s) {
      for (std::size_t j : series[s].compared) {
        r[k++] = wp * (curves[s][j].pressure - series[s].pressure[j]);
        r[k++] = wt * (curves[s][j].shear_stress - series[s].shear_stress[j]);
      }
    }
    return true;
  };
  least_squares_options lso;
  lso.starts = options.starts;
  lso.seed = options.seed;
  lso.max_evaluations = options.max_evaluations;
  const least_squares_result fit = least_squares(table, count, residuals, lso);

  // The variant's own view of the best parameters (tied ones filled in).
  const std::vector<double> best = fit.values();
  const M best_model(assemble(best));
  result.model = best_model.name();
  result.parameters = best_model.parameters();
  result.parameters.bulk_modulus = options.bulk_modulus;
  for (const auto& f : parameter_fields()) {
    result.names.emplace_back(f.name);
    result.units.emplace_back(f.unit);
    result.values.push_back(f.get(result.parameters));
    result.free.push_back(0);
    result.tied.push_back(detail::contains(roles.tied, f.name) ? 1 : 0);
    result.uncertainties.push_back(0);
  }
  const auto row_of = [&](std::size_t i) {
    return static_cast<std::size_t>(fields[i] - parameter_fields().data());
  };
  for (std::size_t i = 0; i < table.size(); ++i) {
    result.uncertainties[row_of(i)] = fit.uncertainties[i];
    result.free[row_of(i)] = table[i].fixed ? 0 : 1;
  }
  for (std::size_t i : fit.free) result.free_names.push_back(table[i].name);
  for (std::size_t i : fit.unidentifiable) result.unidentifiable.push_back(table[i].name);
  result.covariance = fit.covariance;
  result.correlation = fit.correlation;
  // Tied parameters: σ² = gᵀ Cov g, g = ∂(tied)/∂(free) through the model's tie.
  for (std::size_t t = 0; t < result.names.size(); ++t) {
    if (!result.tied[t]) continue;
    if (!fit.covariance_available) {
      result.uncertainties[t] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const parameter_field& f = parameter_fields()[t];
    Eigen::VectorXd gradient(static_cast<Eigen::Index>(fit.free.size()));
    for (std::size_t k = 0; k < fit.free.size(); ++k) {
      const std::size_t i = fit.free[k];
      // a central difference that stays inside the parameter's bounds (a rate fitted to ~0 sits
      // just above its lower bound of 0)
      const fit_parameter& q = table[i];
      double h = 1e-6 * std::max(std::abs(best[i]), 1e-12);
      if (std::isfinite(q.lower)) h = std::min(h, 0.5 * (best[i] - q.lower));
      if (std::isfinite(q.upper)) h = std::min(h, 0.5 * (q.upper - best[i]));
      std::vector<double> up = best, down = best;
      up[i] += h;
      down[i] -= h;
      gradient[Eigen::Index(k)] =
          (f.get(M(assemble(up)).parameters()) - f.get(M(assemble(down)).parameters())) / (2 * h);
    }
    result.uncertainties[t] = std::sqrt(gradient.dot(fit.covariance * gradient));
  }
  result.chi2 = fit.chi2;
  result.reduced_chi2 = fit.reduced_chi2;
  result.residuals = fit.residuals;
  result.converged = fit.converged;
  result.status = fit.status;
  result.evaluations = fit.evaluations;
  result.starts = fit.starts;

  // B: not identifiable from isochoric data.
  result.bulk_modulus = options.bulk_modulus;
  result.bulk_modulus_note =
      options.bulk_modulus
          ? "B measured on the packing (moduli file); not fitted: isochoric data (delta eps_v = 0) "
            "do not depend on B"
          : "B is not identifiable from isochoric data (delta eps_v = 0, B never enters); give "
            "the packing's moduli to carry it";

  // Unweighted misfit and the model at every row, for plots.
  detail::model_curves<M>(result.parameters, series, options.integration, result.model_curves);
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

/// The same with the variant chosen at run time.
inline fit_result fit(const model_choice& choice, const std::vector<trace_data>& traces,
                      const fit_options& options) {
  return with_model_type(
      choice, [&](auto type) { return fit<typename decltype(type)::type>(traces, options); });
}

}  // namespace granum::model
