// result.json's figures cover the whole run across resumes, and resuming a finished run leaves
// its run dir as it is ("already finished"); `--endpoint-file` names the endpoint a coordinator
// bound (docs/journal.md, "Figures across resumes").

#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Every line of a JSON Lines file, parsed as it is.
std::vector<nlohmann::json> json_lines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(read_file(path));
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

/// Final results computed by workers (not "lost") per coordinator session, from the journal.
std::vector<long long> simulated_per_session(const std::string& journal) {
  std::vector<long long> sessions;
  for (const auto& line : read_journal_lines(journal)) {
    const std::string type = line.value("type", "");
    if (type == "start") sessions.push_back(0);
    if (type == "result" && line.at("final").get<bool>() &&
        line.at("result").value("reason", nlohmann::json()) != "lost")
      ++sessions.back();
  }
  return sessions;
}

/// Starts a run of `dir`/s.json into `dir`/run and stops it with `sig` after generation 5;
/// returns how long the process lived (s), or a negative value (and a failure) if it did not
/// end as expected.
double first_session_stopped_by(const TempDir& dir, int sig) {
  write_file(dir.path("s.json"), sphere_scenario(16, 14, 0.004).dump());
  const auto start = Clock::now();
  FarmProcess first(
      {"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("run")});
  if (!first.wait_for_line("gen 5/")) {
    ADD_FAILURE() << first.all_output();
    return -1;
  }
  first.signal(sig);
  const auto code = first.wait_exit(20s);
  EXPECT_EQ(code, std::optional<int>(128 + sig)) << first.all_output();
  return code == std::optional<int>(128 + sig) ? seconds_since(start) : -1;
}

TEST(RunFigures, SimulatedAndWallTimeCoverBothSessionsOfASigkilledRun) {
  TempDir dir;
  const double first_s = first_session_stopped_by(dir, SIGKILL);
  ASSERT_GT(first_s, 0);
  // The killed session's own clock at its last-but-one generation line: the results of the
  // generation after it were journaled later, so the session's journal span is at least that.
  std::vector<double> elapsed;
  for (const auto& line : json_lines(dir.path("run/history.jsonl")))
    elapsed.push_back(line.at("elapsed_s").get<double>());
  ASSERT_GE(elapsed.size(), 2u);
  const double first_history_s = elapsed[elapsed.size() - 2];
  // The killed session's journal span: from its start line to its last result line.
  double first_start_t = -1, first_last_t = -1;
  for (const auto& line : json_lines(dir.path("run/journal.jsonl"))) {
    if (line.contains("t") && first_start_t < 0) first_start_t = line.at("t").get<double>();
    if (line.contains("t")) first_last_t = line.at("t").get<double>();
  }
  ASSERT_GE(first_last_t, first_start_t);
  const long long first_simulated = simulated_per_session(dir.path("run/journal.jsonl")).at(0);
  ASSERT_GT(first_simulated, 0);

  const auto second_start = Clock::now();
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  const double second_s = seconds_since(second_start);

  const auto result = read_json(dir.path("run/result.json"));
  const auto sessions = simulated_per_session(dir.path("run/journal.jsonl"));
  ASSERT_EQ(sessions.size(), 2u);
  const long long simulated = result.at("simulated").get<long long>();
  const long long this_session = result.at("this_session").at("simulated").get<long long>();
  EXPECT_EQ(sessions[0], first_simulated);
  EXPECT_EQ(this_session, sessions[1]);
  EXPECT_GT(this_session, 0) << "the kill came before the end: the resume had work left";
  EXPECT_EQ(simulated, first_simulated + this_session);
  // No design was simulated twice (no eviction, nothing lost): every unique design once, and
  // every design the journal dispatched (in either session) has been simulated.
  EXPECT_EQ(simulated, result.at("unique_designs").get<long long>());
  std::set<std::string> dispatched;
  for (const auto& line : read_journal_lines(dir.path("run/journal.jsonl")))
    if (line.value("type", "") == "dispatch") dispatched.insert(line.at("genes").dump());
  EXPECT_EQ(simulated, static_cast<long long>(dispatched.size()));

  // Wall time: each session from its start line to its last journal line (the live one to the
  // end): at least the killed session's clock at its last generation plus the resumed one, at
  // most both processes' lifetimes (line times are to the millisecond).
  const double wall = result.at("wall_time_s").get<double>();
  const double this_wall = result.at("this_session").at("wall_time_s").get<double>();
  EXPECT_NEAR(wall - this_wall, first_last_t - first_start_t, 1e-6) << result.dump();
  EXPECT_GE(wall, first_history_s + this_wall - 0.002) << result.dump();
  EXPECT_LE(wall, first_s + second_s + 0.002) << result.dump();
  EXPECT_LE(this_wall, second_s);
}

TEST(RunFigures, AResumeAfterACleanStopAddsBothSessionsFromTheCheckpoint) {
  TempDir dir;
  const double first_s = first_session_stopped_by(dir, SIGTERM);
  ASSERT_GT(first_s, 0);
  ASSERT_TRUE(std::filesystem::exists(dir.path("run/checkpoint.bin")));
  const long long first_simulated = simulated_per_session(dir.path("run/journal.jsonl")).at(0);
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  ASSERT_GE(resumed.count_lines("checkpoint at journal byte"), 1u) << resumed.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  const long long this_session = result.at("this_session").at("simulated").get<long long>();
  EXPECT_EQ(result.at("simulated").get<long long>(), first_simulated + this_session);
  const double earlier = result.at("wall_time_s").get<double>() -
                         result.at("this_session").at("wall_time_s").get<double>();
  EXPECT_GT(earlier, 0.0);
  EXPECT_LE(earlier, first_s);
}

/// Bytes of every file of a run dir.
std::map<std::string, std::string> run_dir_bytes(const std::string& run) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(run))
    files[e.path().filename().string()] = read_file(e.path().string());
  return files;
}

