#pragma once
// Optimiser settings (scenario keys ga.*), modelled on MATLAB's gaoptimset where a counterpart
// exists.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace gripfarm {

class ConfigReader;

/// The optimisers ga.algorithm may name, in the order messages list them. What each one is and
/// how it is built: the table in coordinator/optimizers/algorithms.cpp, which holds these names
/// in this order (checked when it compiles); the scenario reader accepts exactly these.
inline constexpr std::array<std::string_view, 6> kAlgorithmNames{
    "ga", "ivakpour", "random", "steady_state", "cmaes", "cmaes_overlap"};

struct GaOptions {
  /// One of kAlgorithmNames.
  std::string algorithm{"ga"};
  int population_size{14};
  /// Scenario default: 5 % of population_size, rounded up (MATLAB's default).
  int elite_count{1};
  /// MATLAB's default is 0.8; 0.6 (inside the thesis' 0.4-0.7) is markedly better on Rastrigin.
  double crossover_fraction{0.6};
  int generations{200};
  /// Stop as soon as the best fitness is <= this (MATLAB FitnessLimit; -inf disables).
  double fitness_limit{0.7};
  /// Stop when the best improved by less than function_tolerance (relative) over this many
  /// generations.
  int stall_generations{50};
  double function_tolerance{1e-6};
  /// "stochastic_uniform" | "tournament" | "roulette"
  std::string selection{"stochastic_uniform"};
  int tournament_size{4};
  /// "scattered" | "intermediate" | "blend"
  std::string crossover{"scattered"};
  /// "adaptive_feasible" | "gaussian"
  std::string mutation{"adaptive_feasible"};
  /// Gaussian mutation: initial sigma as a fraction of each gene's range, and its shrink per
  /// generation (MATLAB Scale and Shrink).
  double mutation_scale{1.0};
  double mutation_shrink{1.0};
  /// Initial population range; empty means the bounds.
  std::vector<double> init_lower;
  std::vector<double> init_upper;
  /// Evaluation budget for random search and steady-state (0: population_size * generations).
  long long max_evaluations{0};
  /// CMA-ES ("cmaes"): initial step size as a share of each gene's bound width.
  double sigma0{0.5};
  /// CMA-ES: offspring per generation of the first run; 0 = max(4 + floor(3 ln n), budget / 125)
  /// (default_cmaes_lambda). IPOP doubles it.
  int lambda{0};
  /// CMA-ES: active covariance update (the tutorial's negative weights for the worse half of
  /// each generation): faster on ill-conditioned problems, but it halved the Rastrigin-8
  /// successes (docs/optimizers.md), so off by default: positive weights only.
  bool active{false};
  /// CMA-ES: IPOP restarts (each with twice the previous population) allowed after the first run.
  int restarts{9};
  /// CMA-ES restart criteria: step below tol_x (share of the width) on every axis, fitness range
  /// below tol_fun over the recent generations, condition number of C above max_condition, or no
  /// improvement of the run's best for stagnation_generations (0 = 120 + ceil(30 n / lambda)).
  double tol_x{1e-11};
  double tol_fun{1e-12};
  double max_condition{1e14};
  int stagnation_generations{0};
  /// Individuals per job message when evaluations are quick (farm batching).
  int batch_size{1};

  bool operator==(const GaOptions&) const = default;
};

/// Reads ga.* strictly (unknown keys rejected); `dimension` checks init ranges.
GaOptions read_ga_options(ConfigReader& ga, std::size_t dimension);

}  // namespace gripfarm
