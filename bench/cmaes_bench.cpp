// Every GripFarm optimiser against pagmo2's cmaes and sga at equal evaluation budgets, seeds
// 1-10, median (min, max) of the best fitness:
//   analytic (default): 8-D Rastrigin (±5.12), Rosenbrock (±2.048) and the rotated ellipsoid of
//     condition 1e6 (±5.12), about 20,000 evaluations each; then the checks of
//     docs/optimizers.md (PASS/FAIL lines).
//   --gripper [evals=1500] [seeds=10] [scenario ...]: the bundled gripper scenarios (all but
//   sphere, the
//     cylinder's twin, and prism45, which nothing holds), simulated in-process in two forked
//     processes; best fitness and the best design's F_hold. GRIPFARM_BENCH_ALGOS="ga,cmaes"
//     keeps only the rows of those names; GRIPFARM_BENCH_RESULTS=DIR keeps each run's result
//     there and continues an interrupted invocation.
//   build/bench/cmaes_bench            build/bench/cmaes_bench --gripper 500 10 box polygon
// Without pagmo2 at configure time its rows are left out.

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/child_process.hpp"
#include "common/objectives.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "worker/simulate.hpp"

#ifdef GRIPFARM_HAVE_PAGMO
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/sga.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#endif

namespace {

using namespace gripfarm;

struct Problem {
  std::string name;
  Bounds bounds;
  Objective objective;
  long long budget;
  const Scenario* scenario{nullptr};  ///< gripper problems: for F_hold of the best design
};

struct Outcome {
  double best{0};
  long long evaluations{0};
  GeneVector genes;
};

struct Algorithm {
  std::string name;
  std::string settings;
  std::function<Outcome(const Problem&, int seed)> run;
  bool analytic_only{false};  ///< extra settings not run on the (costly) gripper scenarios
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

constexpr double kNoLimit = -std::numeric_limits<double>::infinity();

// Ours: `configure` sets the options for the problem's budget; steady_state gets 4 workers.
Algorithm ours(std::string name, std::string settings,
               std::function<GaOptions(const Problem&)> configure) {
  return {name, settings, [name, configure](const Problem& p, int seed) {
            const GaOptions o = configure(p);
            auto optimizer = make_optimizer(o, p.bounds, static_cast<std::uint64_t>(seed));
            Outcome out;
            out.evaluations =
                drive(*optimizer, p.objective, o.algorithm == "steady_state" ? 4 : SIZE_MAX);
            out.best = optimizer->best_fitness();
            out.genes = optimizer->best_genes();
            return out;
          }};
}

#ifdef GRIPFARM_HAVE_PAGMO
struct Udp {
  Objective objective;
  Bounds bounds;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return {objective(x)}; }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {bounds.lower, bounds.upper};
  }
};

Outcome pagmo_run(const Problem& p, unsigned pop, const pagmo::algorithm& algorithm,
                  unsigned seed) {
  pagmo::problem problem{Udp{p.objective, p.bounds}};
  pagmo::population population{problem, pop, seed};
  population = algorithm.evolve(population);
  return {population.champion_f()[0], static_cast<long long>(population.get_problem().get_fevals()),
          population.champion_x()};
}
#endif

/// CMA-ES with its defaults over the problem's whole budget; the rows below vary one option.
GaOptions cmaes_options(const Problem& p) {
  GaOptions o;
  o.algorithm = "cmaes";
  o.fitness_limit = kNoLimit;
  o.max_evaluations = p.budget;
  return o;
}

