#pragma once
// The worker tests' way to simulate a bundled scenario's design with `--set`-style overrides, in
// either contact model (docs/model.md, "Contact"). Tests of the thesis contact model (the
// switch that reproduces the thesis: tip samples, fixed object, no friction in the enclosure)
// use `bundled` and `simulate_example` with the designs that model's optimiser found; tests of
// the solid model (the default) use `solid_bundled` and the scenarios' own example genes.

#include <map>
#include <string>
#include <vector>

#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::test {

/// The override that selects the thesis contact model.
inline const std::string kThesisModel = "contact.model=thesis";

/// The scenario in the solid contact model (the bundled file as it is).
inline Scenario solid_bundled(const std::string& name,
                              const std::vector<std::string>& overrides = {}) {
  return load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json",
                       overrides);
}

/// The scenario in the thesis contact model.
inline Scenario bundled(const std::string& name, const std::vector<std::string>& overrides = {}) {
  std::vector<std::string> all{kThesisModel};
  all.insert(all.end(), overrides.begin(), overrides.end());
  return solid_bundled(name, all);
}

/// The best designs of the thesis contact model's cmaes runs (seed 1), which its tests were
/// written for: every one passes the checks and lifts there.
inline Genes thesis_example_genes(const std::string& name) {
  static const std::map<std::string, std::string> kGenes{
      {"box", "3.93,5.0,9.41,5.0,6.95,5.0,12.9,0.0"},
      {"cylinder", "2.81,5.0,8.69,5.0,4.8,5.0,9.47,27.03"},
      {"sphere", "2.81,5.0,8.69,5.0,4.8,5.0,9.47,27.03"},
      {"polygon", "2.56,5.0,8.4,5.0,6.02,5.0,18.94,0.0"},
      {"prism15", "1.33,5.0,10.14,5.0,6.93,5.0,19.58,7.29"},
      {"prism30", "3.26,5.0,10.14,5.0,6.9,5.0,13.69,0.42"},
      {"prism45", "5.19,2.45,10.85,4.18,11.57,3.6,25.85,12.4"},
  };
  return Genes::parse_csv(kGenes.at(name));
}

/// The thesis-model example design of a bundled scenario, simulated in the thesis model.
inline EvalResult simulate_example(const std::string& name,
                                   const std::vector<std::string>& overrides = {}) {
  return simulate_gripper(bundled(name, overrides), thesis_example_genes(name));
}

/// Given genes in the thesis model.
inline EvalResult simulate_genes(const std::string& scenario, const std::string& genes,
                                 const std::vector<std::string>& overrides = {}) {
  return simulate_gripper(bundled(scenario, overrides), Genes::parse_csv(genes));
}

/// The scenario's own example design in the solid model.
inline EvalResult solid_example(const std::string& name,
                                const std::vector<std::string>& overrides = {}) {
  const Scenario s = solid_bundled(name, overrides);
  return simulate_gripper(s, *s.example_genes);
}

}  // namespace gripfarm::test
