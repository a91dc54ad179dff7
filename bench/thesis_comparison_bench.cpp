// The thesis' optimiser comparison, redone at equal budgets. The 2013 thesis ran MATLAB's ga, an
// Ivakpour GA and random search once each and kept MATLAB's GA. Here `ga`, `ivakpour` and
// `random` each get exactly --budget evaluations (results told to the optimiser) on every bundled
// scenario but sphere (the cylinder in 2D: the same numbers), for seeds 1..--seeds, with the
// scenario's own ga.* settings. Per scenario and algorithm it prints, over the seeds: the median,
// min and max of the best F_hold found (the F_hold of the run's best design; 0 when that design is
// penalised), the median best fitness, how many runs end with a design that lifts (fitness <=
// lift_threshold) and how many with one whose 2D slice holds the weight (F_hold >= F_weight; in
// brackets those whose lift did not bring the object along: worth a look), the share of
// pairs (this run, a random-search run) whose best F_hold is larger, the median CPU and wall time
// and distinct designs per run; then when each algorithm stops by itself and what it had by then.
//
// How the budget is spent. ga and ivakpour are generational and do not read max_evaluations: the
// bench asks them for at most the evaluations left, so the last generation is cut at the budget,
// and raises `generations` only if it would end a run earlier. Both carry 2 elites without
// re-evaluating them (bundled population 30: 30 + 28 per generation; the default budget
// 1,010 = 30 + 35·28 is 36 whole generations; the bundled 100 generations are 2,802). A run that
// stops by itself before the budget (ivakpour's stall rule, fixed by the method: < 1e-3 relative
// over 5 generations from generation 20 on; ga's stall_generations) is restarted from a fresh
// population with seed + 1000·k, and the best over its restarts counts. random reads
// max_evaluations = budget: uniform batches of the population size, the last one cut. A
// duplicate design (a crossover of equal parents) counts against the budget but reuses its
// result, as the coordinator's cache does. Evaluations run in-process, each run on one thread;
// independent runs in --workers forked processes, since two threads may not step ODE worlds at
// the same time (ODE's default threading implementation is one per process): the bench first
// checks that designs evaluated alone and concurrently in two processes give bit-identical
// results, and reports whether two threads of one process do.
//
//   build/bench/thesis_comparison_bench [--budget 1010] [--seeds 10] [--workers 2] [--runs]
//                                       [scenario ...]
//
// --runs also prints one line per run (best design, its genes, how its pull-out ended), in a
// fixed order, so that two invocations can be diffed (e.g. --workers 1 against --workers 2).
// Progress goes to stderr. The defaults take about 1,160 s of CPU: 10 minutes on the 2-core dev
// box with nothing else running (19 minutes beside another developer's builds and tests).

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <csignal>

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/child_process.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"
#include "coordinator/run/gene_key.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/ivakpour_ga.hpp"
#include "coordinator/optimizers/random_draws.hpp"
#include "worker/simulate.hpp"