TEST(RunFigures, ResumingAFinishedRunSaysAlreadyFinishedAndWritesNothing) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(12, 6).dump());
  // Restored from a checkpoint (one at every generation's end), or replayed: a finished run this
  // short writes no checkpoint at its end, and none at all without --checkpoint-s.
  for (const std::string checkpoint_s : {"0.000001", "30", "0"}) {
    SCOPED_TRACE("--checkpoint-s " + checkpoint_s);
    const std::string run = dir.path("run" + checkpoint_s);
    FarmProcess finished({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                          run, "--quiet", "--checkpoint-s", checkpoint_s});
    ASSERT_EQ(finished.wait_exit(60s), std::optional<int>(0)) << finished.all_output();
    EXPECT_EQ(std::filesystem::exists(run + "/checkpoint.bin"), checkpoint_s == "0.000001");
    const auto before = run_dir_bytes(run);

    FarmProcess again({"run", "--resume", run, "--workers", "1", "--quiet"});
    ASSERT_EQ(again.wait_exit(60s), std::optional<int>(0)) << again.all_output();
    EXPECT_EQ(again.count_lines("already finished"), 1u) << again.all_output();
    EXPECT_GE(again.count_lines(run + "/result.json"), 1u) << again.all_output();
    EXPECT_EQ(run_dir_bytes(run), before);

    FarmProcess coordinator({"coordinator", "--resume", "--run-dir", run, "--bind",
                             "tcp://127.0.0.1:*", "--endpoint-file", dir.path("endpoint")});
    ASSERT_EQ(coordinator.wait_exit(60s), std::optional<int>(0)) << coordinator.all_output();
    EXPECT_EQ(coordinator.count_lines("already finished"), 1u) << coordinator.all_output();
    EXPECT_FALSE(std::filesystem::exists(dir.path("endpoint"))) << "no workers are wanted";
    EXPECT_EQ(run_dir_bytes(run), before);
  }
}

