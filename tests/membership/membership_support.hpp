#pragma once
// Shared by the membership tests: a coordinator on a slow synthetic scenario, readers for
// workers.jsonl and status.json, and `gripfarm status` run to completion.

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "../farm/farm_harness.hpp"

namespace gripfarm::test {

/// A generational run on the 4-D sphere whose evaluations each sleep `sleep_s` (constant), so a
/// run lasts as long as a test needs it to.
inline nlohmann::json slow_scenario(int population, int generations, double sleep_s) {
  return nlohmann::json{
      {"name", "membership-test"},
      {"objective", "synthetic"},
      {"dimension", 4},
      {"seed", 5},
      {"timeout_s", 5},
      {"synthetic",
       {{"function", "sphere"}, {"mean_sleep_s", sleep_s}, {"distribution", "constant"}}},
      {"ga",
       {{"population_size", population},
        {"generations", generations},
        {"fitness_limit", -1},
        {"stall_generations", 100000}}}};
}

/// Every line of a JSON Lines file (missing file: none).
inline std::vector<nlohmann::json> read_jsonl(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(read_file(path));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

/// Polls `predicate` every 20 ms until it holds or `timeout` passes.
template <class F>
bool eventually(F predicate, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (predicate()) return true;
    std::this_thread::sleep_for(20ms);  // polling with a deadline, not synchronisation
  }
  return predicate();
}

/// stdout and exit code of `gripfarm ARGS` (stderr goes to the test's stderr).
struct CommandOutput {
  int exit_code{-1};
  std::string out;
};
inline CommandOutput run_gripfarm(const std::vector<std::string>& args) {
  std::string command = GRIPFARM_BINARY;
  for (const auto& a : args) command += " '" + a + "'";
  CommandOutput result;
  std::FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return result;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) result.out.append(buf, n);
  const int status = ::pclose(p);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

/// Wall-clock unix seconds now.
inline double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// This build's physics id, from `gripfarm --version`.
inline std::string physics_of_this_build() {
  const auto v = run_gripfarm({"--version"});
  const auto at = v.out.find("physics ");
  return at == std::string::npos ? "" : v.out.substr(at + 8, 16);
}

}  // namespace gripfarm::test
