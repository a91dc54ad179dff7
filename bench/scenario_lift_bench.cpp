// Does the default optimisation find grippers that really hold? For every bundled scenario:
// `gripfarm run` with two local workers and the scenario's own settings, then `gripfarm eval` on
// the result's best genes (a fresh process, as a user would check it). Prints the best F_hold,
// the safety factor F_hold / F_weight, whether the 2D slice alone holds, the lift verdict,
// evaluations and wall time. Not a test.
//
//   build/bench/scenario_lift_bench [--seed N] [scenario ...]

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/gripfarm_process.hpp"

namespace {

/// Runs gripfarm with `args`, its standard output into `out_path`; returns the exit status.
int run_to_file(std::vector<std::string> args, const std::filesystem::path& out_path) {
  const std::string command = [&] {
    std::string c = GRIPFARM_BINARY;
    for (const auto& a : args) c += " '" + a + "'";
    return c + " > '" + out_path.string() + "'";
  }();
  return std::system(command.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::string seed = "1";
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--seed" && i + 1 < argc) {
      seed = argv[++i];
    } else {
      names.push_back(arg);
    }
  }
  if (names.empty())
    names = {"cylinder", "sphere", "prism45", "prism30", "prism15", "box", "polygon"};
  const auto dir = std::filesystem::temp_directory_path() /
                   ("gripfarm-lift-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::printf("%-9s %10s %10s %8s %8s %5s %6s %8s %8s  %s\n", "scenario", "fitness", "F_hold_N",
              "W_N", "safety", "lift", "2D", "evals", "wall_s", "best genes");
  for (const std::string& name : names) {
    const std::string scenario = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json";
    const auto run_dir = dir / name;
    const auto start = std::chrono::steady_clock::now();
    const int code =
        gripfarm::bench::run_gripfarm({"run", "--scenario", scenario, "--workers", "2", "--run-dir",
                                       run_dir.string(), "--seed", seed, "--quiet"});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (code != 0) {
      std::printf("%-9s gripfarm run exited %d\n", name.c_str(), code);
      continue;
    }
    std::ifstream in(run_dir / "result.json");
    const auto result = nlohmann::json::parse(in);
    const auto& g = result["best_genes"];
    std::ostringstream genes;
    genes.precision(17);
    for (const char* k : {"l1", "w1", "l2", "w2", "l3", "w3", "alpha", "beta"})
      genes << (genes.tellp() > 0 ? "," : "") << g[k].get<double>();
    const auto eval_path = dir / (name + "-eval.json");
    if (run_to_file({"eval", "--scenario", scenario, "--genes", genes.str()}, eval_path) != 0) {
      std::printf("%-9s gripfarm eval failed\n", name.c_str());
      continue;
    }
    std::ifstream ein(eval_path);
    const auto e = nlohmann::json::parse(ein);
    std::printf("%-9s %10.4g %10.4g %8.4f %8.3f %5s %6s %8d %8.1f  %s\n", name.c_str(),
                e["fitness"].get<double>(), e["f_hold_n"].get<double>(),
                e["f_weight_n"].get<double>(), e["safety_factor"].get<double>(),
                e["lift"].get<bool>() ? "yes" : "no", e["holds_2d"].get<bool>() ? "yes" : "no",
                result["evaluations"].get<int>(), wall, genes.str().c_str());
  }
  std::filesystem::remove_all(dir);
  return 0;
}
