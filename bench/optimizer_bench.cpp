// Compares the optimisers on 8-D Rastrigin (bounds ±5.12) with a budget of about 20,000
// evaluations over seeds 1-10: median, min and max of the best fitness found. With pagmo2
// (GRIPFARM_HAVE_PAGMO) its sga runs beside them on the same problem and budget.
//   build/bench/optimizer_bench

#include <algorithm>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "common/objectives.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/drive.hpp"

#ifdef GRIPFARM_HAVE_PAGMO
#include <pagmo/algorithms/sga.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/problems/rastrigin.hpp>
#endif

namespace {

using namespace gripfarm;

constexpr int kSeeds = 10;
constexpr std::size_t kDimension = 8;

struct Row {
  std::string name;
  std::string settings;
  std::vector<double> best;
  std::vector<long long> evaluations;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

// One of ours, driven by `workers`-sized asks (steady-state) or whole generations.
Row run_ours(const std::string& name, const std::string& settings, const GaOptions& options,
             std::size_t workers) {
  const Bounds cube{GeneVector(kDimension, -5.12), GeneVector(kDimension, 5.12)};
  Row row{name, settings, {}, {}};
  for (int seed = 1; seed <= kSeeds; ++seed) {
    auto optimizer = make_optimizer(options, cube, static_cast<std::uint64_t>(seed));
    row.evaluations.push_back(drive(
        *optimizer, [](std::span<const double> x) { return rastrigin(x); }, workers));
    row.best.push_back(optimizer->best_fitness());
  }
  return row;
}

GaOptions base(const std::string& algorithm) {
  GaOptions o;
  o.algorithm = algorithm;
  o.population_size = 200;
  o.fitness_limit = -std::numeric_limits<double>::infinity();
  return o;
}

#ifdef GRIPFARM_HAVE_PAGMO
Row run_pagmo_sga() {
  Row row{"pagmo2 sga", "pop 200, 99 gens, defaults", {}, {}};
  for (int seed = 1; seed <= kSeeds; ++seed) {
    pagmo::problem problem{pagmo::rastrigin{static_cast<unsigned>(kDimension)}};
    pagmo::population population{problem, 200u, static_cast<unsigned>(seed)};
    pagmo::algorithm algorithm{pagmo::sga{99u, .9, 1., .02, 1., 2u, "exponential", "polynomial",
                                          "tournament", static_cast<unsigned>(seed)}};
    population = algorithm.evolve(population);
    row.best.push_back(population.champion_f()[0]);
    row.evaluations.push_back(static_cast<long long>(population.get_problem().get_fevals()));
  }
  return row;
}
#endif

}  // namespace

int main() {
  std::vector<Row> rows;

  GaOptions ga = base("ga");
  ga.elite_count = 10;
  ga.crossover_fraction = 0.6;
  ga.generations = 105;
  rows.push_back(run_ours("ga", "pop 200, elite 10, cf 0.6, 105 gens", ga, SIZE_MAX));
  ga.crossover_fraction = 0.8;
  rows.push_back(run_ours("ga", "pop 200, elite 10, cf 0.8, 105 gens", ga, SIZE_MAX));

  GaOptions ivakpour = base("ivakpour");
  ivakpour.generations = 101;
  rows.push_back(run_ours("ivakpour", "pop 200, <= 101 gens (stall rule)", ivakpour, SIZE_MAX));
  ivakpour.population_size = 14;
  ivakpour.generations = 1500;
  rows.push_back(run_ours("ivakpour", "pop 14, <= 1500 gens (stall rule)", ivakpour, SIZE_MAX));

  GaOptions random = base("random");
  random.max_evaluations = 20000;
  rows.push_back(run_ours("random", "batches of 200, 20000 evals", random, SIZE_MAX));

  GaOptions steady = base("steady_state");
  steady.max_evaluations = 20000;
  rows.push_back(run_ours("steady_state", "pop 200, 20000 evals, 4 workers", steady, 4));
  steady.crossover_fraction = 0.6;
  rows.push_back(run_ours("steady_state", "pop 200, cf 0.6, 20000 evals, 4 workers", steady, 4));

#ifdef GRIPFARM_HAVE_PAGMO
  rows.push_back(run_pagmo_sga());
#else
  std::printf("(pagmo2 not found at configure time: its sga is not compared)\n");
#endif

  std::printf("8-D Rastrigin, bounds +-5.12, best fitness over seeds 1-%d\n\n", kSeeds);
  std::printf("%-13s %-42s %10s %10s %10s %11s\n", "algorithm", "settings", "median", "min", "max",
              "evals(med)");
  for (const Row& row : rows) {
    std::vector<double> evals(row.evaluations.begin(), row.evaluations.end());
    std::printf("%-13s %-42s %10.3g %10.3g %10.3g %11.0f\n", row.name.c_str(), row.settings.c_str(),
                median(row.best), *std::min_element(row.best.begin(), row.best.end()),
                *std::max_element(row.best.begin(), row.best.end()), median(evals));
  }
  return 0;
}
