// `gripfarm report RUN_DIR` on real run directories: a finished run, a run still going (and its
// own --report-every refreshes), the same run SIGKILLed with torn last lines, and bad input.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

namespace fs = std::filesystem;

/// Every file of a directory with its content.
std::map<std::string, std::string> snapshot(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    files[e.path().filename().string()] = read_file(e.path().string());
  return files;
}

std::size_t complete_lines(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

/// What every report must hold, whatever the state of the run.
void expect_complete_report(const std::string& html, std::size_t generations) {
  for (const char* id : {"table-settings", "plot-fitness", "plot-genes", "plot-walltime",
                         "plot-timeline", "table-reasons", "design", "panel-rest", "panel-held",
                         "build-sheet", "build-centre-line"}) {
    EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  }
  // Self-contained: nothing to fetch, no scripts.
  for (const char* banned : {"<script", "<link", "src=", "href=", "url(", "@import", "<img"})
    EXPECT_EQ(html.find(banned), std::string::npos) << banned;
  std::size_t http = 0;
  for (auto at = html.find("http"); at != std::string::npos; at = html.find("http", at + 1)) {
    EXPECT_EQ(html.compare(at, 26, "http://www.w3.org/2000/svg"), 0) << html.substr(at, 60);
    ++http;
  }
  EXPECT_GT(http, 0u);  // the inline SVGs' namespace (a name, never fetched)
  // One point of the best-fitness line per generation in history.jsonl.
  std::size_t points = 0;
  for (const Tag& t : tags(html)) {
    if (t.name == "polyline" && t.has_class("gf-best"))
      points = points_of(t.attr.at("points")).size();
  }
  EXPECT_EQ(points, generations);
}

/// The sum of the reason table's counts.
long long reason_total(const std::string& html) {
  long long total = 0;
  for (const Tag& t : tags(html))
    if (t.name == "tr" && t.attr.count("data-count")) total += std::stoll(t.attr.at("data-count"));
  return total;
}

TEST(ReportCommand, FinishedRunDrawsTheBuildSheetsCentreLine) {
  const ScratchDir scratch("finished");
  const std::string& dir = scratch.path();
  const std::string run = dir + "/run";
  Outcome o = gripfarm("run --scenario " + scenario_path("cylinder") +
                           " --set ga.population_size=10 --set ga.generations=6 --workers 2 "
                           "--quiet --run-dir " +
                           run,
                       dir);
  ASSERT_EQ(o.code, 0) << o.err;
  const auto before = snapshot(run);
  o = gripfarm("report " + run, dir);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out, run + "/report.html\n" + run + "/build.json\n");
  // The run directory: only report.html and build.json added, nothing else changed.
  auto after = snapshot(run);
  ASSERT_EQ(after.size(), before.size() + 2);
  const std::string html = after.at("report.html");
  const nlohmann::json sheet = nlohmann::json::parse(after.at("build.json"));
  after.erase("report.html");
  after.erase("build.json");
  EXPECT_EQ(after, before);

  const nlohmann::json result = nlohmann::json::parse(before.at("result.json"));
  expect_complete_report(html, complete_lines(before.at("history.jsonl")));
  EXPECT_NE(html.find("finished (" + result.at("stop_reason").get<std::string>() + ")"),
            std::string::npos);
  EXPECT_EQ(reason_total(html), result.at("simulated").get<long long>());
  EXPECT_EQ(sheet.at("genes"), result.at("best_genes"));
  EXPECT_NEAR(sheet.at("design").at("fitness").get<double>(),
              result.at("best_fitness").get<double>(), 1e-12);

  // The drawn centre line is the build sheet's: robot frame shifted by E's start height, then
  // the panel's transform.
  const std::string panel = panel_text(html, "panel-rest");
  const PanelTransform p = transform_of(panel);
  double e_start = 0;
  std::vector<std::pair<double, double>> drawn;
  for (const Tag& t : tags(html)) {
    if (t.name == "svg" && t.attr.count("data-e-start-mm")) e_start = t.num("data-e-start-mm");
    if (t.name == "polyline" && t.has_class("gf-centreline"))
      drawn = points_of(t.attr.at("points"));
  }
  EXPECT_EQ(e_start, 90.0);  // the scenario's environment.pos_ground_mm
  const auto& line = sheet.at("centre_line_mm");
  ASSERT_EQ(drawn.size(), line.size());
  for (std::size_t i = 0; i < drawn.size(); ++i) {
    EXPECT_NEAR(p.x_mm(drawn[i].first), line[i][0].get<double>(), 1e-3) << i;
    EXPECT_NEAR(p.y_mm(drawn[i].second) - e_start, line[i][1].get<double>(), 1e-3) << i;
  }
  // A second report of the same directory: the same build sheet (the re-simulation is
  // deterministic).
  const std::string first = read_file(run + "/build.json");
  o = gripfarm("report " + run, dir);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(read_file(run + "/build.json"), first);
}