TEST(RunFigures, AFinishedRunWithoutItsResultJsonGetsItBackWithTheSameFigures) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(12, 6).dump());
  const std::string run = dir.path("run");
  FarmProcess finished(
      {"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", run, "--quiet"});
  ASSERT_EQ(finished.wait_exit(60s), std::optional<int>(0)) << finished.all_output();
  const auto original = read_json(run + "/result.json");
  for (const bool other_run : {false, true}) {
    SCOPED_TRACE(other_run ? "result.json of another run" : "result.json deleted");
    if (other_run) {
      auto foreign = original;
      foreign["run_id"] = "0000000000000000";
      write_file(run + "/result.json", foreign.dump());
    } else {
      std::filesystem::remove(run + "/result.json");
    }
    FarmProcess again({"run", "--resume", run, "--workers", "1", "--quiet"});
    ASSERT_EQ(again.wait_exit(60s), std::optional<int>(0)) << again.all_output();
    EXPECT_EQ(again.count_lines("already finished"), 0u) << again.all_output();
    const auto rewritten = read_json(run + "/result.json");
    EXPECT_EQ(rewritten.at("run_id"), original.at("run_id"));
    for (const char* key : {"best_genes", "best_fitness", "evaluations", "simulated",
                            "unique_designs", "generations"})
      EXPECT_EQ(rewritten.at(key), original.at(key)) << key;
    EXPECT_EQ(rewritten.at("this_session").at("simulated"), 0);
    // A run this short writes no final checkpoint (docs/journal.md): its session counts from its
    // start line's time to its last line's, both rounded to the millisecond, and its last line
    // comes before result.json's own clock stops.
    const double earlier = rewritten.at("wall_time_s").get<double>() -
                           rewritten.at("this_session").at("wall_time_s").get<double>();
    EXPECT_GT(earlier, 0.0);
    EXPECT_LE(earlier, original.at("wall_time_s").get<double>() + 0.001);
  }
}

TEST(RunFigures, TheEndpointFileNamesTheBoundPortAndWorkersFinishTheRunThroughIt) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(12, 4).dump());
  const std::string file = dir.path("endpoint");
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--run-dir",
                           dir.path("run"), "--bind", "tcp://127.0.0.1:*", "--endpoint-file", file,
                           "--quiet"});
  const std::string logged = wait_for_endpoint(coordinator);
  ASSERT_FALSE(logged.empty()) << coordinator.all_output();
  const auto until = Clock::now() + 20s;
  while (!std::filesystem::exists(file) && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // polled with a deadline
  std::string written = read_file(file);
  ASSERT_FALSE(written.empty());
  EXPECT_EQ(written.back(), '\n');
  written.pop_back();
  EXPECT_EQ(written, logged);
  EXPECT_EQ(written.rfind("tcp://127.0.0.1:", 0), 0u) << written;
  EXPECT_NE(written, "tcp://127.0.0.1:*");
  FarmProcess worker({"worker", "--connect", written});
  EXPECT_EQ(coordinator.wait_exit(60s), std::optional<int>(0)) << coordinator.all_output();
  worker.signal(SIGTERM);
  EXPECT_EQ(worker.wait_exit(20s), std::optional<int>(0)) << worker.all_output();
}

TEST(RunFigures, AnEndpointFileThatCannotBeWrittenIsAClearError) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(12, 4).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--run-dir",
                           dir.path("run"), "--bind", "tcp://127.0.0.1:*", "--endpoint-file",
                           dir.path("no/such/dir/endpoint"), "--quiet"});
  EXPECT_EQ(coordinator.wait_exit(30s), std::optional<int>(2)) << coordinator.all_output();
  EXPECT_GE(coordinator.count_lines("no/such/dir/endpoint"), 1u) << coordinator.all_output();
}

}  // namespace
}  // namespace gripfarm::test
