#include "worker/evaluate.hpp"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>

#include "common/objectives.hpp"
#include "common/robust_objective.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {

namespace {

/// A number in [0, 1) fixed by the genes and a salt, so injected faults are reproducible.
double genes_uniform(const std::vector<double>& genes, std::uint64_t salt) {
  std::uint64_t h = 1469598103934665603ULL ^ salt;
  for (double g : genes) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &g, sizeof bits);
    h = (h ^ bits) * 1099511628211ULL;
    h ^= h >> 29;
  }
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

void inject_faults(const FaultSpec& fault, const std::vector<double>& genes) {
  if (fault.crash_probability > 0 && genes_uniform(genes, 0xC7A5) < fault.crash_probability) {
    std::abort();
  }
  if (fault.hang_probability > 0 && genes_uniform(genes, 0x4A46) < fault.hang_probability) {
    while (true) std::this_thread::sleep_for(std::chrono::hours(1));
  }
}

double synthetic_sleep_s(const SyntheticSpec& syn, const std::vector<double>& genes) {
  if (syn.distribution == "constant") return syn.mean_sleep_s;
  const double u = std::max(genes_uniform(genes, 0x5EED), 1e-12);
  if (syn.distribution == "exponential") return -syn.mean_sleep_s * std::log(u);
  // Pareto with the given shape a and mean mean_sleep_s: x_m = mean (a - 1) / a.
  const double a = syn.pareto_shape;
  const double x_m = syn.mean_sleep_s * (a - 1) / a;
  return x_m / std::pow(u, 1.0 / a);
}

EvalResult analytic_result(double fitness, double lift_threshold) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  r.lift = fitness <= lift_threshold;
  return r;
}

}  // namespace

EvalResult evaluate(const Scenario& scenario, const std::vector<double>& genes) {
  if (has_cases(scenario) || !scenario.extra_genes.empty()) {
    // A variant job (the design's values, then the variant's index) or a design with extra
    // genes (common/robust_objective.hpp, common/extra_genes.hpp); the plain design below is
    // simulated with the scenario itself, without a copy.
    const VariantCase c = gripper_case(scenario, genes);  // names a wrong count, index or extra
    check_gene_ranges(gripper_genes(genes), "genes");     // the design's, before a build error
    inject_faults(scenario.fault, genes);
    const auto start = std::chrono::steady_clock::now();
    EvalResult result = simulate_gripper(c.scenario, c.genes);
    result.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  }
  if (genes.size() != static_cast<std::size_t>(scenario.dimension)) {
    throw std::invalid_argument("genes: expected " + std::to_string(scenario.dimension) +
                                " values, got " + std::to_string(genes.size()));
  }
  for (std::size_t i = 0; i < genes.size(); ++i) {
    if (!std::isfinite(genes[i])) {
      throw std::invalid_argument("genes[" + std::to_string(i) + "]: must be a finite number");
    }
  }
  inject_faults(scenario.fault, genes);
  const auto start = std::chrono::steady_clock::now();
  EvalResult result;
  if (scenario.is_gripper()) {
    std::array<double, kGeneCount> values{};
    std::copy(genes.begin(), genes.end(), values.begin());
    // A worker answers genes outside the physical ranges with bad_job, before ODE sees them.
    check_gene_ranges(Genes::from_array(values), "genes");
    result = simulate_gripper(scenario, Genes::from_array(values));
  } else if (scenario.objective == "synthetic") {
    std::this_thread::sleep_for(
        std::chrono::duration<double>(synthetic_sleep_s(scenario.synthetic, genes)));
    result = analytic_result(analytic_objective(scenario.synthetic.function, genes),
                             scenario.lift_threshold);
  } else {
    result =
        analytic_result(analytic_objective(scenario.objective, genes), scenario.lift_threshold);
  }
  result.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace gripfarm
