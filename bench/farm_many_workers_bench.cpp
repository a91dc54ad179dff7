// Scaling to 200 evaluation slots: a coordinator and 10 `gripfarm worker --slots 20` processes
// (200 child processes), every evaluation sleeping 100 ms, so the ideal is 2000 evaluations/s.
// Steady-state (no generation barrier) measures the farm's throughput against that ideal
// (target >= 95%); generational also pays for the slowest of each generation's 200 sleeps.
// Not a test.

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

extern char** environ;

namespace {

pid_t spawn_gripfarm(std::vector<std::string> args) {
  args.insert(args.begin(), GRIPFARM_BINARY);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

/// Runs one scenario on 200 slots; returns the run directory.
std::filesystem::path run_on_200_slots(const std::filesystem::path& dir, const std::string& algorithm) {
  const nlohmann::json scenario{
      {"name", "200 slots"}, {"objective", "synthetic"}, {"dimension", 8}, {"seed", 5}, {"timeout_s", 10},
      {"synthetic", {{"function", "sphere"}, {"mean_sleep_s", 0.1}, {"distribution", "constant"}}},
      {"ga", {{"algorithm", algorithm}, {"population_size", 200}, {"generations", 12}, {"max_evaluations", 4000},
              {"fitness_limit", -1e300}, {"stall_generations", 1000000}}}};
  const auto file = dir / (algorithm + ".json");
  std::ofstream(file) << scenario.dump();
  const std::string endpoint = "ipc://" + (dir / (algorithm + ".sock")).string();
  // Workers first: they keep trying the endpoint, so all slots are there from the start.
  std::vector<pid_t> workers;
  for (int i = 0; i < 10; ++i) workers.push_back(spawn_gripfarm({"worker", "--connect", endpoint, "--slots", "20"}));
  const pid_t coordinator = spawn_gripfarm({"coordinator", "--scenario", file.string(), "--bind", endpoint,
                                            "--run-dir", (dir / algorithm).string(), "--quiet"});
  waitpid(coordinator, nullptr, 0);
  for (pid_t w : workers) kill(w, SIGTERM);
  for (pid_t w : workers) waitpid(w, nullptr, 0);
  return dir / algorithm;
}

std::vector<nlohmann::json> lines_of(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

}  // namespace

int main() {
  const auto dir = std::filesystem::temp_directory_path() / "gripfarm-many-workers-bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);

  {
    const auto run = run_on_200_slots(dir, "steady_state");
    nlohmann::json result;
    std::ifstream(run / "result.json") >> result;
    // Simulated evaluations only (duplicates answered from the cache are free), over the whole
    // coordinator run including the workers joining.
    const double rate = result.at("simulated").get<double>() / result.at("wall_time_s").get<double>();
    std::printf("steady_state, 200 slots x 100 ms: %lld simulated in %.2f s = %.0f evaluations/s (ideal 2000) = %.1f%% of ideal\n",
                result.at("simulated").get<long long>(), result.at("wall_time_s").get<double>(), rate, 100 * rate / 2000);
  }
  {
    const auto run = run_on_200_slots(dir, "ga");
    const auto history = lines_of(run / "history.jsonl");
    const double per_generation = (history.back().at("elapsed_s").get<double>() - history.front().at("elapsed_s").get<double>()) /
                                  static_cast<double>(history.size() - 1);
    double slowest = 0;  // the mean over generations of their slowest evaluation is the real floor
    for (const auto& j : lines_of(run / "journal.jsonl")) {
      if (j.at("type") == "result") slowest = std::max(slowest, j.at("result").at("wall_time_s").get<double>());
    }
    std::printf("generational, population 200: %.1f ms per generation (ideal 100 ms, slowest single sleep %.1f ms) = %.1f%% of ideal\n",
                per_generation * 1000, slowest * 1000, 100 * 0.1 / per_generation);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
