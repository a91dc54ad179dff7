#pragma once
// `gripfarm report RUN_DIR`: RUN_DIR/report.html (one self-contained file: inline SVG and CSS,
// no scripts, nothing fetched) and RUN_DIR/build.json (the build sheet), both written
// atomically; works on a run still being written (docs/report.md).

#include <string>

namespace gripfarm::report {

struct ReportFiles {
  std::string html;   ///< RUN_DIR/report.html
  std::string build;  ///< RUN_DIR/build.json; "" when there is no gripper design yet
};

/// Reads the run directory and writes the report (and the build sheet). Throws
/// std::invalid_argument for a directory that is no run directory, std::runtime_error when a
/// file cannot be written.
ReportFiles write_report(const std::string& run_dir);

/// The build this report comes from: the git commit at configure time (or "unknown").
std::string report_build_version();

}  // namespace gripfarm::report
