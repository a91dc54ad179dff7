// Farm overhead with instant evaluations: 8-D Rastrigin, population 200, 100 generations,
// `gripfarm run --workers 2` as a whole process (start-up included). Prints evaluations/s of
// three runs and their median. Not a test.

#include <sys/wait.h>

#include <algorithm>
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
  const auto dir = std::filesystem::temp_directory_path() / "gripfarm-throughput-bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const nlohmann::json scenario{{"name", "throughput"},
                                {"objective", "rastrigin"},
                                {"dimension", 8},
                                {"seed", 1},
                                {"timeout_s", 10},
                                {"ga",
                                 {{"population_size", 200},
                                  {"generations", 100},
                                  {"fitness_limit", -1e300},
                                  {"stall_generations", 1000000}}}};
  std::ofstream(dir / "scenario.json") << scenario.dump();
  std::vector<double> rates;
  for (int i = 0; i < 3; ++i) {
    const auto run_dir = dir / ("run" + std::to_string(i));
    const auto start = std::chrono::steady_clock::now();
    const int code = run_gripfarm({"run", "--scenario", (dir / "scenario.json").string(),
                                   "--workers", "2", "--run-dir", run_dir.string(), "--quiet"});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (code != 0) {
      std::fprintf(stderr, "gripfarm run failed (%d)\n", code);
      return 1;
    }
    nlohmann::json result;
    std::ifstream(run_dir / "result.json") >> result;
    const double evaluations = result.at("evaluations").get<double>();
    rates.push_back(evaluations / wall);
    std::printf(
        "run %d: %.0f evaluations (%lld simulated) in %.3f s whole process = %.0f evaluations/s\n",
        i + 1, evaluations, result.at("simulated").get<long long>(), wall, evaluations / wall);
  }
  std::sort(rates.begin(), rates.end());
  std::printf("median: %.0f evaluations/s (target >= 50000)\n", rates[1]);
  std::filesystem::remove_all(dir);
  return 0;
}