std::vector<Algorithm> algorithms() {
  std::vector<Algorithm> a;
  // ga: the analytic bench's 200-population setting; on the gripper the scenario's own ga block.
  a.push_back(ours("ga", "analytic: pop 200, elite 10, cf 0.6; gripper: scenario's ga block",
                   [](const Problem& p) {
                     GaOptions o = p.scenario ? p.scenario->ga : GaOptions{};
                     o.algorithm = "ga";
                     if (!p.scenario) {
                       o.population_size = 200;
                       o.elite_count = 10;
                       o.crossover_fraction = 0.6;
                     }
                     o.fitness_limit = kNoLimit;
                     o.stall_generations = 1000000;  // run the whole budget
                     const long long fresh = o.population_size - o.elite_count;
                     o.generations = static_cast<int>(1 + (p.budget - o.population_size) / fresh);
                     return o;
                   }));
  a.push_back(ours("ivakpour", "pop 200 (gripper: 30), stall rule kept", [](const Problem& p) {
    GaOptions o;
    o.algorithm = "ivakpour";
    o.population_size = p.scenario ? 30 : 200;
    o.fitness_limit = kNoLimit;
    o.generations = static_cast<int>(1 + (p.budget - o.population_size) / (o.population_size - 2));
    return o;
  }));
  a.push_back(ours("random", "batches of 200", [](const Problem& p) {
    GaOptions o;
    o.algorithm = "random";
    o.population_size = 200;
    o.fitness_limit = kNoLimit;
    o.max_evaluations = p.budget;
    return o;
  }));
  a.push_back(
      ours("steady_state", "pop 200 (gripper: 30), cf 0.6, 4 workers", [](const Problem& p) {
        GaOptions o;
        o.algorithm = "steady_state";
        o.population_size = p.scenario ? 30 : 200;
        o.fitness_limit = kNoLimit;
        o.max_evaluations = p.budget;
        return o;
      }));
  a.push_back(ours("cmaes",
                   "defaults: sigma0 0.5, lambda max(10, budget / 125), IPOP <= 9 restarts",
                   cmaes_options));
  a.push_back(
      ours("cmaes", "tutorial: sigma0 0.3, lambda 10 (the defaults before)", [](const Problem& p) {
        GaOptions o = cmaes_options(p);
        o.sigma0 = 0.3;
        o.lambda = 10;
        return o;
      }));
  a.push_back(ours("cmaes", "active, lambda 10, otherwise defaults", [](const Problem& p) {
    GaOptions o = cmaes_options(p);
    o.active = true;
    o.lambda = 10;
    return o;
  }));
  a.back().analytic_only = true;
  a.push_back(ours("cmaes", "lambda 10, sigma0 0.5, tol_x = tol_fun = 0 (as pagmo's row below)",
                   [](const Problem& p) {
                     GaOptions o = cmaes_options(p);
                     o.lambda = 10;
                     o.tol_x = 0;
                     o.tol_fun = 0;
                     return o;
                   }));
  a.back().analytic_only = true;
#ifdef GRIPFARM_HAVE_PAGMO
  a.push_back({"pagmo2 cmaes", "pop 10, sigma0 0.5, ftol = xtol = 1e-6, no restarts",
               [](const Problem& p, int seed) {
                 const auto gens = static_cast<unsigned>((p.budget - 10) / 10);
                 return pagmo_run(
                     p, 10,
                     pagmo::algorithm{pagmo::cmaes{gens, -1, -1, -1, -1, 0.5, 1e-6, 1e-6, false,
                                                   true, static_cast<unsigned>(seed)}},
                     static_cast<unsigned>(seed));
               }});
  a.push_back({"pagmo2 cmaes", "pop 10, sigma0 0.5, ftol = xtol = 0, no restarts",
               [](const Problem& p, int seed) {
                 const auto gens = static_cast<unsigned>((p.budget - 10) / 10);
                 return pagmo_run(
                     p, 10,
                     pagmo::algorithm{pagmo::cmaes{gens, -1, -1, -1, -1, 0.5, 0, 0, false, true,
                                                   static_cast<unsigned>(seed)}},
                     static_cast<unsigned>(seed));
               }});
  a.back().analytic_only = true;
  a.push_back({"pagmo2 sga", "pop 200 (gripper: 30), defaults", [](const Problem& p, int seed) {
                 const unsigned pop = p.scenario ? 30 : 200;
                 const auto gens = static_cast<unsigned>((p.budget - pop) / pop);
                 return pagmo_run(p, pop,
                                  pagmo::algorithm{pagmo::sga{
                                      gens, .9, 1., .02, 1., 2u, "exponential", "polynomial",
                                      "tournament", static_cast<unsigned>(seed)}},
                                  static_cast<unsigned>(seed));
               }});
#endif
  return a;
}