namespace {

using namespace gripfarm;
using Clock = std::chrono::steady_clock;

constexpr long long kDefaultBudget = 1010;  // 30 + 35·28: 36 whole generations of ga/ivakpour
constexpr int kDefaultSeeds = 10;
constexpr std::uint64_t kRestartSeedStride = 1000;
const std::vector<std::string> kAlgorithms{"ga", "ivakpour", "random"};

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// Copies `text` into a fixed buffer (results live in shared memory, so no std::string).
template <std::size_t N>
void set_text(char (&buffer)[N], const std::string& text) {
  std::snprintf(buffer, N, "%s", text.c_str());
}

/// The best design of a run so far.
struct Best {
  double fitness{std::numeric_limits<double>::infinity()};
  double f_hold_n{0};  ///< 0 when the best design is penalised
  bool lift{false};
  char reason[32]{};    ///< "" when not penalised
  char pull_end[16]{};  ///< how its pull-out ended ("" without one)
  double peak_travel_mm{0};
  /// F_hold ≥ F_weight, yet the lift (1 % of the weight on) did not bring the object along: the
  /// object is caught only after it has moved, or the pull disagrees with the lift.
  bool not_lifted{false};
  std::array<double, kGeneCount> genes{};
};

void consider(Best& best, const EvalResult& r, const std::vector<double>& genes) {
  if (!(r.fitness < best.fitness)) return;
  best.fitness = r.fitness;
  best.f_hold_n = r.penalised ? 0.0 : r.f_hold_n;
  best.lift = r.lift;
  set_text(best.reason, reason_code(r.reason));
  set_text(best.pull_end, r.pullout.done ? r.pullout.end : "");
  best.peak_travel_mm = r.pullout.peak_travel_mm;
  best.not_lifted = !r.penalised && r.holds_2d && !r.pullout.lifted;
  std::copy_n(genes.begin(), kGeneCount, best.genes.begin());
}

struct RunResult {
  Best best;         ///< over the whole budget
  Best at_own_stop;  ///< when the first optimiser stopped by itself (the budget if it never did)
  long long own_stop_evaluations{0};
  char own_stop_reason[32]{};  ///< its stop_reason(), or "budget"
  int restarts{0};
  long long simulations{0};  ///< distinct designs simulated
  double wall_s{0};
  double cpu_s{0};  ///< this process's CPU time during the run (one run at a time per process)
};

/// The scenario's ga.* settings with the algorithm replaced and the budget fixed.
GaOptions options_for(const Scenario& s, const std::string& algorithm, long long budget) {
  GaOptions o = s.ga;
  o.algorithm = algorithm;
  o.max_evaluations = budget;  // read by random (and steady_state)
  if (algorithm == "ga" || algorithm == "ivakpour") {
    // Generational: P + (G − 1)·(P − elites) evaluations in G generations.
    const long long p = o.population_size;
    const long long kept = algorithm == "ga" ? o.elite_count : IvakpourGa::kElites;
    const long long fresh = std::max(1LL, p - kept);
    const long long needed = budget <= p ? 1 : 1 + (budget - p + fresh - 1) / fresh;
    if (o.generations < needed) o.generations = static_cast<int>(needed);
  }
  return o;
}

RunResult run_one(const Scenario& s, const std::string& algorithm, std::uint64_t seed,
                  long long budget) {
  const auto start = Clock::now();
  const std::clock_t cpu_start = std::clock();
  const GaOptions options = options_for(s, algorithm, budget);
  std::unordered_map<GeneKey, EvalResult, GeneKeyHash> cache;
  RunResult run;
  long long told = 0;
  for (int restart = 0; told < budget; ++restart) {
    auto optimizer = make_optimizer(options, s.bounds, seed + kRestartSeedStride * restart);
    run.restarts = restart;
    while (told < budget && !optimizer->done()) {
      const std::vector<Individual> batch = optimizer->ask(static_cast<std::size_t>(budget - told));
      if (batch.empty()) throw std::logic_error(algorithm + " handed out nothing while not done");
      for (const Individual& individual : batch) {
        const GeneKey key = gene_key(individual.genes);
        auto hit = cache.find(key);
        if (hit == cache.end()) {
          std::array<double, kGeneCount> values{};
          std::copy_n(individual.genes.begin(), kGeneCount, values.begin());
          hit = cache.emplace(key, simulate_gripper(s, Genes::from_array(values))).first;
          ++run.simulations;
        }
        optimizer->tell(individual.id, hit->second.fitness);
        consider(run.best, hit->second, individual.genes);
        ++told;
      }
    }
    if (restart == 0) {
      run.at_own_stop = run.best;
      run.own_stop_evaluations = told;
      set_text(run.own_stop_reason, optimizer->done() ? optimizer->stop_reason() : "budget");
    }
  }
  run.wall_s = seconds_since(start);
  run.cpu_s = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  return run;
}

/// Anonymous shared memory for `count` objects of T, visible to forked children.
template <typename T>
T* shared_array(std::size_t count) {
  void* memory =
      ::mmap(nullptr, sizeof(T) * count, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (memory == MAP_FAILED) throw std::runtime_error("mmap failed");
  T* items = static_cast<T*>(memory);
  for (std::size_t i = 0; i < count; ++i) new (&items[i]) T{};
  return items;
}

/// Forks `processes` children that each call work(p) and exit; true if all exited with 0.
/// `what` names the children in the message printed for one that failed.
template <typename Work>
bool in_children(int processes, const char* what, const Work& work) {
  std::fflush(nullptr);
  ChildOptions options;
  options.parent_death_signal = SIGTERM;  // do not outlive an interrupted bench
  options.orphan_exit_status = 1;
  std::vector<ChildProcess> children;
  for (int p = 0; p < processes; ++p) {
    children.emplace_back(options, [&](const ChildEnds&) {
      int code = 0;
      try {
        work(p);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s %d: %s\n", what, p, e.what());
        code = 1;
      }
      std::fflush(nullptr);
      return code;
    });
  }
  bool ok = true;
  for (ChildProcess& child : children) {
    const int status = child.wait();
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) continue;
    ok = false;
    if (WIFSIGNALED(status))
      std::fprintf(stderr, "%s: a child was %s\n", what, describe_wait_status(status).c_str());
  }
  return ok;
}

/// What identifies an evaluation's outcome, bit for bit.
struct Fingerprint {
  double fitness{0}, f_hold_n{0};
  Point2 tip_left_mm{}, tip_right_mm{};
  long long steps{-1};
  int reason{-1};
  bool operator==(const Fingerprint&) const = default;
};

Fingerprint fingerprint(const EvalResult& r) {
  return {r.fitness,      r.f_hold_n, r.tip_left_mm,
          r.tip_right_mm, r.steps,    static_cast<int>(r.reason)};
}

/// Designs that reach the pull-out (uniform in the bounds; any simulated one if too few do) are
/// evaluated alone in this process, then twice concurrently, once forwards and once backwards
/// through the list: in two worker processes (what the bench does) and on two threads of one
/// process (in a child process, so that a crash is reported instead of ending the bench).
/// Returns whether the two worker processes agree exactly with the lone evaluations.
bool concurrency_check(const std::vector<std::pair<std::string, Scenario>>& scenarios) {
  constexpr int kPerScenario = 4;
  constexpr int kAttempts = 300;
  struct Case {
    const Scenario* scenario;
    Genes genes;
    Fingerprint alone;
    bool pulled;
  };
  std::vector<Case> cases;
  Engine engine(20130601);
  for (const auto& [name, s] : scenarios) {
    int found = 0;
    std::vector<Case> fallback;  // simulated, but stopped before the pull-out
    for (int attempt = 0; attempt < kAttempts && found < kPerScenario; ++attempt) {
      std::array<double, kGeneCount> values{};
      for (std::size_t g = 0; g < kGeneCount; ++g)
        values[g] = uniform(engine, s.bounds.lower[g], s.bounds.upper[g]);
      const Genes genes = Genes::from_array(values);
      const EvalResult r = simulate_gripper(s, genes);
      if (!r.simulated) continue;
      if (!r.pullout.done) {
        fallback.push_back({&s, genes, fingerprint(r), false});
        continue;
      }
      cases.push_back({&s, genes, fingerprint(r), true});
      ++found;
    }
    for (std::size_t k = 0; found < kPerScenario && k < fallback.size(); ++k, ++found)
      cases.push_back(fallback[k]);
  }
  const std::size_t n = cases.size();
  auto evaluate_into = [&](Fingerprint* out, bool backwards) {
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = backwards ? n - 1 - k : k;
      out[i] = fingerprint(simulate_gripper(*cases[i].scenario, cases[i].genes));
    }
  };
  auto count_same = [&](const Fingerprint* a, const Fingerprint* b) {
    int same = 0;
    for (std::size_t i = 0; i < n; ++i) same += a[i] == cases[i].alone && b[i] == cases[i].alone;
    return same;
  };
  Fingerprint* shared = shared_array<Fingerprint>(4 * n);
  const bool processes_ran = in_children(2, "process check", [&](int p) {
    evaluate_into(shared + static_cast<std::size_t>(p) * n, p == 1);
  });
  const int processes_same = processes_ran ? count_same(shared, shared + n) : 0;
  const bool threads_ran = in_children(1, "thread check", [&](int) {
    std::thread forwards([&] { evaluate_into(shared + 2 * n, false); });
    std::thread backwards([&] { evaluate_into(shared + 3 * n, true); });
    forwards.join();
    backwards.join();
  });
  int pulled = 0;
  for (const Case& c : cases) pulled += c.pulled;
  std::printf(
      "Concurrency check: %zu simulated designs (%d reached the pull-out), each evaluated "
      "alone, then twice at the same time:\n",
      n, pulled);
  std::printf("  in 2 worker processes (as below): %d/%zu bit-identical\n", processes_same, n);
  if (threads_ran)
    std::printf("  on 2 threads of one process: %d/%zu bit-identical\n",
                count_same(shared + 2 * n, shared + 3 * n), n);
  else
    std::printf(
        "  on 2 threads of one process: CRASHED (ODE's default threading implementation "
        "is shared by every world of a process)\n");
  std::printf("\n");
  ::munmap(shared, sizeof(Fingerprint) * 4 * n);
  return processes_ran && processes_same == static_cast<int>(n);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

/// Share of pairs (a_i, b_j) with a_i > b_j, ties counting one half.
double beats(const std::vector<double>& a, const std::vector<double>& b) {
  double wins = 0;
  for (double x : a)
    for (double y : b) wins += x > y ? 1.0 : x == y ? 0.5 : 0.0;
  return wins / static_cast<double>(a.size() * b.size());
}

/// The shortest text that reads back as exactly `x`.
std::string shortest(double x) {
  char text[32];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(text, sizeof text, "%.*g", precision, x);
    if (std::strtod(text, nullptr) == x) break;
  }
  return text;
}

