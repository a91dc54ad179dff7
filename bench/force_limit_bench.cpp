// What a force-limited robot (environment.max_push_n) does to the descent: for each bundled
// scenario and push limit, the same random designs (uniform in the bounds, seed 11) are simulated
// and the penalty reasons counted. Not a test.
//
//   build/bench/force_limit_bench [designs=400]

#include <cstdio>
#include <map>
#include <random>
#include <string>

#include "common/scenario.hpp"
#include "worker/simulate.hpp"

int main(int argc, char** argv) {
  using namespace gripfarm;
  const int designs = argc > 1 ? std::stoi(argv[1]) : 400;
  std::printf("cells: unstable / hits_ground / not_low_enough / not penalised, of the simulated\n");
  std::printf("%-9s %9s", "scenario", "simulated");
  const char* limits[] = {"inf", "2", "1", "0.5", "0.2"};
  for (const char* limit : limits)
    std::printf(" %20s", (std::string("max_push_n=") + limit).c_str());
  std::printf("\n");
  for (const char* name : {"cylinder", "prism45", "prism30", "prism15", "box", "polygon"}) {
    const std::string file = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json";
    int simulated = 0;
    std::string cells;
    for (const char* limit : limits) {
      std::vector<std::string> overrides;
      if (std::string(limit) != "inf")
        overrides.push_back(std::string("environment.max_push_n=") + limit);
      const Scenario s = load_scenario(file, overrides);
      std::mt19937_64 rng(11);
      std::map<Reason, int> count;
      simulated = 0;
      for (int k = 0; k < designs; ++k) {
        std::array<double, kGeneCount> v{};
        for (std::size_t i = 0; i < kGeneCount; ++i)
          v[i] = std::uniform_real_distribution<double>(s.bounds.lower[i], s.bounds.upper[i])(rng);
        const EvalResult r = simulate_gripper(s, Genes::from_array(v));
        if (!r.simulated) continue;
        ++simulated;
        ++count[r.reason];
      }
      char cell[64];
      std::snprintf(cell, sizeof cell, " %20s",
                    (std::to_string(count[Reason::kUnstable]) + " / " +
                     std::to_string(count[Reason::kHitsGround]) + " / " +
                     std::to_string(count[Reason::kNotLowEnough]) + " / " +
                     std::to_string(count[Reason::kNone]))
                        .c_str());
      cells += cell;
    }
    std::printf("%-9s %9d%s\n", name, simulated, cells.c_str());
  }
  return 0;
}