struct Cell {
  std::vector<double> best, f_hold;
  std::vector<double> evaluations;
  std::vector<double> to_target;  ///< analytic: evaluations until f <= kTarget (inf: never)
};

/// The analytic problems' target for "evaluations to reach the optimum" (COCO-style running time).
constexpr double kTarget = 1e-10;

/// Runs `algo` on `problem` counting the evaluations until the objective first reaches kTarget.
Outcome run_counted(const Algorithm& algo, const Problem& problem, int seed, double& to_target) {
  auto calls = std::make_shared<long long>(0);
  auto hit = std::make_shared<long long>(-1);
  Problem counted = problem;
  counted.objective = [f = problem.objective, calls, hit](std::span<const double> x) {
    const double v = f(x);
    ++*calls;
    if (*hit < 0 && v <= kTarget) *hit = *calls;
    return v;
  };
  const Outcome o = algo.run(counted, seed);
  to_target = *hit < 0 ? std::numeric_limits<double>::infinity() : static_cast<double>(*hit);
  return o;
}

void print_table(const std::vector<Problem>& problems, const std::vector<Algorithm>& algos,
                 std::map<std::pair<int, int>, Cell>& cells, bool gripper) {
  for (std::size_t p = 0; p < problems.size(); ++p) {
    std::printf("\n%s (budget %lld)\n", problems[p].name.c_str(), problems[p].budget);
    std::printf("| algorithm | settings | median | min | max |%s evals (median) |\n",
                gripper ? " F_hold median (N) |" : " evals to 1e-10 (median) |");
    std::printf("|---|---|---|---|---|---|---|\n");
    for (std::size_t a = 0; a < algos.size(); ++a) {
      Cell& c = cells[{static_cast<int>(a), static_cast<int>(p)}];
      std::printf("| %s | %s | %.3g | %.3g | %.3g |", algos[a].name.c_str(),
                  algos[a].settings.c_str(), median(c.best),
                  *std::min_element(c.best.begin(), c.best.end()),
                  *std::max_element(c.best.begin(), c.best.end()));
      if (gripper) std::printf(" %.4g |", median(c.f_hold));
      if (!gripper) std::printf(" %.0f |", median(c.to_target));
      std::printf(" %.0f |\n", median(c.evaluations));
    }
  }
}

/// Two-sided p-value of the Mann-Whitney U test (normal approximation with continuity and tie
/// corrections; adequate from about 8 samples a side): could a and b come from one distribution?
double mann_whitney_p(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<std::pair<double, int>> all;
  for (double v : a) all.push_back({v, 0});
  for (double v : b) all.push_back({v, 1});
  std::sort(all.begin(), all.end());
  const double n = static_cast<double>(all.size());
  double rank_sum_a = 0, ties = 0;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j].first == all[i].first) ++j;
    const double t = static_cast<double>(j - i), mid_rank = (i + 1 + j) / 2.0;
    for (std::size_t k = i; k < j; ++k) {
      if (all[k].second == 0) rank_sum_a += mid_rank;
    }
    ties += t * t * t - t;
    i = j;
  }
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double u = rank_sum_a - na * (na + 1) / 2, mean = na * nb / 2;
  const double var = na * nb / 12 * ((n + 1) - ties / (n * (n - 1)));
  if (var <= 0) return 1;
  const double z = std::max(0.0, std::abs(u - mean) - 0.5) / std::sqrt(var);
  return std::erfc(z / std::sqrt(2.0));
}

double med(std::map<std::pair<int, int>, Cell>& cells, int a, int p) {
  return median(cells[{a, p}].best);
}

