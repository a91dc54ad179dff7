#pragma once
// Small analytic scenarios for farm tests: no simulator, seconds at most.

#include <string>

#include <nlohmann/json.hpp>

namespace gripfarm::test {

/// A generational GA on the 4-D sphere; `sleep_s` > 0 makes it the synthetic objective with
/// exponentially distributed evaluation times of that mean, so results arrive out of order.
inline nlohmann::json sphere_scenario(int population, int generations, double sleep_s = 0.0) {
  nlohmann::json s{{"name", "farm-test"},
                   {"objective", "sphere"},
                   {"dimension", 4},
                   {"seed", 11},
                   {"timeout_s", 5},
                   {"ga",
                    {{"population_size", population},
                     {"generations", generations},
                     {"fitness_limit", -1},
                     {"stall_generations", 1000}}}};
  if (sleep_s > 0) {
    s["objective"] = "synthetic";
    s["synthetic"] = {{"function", "sphere"}, {"mean_sleep_s", sleep_s}, {"distribution", "exponential"}};
  }
  return s;
}

}  // namespace gripfarm::test
