// Scaling to 200 evaluation slots: a coordinator and 10 `gripfarm worker --slots 20` processes
// (200 child processes), every evaluation sleeping 100 ms, so the ideal is 2000 evaluations/s.
// Not a test. What it measures, and why:
//  * The 200 evaluation processes, 10 workers and the coordinator share the machine (2 cores on
//    the development VM). Starting them (200 forks) takes ~0.5 s of CPU there, before the first
//    result; that is the bench's own start-up, not farm throughput, so the figures are taken
//    from the moment the first window of results (population_size of them) is complete, i.e.
//    when all 200 slots are busy, to the end. The whole-run figure is printed as well.
//  * steady_state: simulated evaluations (cache hits are free and excluded) per second over that
//    span, against 2000/s (200 slots / 100 ms).
//  * generational: wall time per generation (history elapsed_s), against two floors: the nominal
//    100 ms, and the honest one, the slowest sleep of each generation as measured inside the
//    evaluation (journal wall_time_s), averaged over the same generations: a generation cannot
//    end before its slowest evaluation does.

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/gripfarm_process.hpp"
#include "coordinator/run/journal.hpp"

namespace {

using gripfarm::bench::spawn_gripfarm;

/// Runs one scenario on 200 slots; returns the run directory.
std::filesystem::path run_on_200_slots(const std::filesystem::path& dir,
                                       const std::string& algorithm) {
  const nlohmann::json scenario{
      {"name", "200 slots"},
      {"objective", "synthetic"},
      {"dimension", 8},
      {"seed", 5},
      {"timeout_s", 10},
      {"synthetic", {{"function", "sphere"}, {"mean_sleep_s", 0.1}, {"distribution", "constant"}}},
      {"ga",
       {{"algorithm", algorithm},
        {"population_size", 200},
        {"generations", 12},
        {"max_evaluations", 4000},
        {"fitness_limit", -1e300},
        {"stall_generations", 1000000}}}};
  const auto file = dir / (algorithm + ".json");
  std::ofstream(file) << scenario.dump();
  const std::string endpoint = "ipc://" + (dir / (algorithm + ".sock")).string();
  // Workers first: they keep trying the endpoint, so all slots are there from the start.
  std::vector<pid_t> workers;
  for (int i = 0; i < 10; ++i)
    workers.push_back(spawn_gripfarm({"worker", "--connect", endpoint, "--slots", "20"}));
  const pid_t coordinator =
      spawn_gripfarm({"coordinator", "--scenario", file.string(), "--bind", endpoint, "--run-dir",
                      (dir / algorithm).string(), "--quiet"});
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
    const double whole =
        result.at("simulated").get<double>() / result.at("wall_time_s").get<double>();
    const auto history = lines_of(run / "history.jsonl");
    const auto& first = history.front();
    const auto& last = history.back();
    const double span = last.at("elapsed_s").get<double>() - first.at("elapsed_s").get<double>();
    const double simulated =
        last.at("simulated").get<double>() - first.at("simulated").get<double>();
    const double rate = simulated / span;
    std::printf(
        "steady_state, 200 slots x 100 ms: %.0f simulated in %.3f s after all slots were busy = "
        "%.0f evaluations/s "
        "(ideal 2000) = %.1f%% of ideal; whole run incl. start-up: %lld in %.2f s = %.1f%%\n",
        simulated, span, rate, 100 * rate / 2000, result.at("simulated").get<long long>(),
        result.at("wall_time_s").get<double>(), 100 * whole / 2000);
  }
  {
    const auto run = run_on_200_slots(dir, "ga");
    const auto history = lines_of(run / "history.jsonl");
    const double per_generation = (history.back().at("elapsed_s").get<double>() -
                                   history.front().at("elapsed_s").get<double>()) /
                                  static_cast<double>(history.size() - 1);
    // Generations in the journal: results are in the order they arrived, and all results of a
    // generation arrive before any of the next (the barrier; this scenario has no crashes to
    // retry), so the k-th final result belongs to the first generation whose cumulative
    // `simulated` count (history) reaches k.
    std::vector<double> walls;
    gripfarm::ResultCache cache(1);
    gripfarm::JournalReplay replay;
    gripfarm::JournalReadOptions options;
    options.observe = [&](const gripfarm::JournalJobSeen& seen) {
      if (seen.entry != nullptr && seen.final) walls.push_back(seen.wall_time_s);
    };
    gripfarm::read_journal((run / "journal.jsonl").string(), options, cache, replay);
    std::vector<double> slowest;  // per generation
    std::size_t k = 0;
    for (const auto& row : history) {
      slowest.push_back(0);
      for (const auto upto = row.at("simulated").get<std::size_t>(); k < walls.size() && k < upto;)
        slowest.back() = std::max(slowest.back(), walls[k++]);
    }
    // history.front() is generation 0; the measured span covers generations 1 .. n-1, the last
    // history.size() - 1 segments (generation 0 is dispatched piecemeal as workers join, so it
    // spans several segments).
    double floor = 0;
    std::size_t counted = 0;
    for (std::size_t k = 0; k + 1 < history.size() && k < slowest.size(); ++k, ++counted) {
      floor += slowest[slowest.size() - 1 - k];
    }
    floor /= static_cast<double>(std::max<std::size_t>(counted, 1));
    std::printf(
        "generational, population 200: %.1f ms per generation = %.1f%% of the nominal 100 ms; "
        "mean slowest sleep per generation %.1f ms, so %.1f%% of the honest floor (farm overhead "
        "%.1f ms per generation)\n",
        per_generation * 1000, 100 * 0.1 / per_generation, floor * 1000,
        100 * floor / per_generation, (per_generation - floor) * 1000);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