int find(const std::vector<Algorithm>& algos, const std::string& name,
         const std::string& settings) {
  for (std::size_t i = 0; i < algos.size(); ++i) {
    if (algos[i].name == name && algos[i].settings.starts_with(settings)) {
      return static_cast<int>(i);
    }
  }
  throw std::logic_error("no row " + name + " " + settings);
}

/// Medians below this are the optimum found to floating-point rounding (1e-30 against 1e-29 on
/// Rosenbrock, 1e-131 against 1e-132 on the ellipsoid): compared as equal.
constexpr double kSolved = 1e-20;
double solved_floor(double f) { return std::max(f, kSolved); }

void check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "PASS" : "FAIL", what.c_str());
}

int analytic() {
  const Bounds cube{GeneVector(8, -5.12), GeneVector(8, 5.12)};
  const Bounds narrow{GeneVector(8, -2.048), GeneVector(8, 2.048)};
  const std::vector<Problem> problems{
      {"Rastrigin-8", cube, [](std::span<const double> x) { return rastrigin(x); }, 20000},
      {"Rosenbrock-8", narrow, [](std::span<const double> x) { return rosenbrock(x); }, 20000},
      {"rotated ellipsoid-8 (condition 1e6)", cube,
       [](std::span<const double> x) { return rotated_ellipsoid(x); }, 20000}};
  const std::vector<Algorithm> algos = algorithms();
  std::map<std::pair<int, int>, Cell> cells;
  for (std::size_t a = 0; a < algos.size(); ++a) {
    for (std::size_t p = 0; p < problems.size(); ++p) {
      Cell& c = cells[{static_cast<int>(a), static_cast<int>(p)}];
      for (int seed = 1; seed <= 10; ++seed) {
        double to_target = 0;
        const Outcome o = run_counted(algos[a], problems[p], seed, to_target);
        c.best.push_back(o.best);
        c.evaluations.push_back(static_cast<double>(o.evaluations));
        c.to_target.push_back(to_target);
      }
    }
  }
  std::printf("Best fitness over seeds 1-10\n");
  print_table(problems, algos, cells, false);

  std::printf("\n");
  const int cm = find(algos, "cmaes", "defaults:");
  check(med(cells, cm, 0) <= 0.1, "cmaes (defaults) median <= 0.1 on Rastrigin-8");
#ifdef GRIPFARM_HAVE_PAGMO
  const int cm_tol0 = find(algos, "cmaes", "lambda 10, sigma0 0.5, tol_x = tol_fun = 0");
  const int pc = find(algos, "pagmo2 cmaes", "pop 10, sigma0 0.5, ftol = xtol = 1e-6");
  const int pc_tol0 = find(algos, "pagmo2 cmaes", "pop 10, sigma0 0.5, ftol = xtol = 0");
  for (int p : {1, 2}) {
    check(
        med(cells, cm, p) <= med(cells, pc, p),
        "cmaes (defaults) median <= pagmo2 cmaes' (its default tolerances) on " + problems[p].name);
    check(solved_floor(med(cells, cm_tol0, p)) <= solved_floor(med(cells, pc_tol0, p)),
          "cmaes (tolerances 0) median <= pagmo2 cmaes' (tolerances 0; below 1e-20 equal) on " +
              problems[p].name);
  }
  // "Beats": a lower median best; where both sides solve the problem to rounding, fewer
  // evaluations (median) to reach 1e-10.
  for (int p = 0; p < 3; ++p) {
    const double inf = std::numeric_limits<double>::infinity();
    double best_ours = inf, best_pagmo = inf, fastest_ours = inf, fastest_pagmo = inf;
    for (std::size_t a = 0; a < algos.size(); ++a) {
      const bool pagmo = algos[a].name.starts_with("pagmo2");
      double& best = pagmo ? best_pagmo : best_ours;
      double& fastest = pagmo ? fastest_pagmo : fastest_ours;
      best = std::min(best, solved_floor(med(cells, static_cast<int>(a), p)));
      fastest = std::min(fastest, median(cells[{static_cast<int>(a), p}].to_target));
    }
    if (best_ours == kSolved && best_pagmo == kSolved) {
      check(fastest_ours < fastest_pagmo,
            "both solve " + problems[p].name +
                " to rounding; ours in fewer evaluations to 1e-10 (" +
                std::to_string(static_cast<long long>(fastest_ours)) + " vs " +
                std::to_string(static_cast<long long>(fastest_pagmo)) + ")");
    } else {
      check(best_ours < best_pagmo, "our best median < pagmo2's best on " + problems[p].name);
    }
  }
#endif
  return 0;
}

