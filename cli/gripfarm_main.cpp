// gripfarm: evolves passive grippers. Subcommands are registered from cli/*_command.cpp.

#include <iostream>

#include "cli/commands.hpp"
#include "cli/heap_reserve.hpp"
#include "common/build_info.hpp"

int main(int argc, char** argv) {
  gripfarm::cli::keep_freed_heap_for_reuse();
  CLI::App app{"GripFarm: evolve passive hot-melt-adhesive grippers in simulation"};
  app.require_subcommand(1);
  int exit_code = 0;
  gripfarm::cli::register_eval_command(app, exit_code);
  gripfarm::cli::register_farm_commands(app, exit_code);
  gripfarm::cli::register_status_command(app, exit_code);
  // `--version` on the top level and on every subcommand, e.g. `gripfarm worker --version`.
  const std::string version = gripfarm::build_info_text();
  app.set_version_flag("--version", version);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    sub->set_version_flag("--version", version);
  gripfarm::cli::register_report_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the message; help and --version exit 0, every usage or validation error 2
    // (CLI11's own codes, 105 for a missing file and so on, are not part of gripfarm's interface).
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "gripfarm: error: " << e.what() << "\n";
    return 2;
  }
  return exit_code;
}
