// Parallel efficiency of the farm with real gripper simulations: `gripfarm run` on the bundled
// cylinder scenario (population 40, 25 generations) with 1 worker and with one worker per core,
// whole process. Efficiency = rate(N) / (N * rate(1)), rates in simulated evaluations per second,
// each the median of three runs. It is split into two factors: the farm's utilisation (the
// evaluations' own wall time, from the journal, over N x the run's wall time) and the hardware's
// scaling (how much slower one simulation runs when all cores are busy). Not a test.
//
//   build/bench/farm_parallel_efficiency_bench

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

namespace {

using gripfarm::bench::run_gripfarm;

struct Figures {
  double rate{0};         ///< simulated evaluations per second, whole process
  double utilisation{0};  ///< sum of evaluation wall times / (workers x run wall time)
  double mean_eval_s{0};  ///< mean wall time of one evaluation
};

/// Sum and count of the evaluation wall times of a run's final results.
std::pair<double, int> evaluation_time(const std::filesystem::path& journal) {
  std::ifstream in(journal);
  double sum = 0;
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || j.value("type", "") != "result") continue;
    for (const auto& r : j.value("results", nlohmann::json::array())) {  // docs/journal.md
      const bool final = r.is_array() ? r.size() < 5 || r[4].get<bool>() : r.value("final", false);
      if (!final) continue;
      sum += r.is_array() ? r[2].get<double>() : r.value("wall_time_s", 0.0);
      ++n;
    }
  }
  return {sum, n};
}

/// Median figures (by rate) of three runs with `workers` local workers.
Figures median_figures(const std::filesystem::path& dir, int workers) {
  std::vector<Figures> runs;
  for (int i = 0; i < 3; ++i) {
    const auto run_dir = dir / (std::string("w") + std::to_string(workers) + "-" + std::to_string(i));
    const auto start = std::chrono::steady_clock::now();
    const int code = run_gripfarm(
        {"run", "--scenario", std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json",
         "--workers", std::to_string(workers), "--run-dir", run_dir.string(), "--quiet", "--set",
         "ga.population_size=40", "--set", "ga.generations=25", "--set", "ga.fitness_limit=-1",
         "--set", "ga.stall_generations=1000"});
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
    runs.push_back({simulated / wall, eval_s / (workers * wall), eval_s / std::max(n, 1)});
    std::printf(
        "%d worker(s), run %d: %.0f simulations in %.2f s = %.1f /s, utilisation %.1f %%, %.2f ms "
        "each\n",
        workers, i + 1, simulated, wall, simulated / wall, 100 * runs.back().utilisation,
        1e3 * runs.back().mean_eval_s);
  }
  std::sort(runs.begin(), runs.end(),
            [](const Figures& a, const Figures& b) { return a.rate < b.rate; });
  return runs[1];
}

}  // namespace

int main() {
  const auto dir = std::filesystem::temp_directory_path() / "gripfarm-parallel-efficiency-bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const int cores = std::max(2L, sysconf(_SC_NPROCESSORS_ONLN));
  const Figures one = median_figures(dir, 1);
  const Figures many = median_figures(dir, cores);
  std::printf(
      "median rate: 1 worker %.1f /s, %d workers %.1f /s: parallel efficiency %.1f %% (target >= "
      "90 %%)\n",
      one.rate, cores, many.rate, 100 * many.rate / (cores * one.rate));
  std::printf("  farm utilisation: %.1f %% with 1 worker, %.1f %% with %d\n", 100 * one.utilisation,
              100 * many.utilisation, cores);
  std::printf(
      "  hardware scaling: one simulation takes %.2f ms alone, %.2f ms with %d running (%.1f %%)\n",
      1e3 * one.mean_eval_s, 1e3 * many.mean_eval_s, cores,
      100 * one.mean_eval_s / many.mean_eval_s);
  std::filesystem::remove_all(dir);
  return 0;
}
