// Prints the scenario hash of each scenario file given, for python_worker_hash: one line per file,
// "<protocol-2 hash> <protocol-1 hash> <path>". Exit 2 when a file does not load.

#include <iostream>

#include "common/protocol.hpp"
#include "common/scenario.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: print_scenario_hash SCENARIO.json...\n";
    return 2;
  }
  for (int i = 1; i < argc; ++i) {
    try {
      const gripfarm::Scenario s = gripfarm::load_scenario(argv[i]);
      std::cout << gripfarm::scenario_hash_for_protocol(s, gripfarm::kProtocolVersion) << ' '
                << gripfarm::scenario_hash_for_protocol(s, 1) << ' ' << argv[i] << '\n';
    } catch (const std::exception& e) {
      std::cerr << "print_scenario_hash: " << e.what() << '\n';
      return 2;
    }
  }
  return 0;
}