pid_t start_run(const std::string& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    const std::string command =
        std::string("exec ") + GRIPFARM_BINARY + " " + args + " >" + log + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  return pid;
}

TEST(ReportCommand, RunInProgressAndKilledRunStillReport) {
  const ScratchDir scratch("killed");
  const std::string& dir = scratch.path();
  const std::string run = dir + "/run";
  // Killed with its workers however the checks below end (an ASSERT returns early).
  ProcessGroupGuard coordinator_and_workers(
      start_run("run --scenario " + scenario_path("cylinder") +
                    " --set ga.algorithm='\"ga\"' --set ga.population_size=10"
                    " --set ga.generations=100000 "
                    "--workers 2 --quiet --report-every 2 --run-dir " +
                    run,
                dir + "/run.log"));
  // The run refreshes its own report every 2 generations: wait for the first one.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!fs::exists(run + "/report.html") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(fs::exists(run + "/report.html")) << read_file(dir + "/run.log");
  EXPECT_NE(read_file(run + "/report.html").find("id=\"plot-fitness\""), std::string::npos);
  // A report of the live run, from another process.
  Outcome o = gripfarm("report " + run, dir);
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_NE(read_file(run + "/report.html").find("in progress"), std::string::npos);
  ASSERT_EQ(coordinator_and_workers.kill_and_reap(), 0);
  // As if it died mid-write: torn last lines in the journal and the history.
  {
    std::ofstream(run + "/journal.jsonl", std::ios::app) << R"({"type":"result","worker":"vm:1)";
    std::ofstream(run + "/history.jsonl", std::ios::app) << R"({"best":0.5,"gener)";
  }
  const auto before = snapshot(run);
  o = gripfarm("report " + run, dir);
  ASSERT_EQ(o.code, 0) << o.err;
  auto after = snapshot(run);
  const std::string html = after.at("report.html");
  for (const char* name : {"report.html", "build.json"}) {
    after.erase(name);
  }
  auto unchanged = before;
  unchanged.erase("report.html");
  unchanged.erase("build.json");
  EXPECT_EQ(after, unchanged);  // journal, history, checkpoint, snapshot untouched
  EXPECT_FALSE(fs::exists(run + "/result.json"));
  expect_complete_report(html, complete_lines(before.at("history.jsonl")));
  EXPECT_NE(html.find("in progress, or stopped"), std::string::npos);
  EXPECT_NE(html.find("torn or damaged lines"), std::string::npos);
  EXPECT_GT(reason_total(html), 0);
}

TEST(ReportCommand, RefusesWhatIsNoRunDirectory) {
  const ScratchDir scratch("bad");
  const std::string& dir = scratch.path();
  Outcome o = gripfarm("report " + dir + "/missing", dir);
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("missing"), std::string::npos) << o.err;
  fs::create_directories(dir + "/empty");
  o = gripfarm("report " + dir + "/empty", dir);
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("scenario.json"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir + "/empty/report.html"));
  o = gripfarm("eval --scenario " + scenario_path("cylinder") + " --svg " + dir + "/no/such/d.svg",
               dir);
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("d.svg"), std::string::npos) << o.err;
}

}  // namespace
}  // namespace gripfarm::report_test