std::string with_commas(long long n) {
  std::string digits = std::to_string(n), out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

int usage(const char* program) {
  std::fprintf(stderr,
               "usage: %s [--budget N (default %lld)] [--seeds N (1..N, default %d)] "
               "[--workers N (processes, default 2)] [--runs] [scenario ...]\n",
               program, kDefaultBudget, kDefaultSeeds);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  long long budget = kDefaultBudget;
  int seeds = kDefaultSeeds;
  int workers = 2;
  bool print_runs = false;
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    try {
      if (arg == "--budget" && has_value) {
        budget = std::stoll(argv[++i]);
      } else if (arg == "--seeds" && has_value) {
        seeds = std::stoi(argv[++i]);
      } else if (arg == "--workers" && has_value) {
        workers = std::stoi(argv[++i]);
      } else if (arg == "--runs") {
        print_runs = true;
      } else if (!arg.empty() && arg[0] != '-') {
        names.push_back(arg);
      } else {
        return usage(argv[0]);
      }
    } catch (const std::exception&) {
      return usage(argv[0]);
    }
  }
  if (budget < 1 || seeds < 1 || workers < 1) return usage(argv[0]);
  if (names.empty()) names = {"cylinder", "prism45", "prism30", "prism15", "box", "polygon"};

  std::vector<std::pair<std::string, Scenario>> scenarios;
  for (const std::string& name : names) {
    try {
      scenarios.emplace_back(
          name, load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json"));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 2;
    }
  }

  const auto bench_start = Clock::now();
  const bool processes_agree = concurrency_check(scenarios);

  struct Job {
    std::size_t scenario;
    std::size_t algorithm;
    int seed;
  };
  std::vector<Job> jobs;
  for (int seed = 1; seed <= seeds; ++seed)  // seed-major: every cell progresses together
    for (std::size_t s = 0; s < scenarios.size(); ++s)
      for (std::size_t a = 0; a < kAlgorithms.size(); ++a) jobs.push_back({s, a, seed});
  // Worker processes take the next job from a shared counter and write its result into shared
  // memory (each run is single-threaded; see concurrency_check for why not threads).
  static_assert(std::atomic<std::size_t>::is_always_lock_free);
  auto* counters = shared_array<std::atomic<std::size_t>>(2);  // next job, jobs finished
  RunResult* results = shared_array<RunResult>(jobs.size());
  const bool runs_ok = in_children(workers, "worker", [&](int) {
    for (std::size_t i; (i = counters[0].fetch_add(1)) < jobs.size();) {
      const Job& job = jobs[i];
      const auto& [name, scenario] = scenarios[job.scenario];
      results[i] = run_one(scenario, kAlgorithms[job.algorithm],
                           static_cast<std::uint64_t>(job.seed), budget);
      std::fprintf(stderr, "[%zu/%zu] %s %s seed %d: %.1f s CPU, %.1f s wall\n",
                   counters[1].fetch_add(1) + 1, jobs.size(), name.c_str(),
                   kAlgorithms[job.algorithm].c_str(), job.seed, results[i].cpu_s,
                   results[i].wall_s);
    }
  });
  if (!runs_ok) {
    std::printf("A worker process failed; no table.\n");
    return 1;
  }
  const double bench_wall = seconds_since(bench_start);

  if (print_runs) {
    std::printf(
        "| scenario | algorithm | seed | best fitness | F_hold, N | reason | lift | pull "
        "end | peak at, mm | own stop | after | restarts | simulated | best genes |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const RunResult& r = results[i];
      std::string genes;
      for (const double g : r.best.genes) {
        if (!genes.empty()) genes += ',';
        genes += shortest(g);
      }
      std::printf(
          "| %s | %s | %d | %.17g | %.17g | %s | %s | %s | %.3g | %s | %lld | %d | %lld | "
          "%s |\n",
          scenarios[jobs[i].scenario].first.c_str(), kAlgorithms[jobs[i].algorithm].c_str(),
          jobs[i].seed, r.best.fitness, r.best.f_hold_n, r.best.reason[0] ? r.best.reason : "-",
          r.best.lift ? "yes" : "no", r.best.pull_end[0] ? r.best.pull_end : "-",
          r.best.peak_travel_mm, r.own_stop_reason, r.own_stop_evaluations, r.restarts,
          r.simulations, genes.c_str());
    }
    std::printf("\n");
  }

  // Collected per (scenario, algorithm), seeds in order.
  auto cell = [&](std::size_t s, std::size_t a) {
    std::vector<const RunResult*> runs;
    for (std::size_t i = 0; i < jobs.size(); ++i)
      if (jobs[i].scenario == s && jobs[i].algorithm == a) runs.push_back(&results[i]);
    return runs;
  };
  auto f_holds = [](const std::vector<const RunResult*>& runs, bool at_own_stop) {
    std::vector<double> v;
    for (const RunResult* r : runs) v.push_back((at_own_stop ? r->at_own_stop : r->best).f_hold_n);
    return v;
  };
  const std::size_t random_index = kAlgorithms.size() - 1;

  std::printf("Budget %s evaluations per run, seeds 1-%d, %d worker processes.\n\n",
              with_commas(budget).c_str(), seeds, workers);
  std::printf(
      "| scenario (F_weight) | algorithm | best F_hold, N: median | min | max | best fitness: "
      "median | runs that lift | hold F_weight in 2D (not lifted) | beats random | CPU (wall) "
      "s/run | "
      "distinct designs/run |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t s = 0; s < scenarios.size(); ++s) {
    const Scenario& scenario = scenarios[s].second;
    const double weight = scenario.object.mass_g * 1e-3 * scenario.environment.gravity_m_s2;
    const std::vector<double> random_holds = f_holds(cell(s, random_index), false);
    for (std::size_t a = 0; a < kAlgorithms.size(); ++a) {
      const auto runs = cell(s, a);
      const std::vector<double> holds = f_holds(runs, false);
      std::vector<double> fitness, cpu, wall, simulated;
      int lifts = 0, holds_weight = 0, not_lifted = 0;
      for (const RunResult* r : runs) {
        fitness.push_back(r->best.fitness);
        cpu.push_back(r->cpu_s);
        wall.push_back(r->wall_s);
        simulated.push_back(static_cast<double>(r->simulations));
        lifts += r->best.lift;
        holds_weight += r->best.f_hold_n >= weight;
        not_lifted += r->best.not_lifted;
      }
      char label[64] = "";
      if (a == 0)
        std::snprintf(label, sizeof label, "%s (%.4f N)", scenarios[s].first.c_str(), weight);
      char versus[16] = "-";
      if (a != random_index)
        std::snprintf(versus, sizeof versus, "%.2f", beats(holds, random_holds));
      std::printf(
          "| %s | %s | %.4f | %.4f | %.4f | %.4g | %d/%zu | %d (%d) | %s | %.1f (%.1f) | %.0f |\n",
          label, kAlgorithms[a].c_str(), median(holds),
          *std::min_element(holds.begin(), holds.end()),
          *std::max_element(holds.begin(), holds.end()), median(fitness), lifts, runs.size(),
          holds_weight, not_lifted, versus, median(cpu), median(wall), median(simulated));
    }
  }

  std::printf(
      "\nWhere each algorithm stops by itself (before any restart) and what it had by then:\n\n"
      "| scenario | algorithm | evaluations: median | min | max | stop reasons | best F_hold "
      "then, N: median | runs that lift then | restarts: median "
      "|\n|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t s = 0; s < scenarios.size(); ++s) {
    for (std::size_t a = 0; a < kAlgorithms.size(); ++a) {
      const auto runs = cell(s, a);
      std::vector<double> evaluations, restarts;
      std::map<std::string, int> reasons;
      int lifts = 0;
      for (const RunResult* r : runs) {
        evaluations.push_back(static_cast<double>(r->own_stop_evaluations));
        restarts.push_back(r->restarts);
        ++reasons[r->own_stop_reason];
        lifts += r->at_own_stop.lift;
      }
      std::string why;
      for (const auto& [reason, count] : reasons) {
        if (!why.empty()) why += ", ";
        why += reason + " " + std::to_string(count);
      }
      std::printf(
          "| %s | %s | %s | %s | %s | %s | %.4f | %d/%zu | %.1f |\n",
          a == 0 ? scenarios[s].first.c_str() : "", kAlgorithms[a].c_str(),
          with_commas(std::llround(median(evaluations))).c_str(),
          with_commas(std::llround(*std::min_element(evaluations.begin(), evaluations.end())))
              .c_str(),
          with_commas(std::llround(*std::max_element(evaluations.begin(), evaluations.end())))
              .c_str(),
          why.c_str(), median(f_holds(runs, true)), lifts, runs.size(), median(restarts));
    }
  }
  double cpu_total = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) cpu_total += results[i].cpu_s;
  std::printf(
      "\nWhole bench: %.0f s wall with %d worker processes; the runs took %.0f s CPU in all "
      "(%.1f min on %d idle cores).\n",
      bench_wall, workers, cpu_total, cpu_total / workers / 60, workers);
  if (!processes_agree) {
    std::printf("CONCURRENCY CHECK FAILED: results differ between one and two processes.\n");
    return 1;
  }
  return 0;
}
