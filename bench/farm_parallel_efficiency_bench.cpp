// Parallel efficiency of the farm with real gripper simulations: the default cylinder run
// (`gripfarm run --scenario scenarios/cylinder.json`, cmaes, lambda 24) with 1 worker, with one
// worker per core and with 16 slots (8 workers x 2 slots), whole process, for the plain cmaes and
// for cmaes_overlap side by side. Efficiency = rate(N) / (N * rate(1)), rates in simulated
// evaluations per second, each the median of three runs. It is split into two factors: the
// farm's busy-slot share (the evaluations' own wall time, from the journal, over slots x the
// run's wall time) and the hardware's scaling (how much slower one simulation runs when all cores
// are busy). A run's result does not depend on the number of workers, so 1 and N workers
// simulate the same designs and their wall times compare directly. Not a test.
//
//   build/bench/farm_parallel_efficiency_bench [ALGORITHM...]   (default: cmaes cmaes_overlap)

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/gripfarm_process.hpp"
#include "coordinator/run/journal.hpp"

namespace {

using gripfarm::bench::run_gripfarm;

struct Figures {
  double wall_s{0};       ///< the run's wall time
  double rate{0};         ///< simulated evaluations per second, whole process
  double utilisation{0};  ///< sum of evaluation wall times / (slots x run wall time)
  double mean_eval_s{0};  ///< mean wall time of one evaluation
};

/// Sum and count of the evaluation wall times of a run's final results.
std::pair<double, int> evaluation_time(const std::filesystem::path& journal) {
  double sum = 0;
  int n = 0;
  gripfarm::ResultCache cache(1);
  gripfarm::JournalReplay replay;
  gripfarm::JournalReadOptions options;
  options.observe = [&](const gripfarm::JournalJobSeen& seen) {
    if (seen.entry == nullptr || !seen.final) return;
    sum += seen.wall_time_s;
    ++n;
  };
  gripfarm::read_journal(journal.string(), options, cache, replay);
  return {sum, n};
}

/// Median figures (by rate) of three default cylinder runs of `algorithm` with `workers` local
/// workers of `slots` slots each.
Figures median_figures(const std::filesystem::path& dir, const std::string& algorithm,
                       int workers, int slots) {
  std::vector<Figures> runs;
  for (int i = 0; i < 3; ++i) {
    const auto run_dir = dir / (algorithm + "-w" + std::to_string(workers) + "x" +
                                std::to_string(slots) + "-" + std::to_string(i));
    const auto start = std::chrono::steady_clock::now();
    const int code = run_gripfarm(
        {"run", "--scenario", std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json",
         "--workers", std::to_string(workers), "--slots", std::to_string(slots), "--run-dir",
         run_dir.string(), "--quiet", "--set", "ga.algorithm=\"" + algorithm + "\""});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (code != 0) {
      std::fprintf(stderr, "gripfarm run failed (%d)\n", code);
      std::exit(1);
    }
    nlohmann::json result;
    std::ifstream(run_dir / "result.json") >> result;
    const double simulated = result.at("simulated").get<double>();
    const auto [eval_s, n] = evaluation_time(run_dir / "journal.jsonl");
    runs.push_back({wall, simulated / wall, eval_s / (workers * slots * wall),
                    eval_s / std::max(n, 1)});
    std::printf(
        "%s, %d worker(s) x %d slot(s), run %d: %.0f simulations in %.2f s = %.1f /s, busy %.1f "
        "%%, %.2f ms each\n",
        algorithm.c_str(), workers, slots, i + 1, simulated, wall, simulated / wall,
        100 * runs.back().utilisation, 1e3 * runs.back().mean_eval_s);
    std::fflush(stdout);
  }
  std::sort(runs.begin(), runs.end(),
            [](const Figures& a, const Figures& b) { return a.rate < b.rate; });
  return runs[1];
}

struct Row {
  std::string algorithm;
  Figures one, many, sixteen;
};

}  // namespace

int main(int argc, char** argv) {
  const auto dir = std::filesystem::temp_directory_path() / "gripfarm-parallel-efficiency-bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const int cores = std::max(2L, sysconf(_SC_NPROCESSORS_ONLN));
  std::vector<std::string> algorithms(argv + 1, argv + argc);
  if (algorithms.empty()) algorithms = {"cmaes", "cmaes_overlap"};
  std::vector<Row> rows;
  for (const std::string& algorithm : algorithms) {
    rows.push_back({algorithm, median_figures(dir, algorithm, 1, 1),
                    median_figures(dir, algorithm, cores, 1), median_figures(dir, algorithm, 8, 2)});
  }
  std::printf("\nmedians of 3 runs of the default cylinder run | %s\n", [&] {
    std::string names;
    for (const Row& r : rows) names += r.algorithm + " | ";
    return names;
  }().c_str());
  const auto line = [&](const char* what, auto figure) {
    std::printf("%-46s", what);
    for (const Row& r : rows) std::printf(" | %10.1f", figure(r));
    std::printf("\n");
  };
  line("busy-slot share, 1 worker (%)", [](const Row& r) { return 100 * r.one.utilisation; });
  const std::string many = "busy-slot share, " + std::to_string(cores) + " workers (%)";
  line(many.c_str(), [](const Row& r) { return 100 * r.many.utilisation; });
  line("busy-slot share, 8 workers x 2 slots (%)",
       [](const Row& r) { return 100 * r.sixteen.utilisation; });
  const std::string ratio = "wall-time ratio 1 vs " + std::to_string(cores) + " workers";
  line(ratio.c_str(), [](const Row& r) { return r.one.wall_s / r.many.wall_s; });
  line("parallel efficiency (%)",
       [&](const Row& r) { return 100 * r.many.rate / (cores * r.one.rate); });
  line("simulations per second, 1 worker", [](const Row& r) { return r.one.rate; });
  line("simulations per second, 16 slots", [](const Row& r) { return r.sixteen.rate; });
  line("hardware scaling: solo / all-cores sim time (%)",
       [](const Row& r) { return 100 * r.one.mean_eval_s / r.many.mean_eval_s; });
  std::filesystem::remove_all(dir);
  return 0;
}