int gripper(long long budget, int seeds, std::vector<std::string> names) {
  if (names.empty()) names = {"cylinder", "prism30", "prism15", "box", "polygon"};
  std::vector<Scenario> scenarios;
  for (const auto& n : names) {
    scenarios.push_back(
        load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + n + ".json"));
  }
  std::vector<Problem> problems;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Scenario* s = &scenarios[i];
    problems.push_back({names[i], s->bounds,
                        [s](std::span<const double> x) {
                          std::array<double, kGeneCount> a{};
                          std::copy(x.begin(), x.end(), a.begin());
                          return simulate_gripper(*s, Genes::from_array(a)).fitness;
                        },
                        budget, s});
  }
  std::vector<Algorithm> algos = algorithms();
  std::erase_if(algos, [](const Algorithm& a) { return a.analytic_only; });
  if (const char* only = std::getenv("GRIPFARM_BENCH_ALGOS")) {  // e.g. "ga,cmaes,pagmo2 cmaes"
    const std::string list = std::string(",") + only + ",";
    std::erase_if(algos, [&](const Algorithm& a) {
      return list.find("," + a.name + ",") == std::string::npos;
    });
  }
  // Each finished run is one line "algorithm-row problem seed best f_hold evaluations" in a file
  // per process under the results directory; with GRIPFARM_BENCH_RESULTS=DIR an interrupted
  // invocation with the same rows and scenarios continues there (runs are deterministic, so a
  // line already there is what the run would give again).
  const char* results_env = std::getenv("GRIPFARM_BENCH_RESULTS");
  const std::filesystem::path dir =
      results_env ? results_env : "/tmp/cmaes_bench." + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  struct Line {
    int a{}, p{}, seed{};
    double best{}, f_hold{};
    long long evaluations{};
  };
  const auto read_lines = [&dir] {  // a run found twice (an earlier invocation's) counts once
    std::vector<Line> lines;
    std::set<std::array<int, 3>> seen;
    for (const auto& file : std::filesystem::directory_iterator(dir)) {
      std::ifstream in(file.path());
      std::string text;
      while (std::getline(in, text)) {
        std::istringstream l(text);
        Line line;
        std::string best, hold;
        if (l >> line.a >> line.p >> line.seed >> best >> hold >> line.evaluations) {
          line.best = std::strtod(best.c_str(), nullptr);
          line.f_hold = std::strtod(hold.c_str(), nullptr);
          if (seen.insert({line.a, line.p, line.seed}).second) lines.push_back(line);
        }
      }
    }
    return lines;
  };
  std::set<std::array<int, 3>> done;
  for (const Line& l : read_lines()) done.insert({l.a, l.p, l.seed});
  struct Task {
    int a, p, seed;
  };
  std::vector<Task> tasks;
  for (int p = 0; p < static_cast<int>(problems.size()); ++p) {
    for (int a = 0; a < static_cast<int>(algos.size()); ++a) {
      for (int seed = 1; seed <= seeds; ++seed) {
        if (!done.contains({a, p, seed})) tasks.push_back({a, p, seed});
      }
    }
  }
  std::printf("results in %s: %zu runs there, %zu to do\n", dir.c_str(), done.size(), tasks.size());
  std::fflush(stdout);
  constexpr int kProcesses = 2;
  std::vector<ChildProcess> children;
  for (int k = 0; k < kProcesses; ++k) {
    children.emplace_back(ChildOptions{}, [&](const ChildEnds&) {
      std::ofstream out(dir / (std::to_string(getppid()) + "." + std::to_string(k)));
      for (std::size_t t = k; t < tasks.size(); t += kProcesses) {
        const Task& task = tasks[t];
        const Outcome o = algos[task.a].run(problems[task.p], task.seed);
        std::array<double, kGeneCount> g{};
        std::copy(o.genes.begin(), o.genes.end(), g.begin());
        const double f_hold = simulate_gripper(scenarios[task.p], Genes::from_array(g)).f_hold_n;
        out << task.a << ' ' << task.p << ' ' << task.seed << ' ' << std::hexfloat << o.best << ' '
            << f_hold << ' ' << std::dec << o.evaluations << '\n'
            << std::flush;
      }
      return 0;
    });
  }
  for (ChildProcess& child : children) child.wait();
  std::map<std::pair<int, int>, Cell> cells;
  for (const Line& l : read_lines()) {
    if (l.a >= static_cast<int>(algos.size()) || l.p >= static_cast<int>(problems.size()) ||
        l.seed > seeds) {
      continue;  // from an invocation with more rows, scenarios or seeds
    }
    Cell& c = cells[{l.a, l.p}];
    c.best.push_back(l.best);
    c.f_hold.push_back(l.f_hold);
    c.evaluations.push_back(static_cast<double>(l.evaluations));
  }
  std::printf("Gripper scenarios, best fitness (F_weight / F_hold, minimised) over seeds 1-%d\n",
              seeds);
  print_table(problems, algos, cells, true);
  // "Tied-best": not worse than the row with the best median by a Mann-Whitney test at 5 %.
  std::printf("\nbest median, and the rows tied with it (Mann-Whitney p >= 0.05):\n");
  std::vector<std::vector<bool>> tied_best(problems.size(), std::vector<bool>(algos.size(), true));
  for (int p = 0; p < static_cast<int>(problems.size()); ++p) {
    int best = 0;
    for (int a = 1; a < static_cast<int>(algos.size()); ++a) {
      if (med(cells, a, p) < med(cells, best, p)) best = a;
    }
    std::printf("  %s: best %s (%s); tied:", problems[p].name.c_str(), algos[best].name.c_str(),
                algos[best].settings.c_str());
    for (int a = 0; a < static_cast<int>(algos.size()); ++a) {
      if (a == best) continue;
      const double pv = mann_whitney_p(cells[{a, p}].best, cells[{best, p}].best);
      if (pv >= 0.05) {
        std::printf(" %s [%s] p %.2f;", algos[a].name.c_str(), algos[a].settings.c_str(), pv);
      } else {
        tied_best[p][a] = false;
      }
    }
    std::printf("\n");
  }
  // The default is what each bundled scenario names in its ga block; its first row is the
  // algorithm's default settings.
  int not_default_tied = 0;
  std::string chosen;
  for (int p = 0; p < static_cast<int>(problems.size()); ++p) {
    const std::string& algorithm = scenarios[p].ga.algorithm;
    chosen += (p ? ", " : "") + problems[p].name + ": " + algorithm;
    const auto row = std::find_if(algos.begin(), algos.end(),
                                  [&](const Algorithm& a) { return a.name == algorithm; });
    if (row == algos.end()) continue;  // not run in this invocation (GRIPFARM_BENCH_ALGOS)
    if (!tied_best[p][row - algos.begin()]) ++not_default_tied;
  }
  check(not_default_tied == 0, "each scenario's default algorithm (" + chosen +
                                   ") is best or tied-best on it (" +
                                   std::to_string(not_default_tied) + " not)");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--gripper") {
    return gripper(argc > 2 ? std::atoll(argv[2]) : 1500, argc > 3 ? std::atoi(argv[3]) : 10,
                   std::vector<std::string>(argv + std::min(argc, 4), argv + argc));
  }
  return analytic();
}
