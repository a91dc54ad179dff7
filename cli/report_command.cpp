// `gripfarm report RUN_DIR`: writes RUN_DIR/report.html and RUN_DIR/build.json (docs/report.md).

#include <iostream>
#include <memory>

#include "cli/commands.hpp"
#include "cli/report/report.hpp"

namespace gripfarm::cli {

void register_report_command(CLI::App& app, int& exit_code) {
  auto run_dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write RUN_DIR/report.html (one self-contained page) and RUN_DIR/build.json; "
      "works on a run still in progress");
  cmd->add_option("RUN_DIR", *run_dir, "Run directory (of gripfarm run or gripfarm coordinator)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->callback([run_dir, &exit_code] {
    const report::ReportFiles files = report::write_report(*run_dir);
    std::cout << files.html << "\n";
    if (!files.build.empty()) std::cout << files.build << "\n";
    exit_code = 0;
  });
}

}  // namespace gripfarm::cli
