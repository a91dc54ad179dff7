// Steady-state vs generational wall time under heavy-tailed evaluation times: synthetic sphere
// with Pareto-distributed sleeps (mean 20 ms, shape 1.5), the same evaluation budget, 8 local
// workers. Generational waits for the slowest individual of every generation; steady-state
// breeds whenever any result returns. Not a test.

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/gripfarm_process.hpp"

using gripfarm::bench::run_gripfarm;

int main() {
  const auto dir = std::filesystem::temp_directory_path() / "gripfarm-steady-state-bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  constexpr int kPopulation = 32, kGenerations = 15, kWorkers = 8;
  for (const std::string algorithm : {"ga", "steady_state"}) {
    nlohmann::json scenario{{"name", "pareto"},
                            {"objective", "synthetic"},
                            {"dimension", 8},
                            {"seed", 3},
                            {"timeout_s", 30},
                            {"synthetic",
                             {{"function", "sphere"},
                              {"mean_sleep_s", 0.02},
                              {"distribution", "pareto"},
                              {"pareto_shape", 1.5}}},
                            {"ga",
                             {{"algorithm", algorithm},
                              {"population_size", kPopulation},
                              {"generations", kGenerations},
                              {"max_evaluations", kPopulation * kGenerations},
                              {"fitness_limit", -1e300},
                              {"stall_generations", 1000000}}}};
    const auto file = dir / (algorithm + ".json");
    std::ofstream(file) << scenario.dump();
    const auto start = std::chrono::steady_clock::now();
    const int code =
        run_gripfarm({"run", "--scenario", file.string(), "--workers", std::to_string(kWorkers),
                      "--run-dir", (dir / algorithm).string(), "--quiet"});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (code != 0) return 1;
    nlohmann::json result;
    std::ifstream(dir / algorithm / "result.json") >> result;
    std::printf("%-13s %5lld evaluations (%4lld simulated) in %6.2f s, best %.4g\n",
                algorithm.c_str(), result.at("evaluations").get<long long>(),
                result.at("simulated").get<long long>(), wall,
                result.at("best_fitness").get<double>());
  }
  std::filesystem::remove_all(dir);
  return 0;
}
