#pragma once
// The worker tests' way to simulate a bundled scenario's example design, or given genes, with
// `--set`-style overrides.

#include <string>
#include <vector>

#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::test {

inline Scenario bundled(const std::string& name, const std::vector<std::string>& overrides = {}) {
  return load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json",
                       overrides);
}

inline EvalResult simulate_example(const std::string& name,
                                   const std::vector<std::string>& overrides = {}) {
  const Scenario s = bundled(name, overrides);
  return simulate_gripper(s, *s.example_genes);
}

inline EvalResult simulate_genes(const std::string& scenario, const std::string& genes,
                                 const std::vector<std::string>& overrides = {}) {
  return simulate_gripper(bundled(scenario, overrides), Genes::parse_csv(genes));
}

}  // namespace gripfarm::test
