#include "cli/report/report_refresh.hpp"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <iterator>

#include "cli/report/report.hpp"

namespace gripfarm::report {

namespace {

long long history_rows(const std::string& run_dir) {
  std::ifstream in(run_dir + "/history.jsonl", std::ios::binary);
  if (!in) return 0;
  return static_cast<long long>(
      std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n'));
}

}  // namespace

void ReportRefresher::tick() {
  if (every_ <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (now < next_look_) return;
  next_look_ = now + std::chrono::milliseconds(250);
  const long long rows = history_rows(run_dir_);
  if (rows < reported_generations_ + every_) return;
  reported_generations_ = rows;
  write();
}

void ReportRefresher::finish() {
  if (every_ > 0) write();
}

void ReportRefresher::write() {
  try {
    write_report(run_dir_);
  } catch (const std::exception& e) {
    std::cerr << "gripfarm run: report not written: " << e.what() << "\n";
  }
}

}  // namespace gripfarm::report
