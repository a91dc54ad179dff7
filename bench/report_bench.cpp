// report_bench [RUN_DIR]: how long `gripfarm report` takes on a 200-generation run. Without
// RUN_DIR it first makes one (gripfarm run, cylinder, population 30, 200 generations, two local
// workers, in a temporary directory); then writes the report 7 times in this process and prints
// the medians of the whole report and of its parts (reading the run dir, re-simulating the best
// design with the trace on).

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/report/gripper_drawing.hpp"
#include "cli/report/report.hpp"
#include "cli/report/run_data.hpp"

namespace {

template <class F>
double median_seconds(int runs, F f) {
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir;
  if (argc > 1) {
    dir = argv[1];
  } else {
    dir = (std::filesystem::temp_directory_path() /
           ("report-bench-" + std::to_string(::getpid())))
              .string();
    const std::string command = std::string(GRIPFARM_BINARY) + " run --scenario " +
                                GRIPFARM_SOURCE_DIR +
                                "/scenarios/cylinder.json --set ga.generations=200 "
                                "--workers 2 --quiet --run-dir " +
                                dir + " >/dev/null 2>&1";
    std::printf("making a 200-generation run: %s\n", command.c_str());
    if (std::system(command.c_str()) != 0) {
      std::fprintf(stderr, "report_bench: the run failed\n");
      return 1;
    }
  }
  const auto run = gripfarm::report::load_run(dir);
  std::printf("run dir %s: %zu generations, %zu designs simulated, journal %.1f MB\n", dir.c_str(),
              run.history.size(), run.jobs.size(),
              static_cast<double>(std::filesystem::file_size(dir + "/journal.jsonl")) / 1e6);
  const int runs = 7;
  const double load = median_seconds(runs, [&] { (void)gripfarm::report::load_run(dir); });
  double sim = 0;
  if (run.best_genes && run.scenario.is_gripper()) {
    std::array<double, gripfarm::kGeneCount> a{};
    std::copy(run.best_genes->begin(), run.best_genes->end(), a.begin());
    const auto genes = gripfarm::Genes::from_array(a);
    sim = median_seconds(runs,
                         [&] { (void)gripfarm::report::simulate_design(run.scenario, genes); });
  }
  const double whole = median_seconds(runs, [&] { (void)gripfarm::report::write_report(dir); });
  std::printf("median of %d: whole report %.3f s (read the run dir %.3f s, re-simulate the best "
              "%.3f s); report.html %.0f kB\n",
              runs, whole, load, sim,
              static_cast<double>(std::filesystem::file_size(dir + "/report.html")) / 1e3);
  return whole < 1.0 ? 0 : 1;
}
