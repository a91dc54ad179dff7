// gripfarm: evolves passive grippers. Subcommands are registered from cli/*_command.cpp.

#include <iostream>

#include "cli/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"GripFarm: evolve passive hot-melt-adhesive grippers in simulation"};
  app.require_subcommand(1);
  int exit_code = 0;
  gripfarm::cli::register_eval_command(app, exit_code);
  gripfarm::cli::register_farm_commands(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "gripfarm: error: " << e.what() << "\n";
    return 2;
  }
  return exit_code;
}
