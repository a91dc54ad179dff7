// Every figure of result.json and status.json survives a SIGKILL and a resume from a checkpoint
// (docs/journal.md, "Figures across resumes"): evaluations, simulated, unique designs, timeouts,
// crashes and lost equal those of the same run uninterrupted. A worker double answers each design
// by its genes alone (ok, timeout, crashed or never), so both runs meet the same faults, and the
// checkpoint read back before the resume holds some of each: a count the restore dropped would
// be missing from the end result.

#include <algorithm>
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "common/objectives.hpp"
#include "common/scenario.hpp"
#include "coordinator/run/checkpoint.hpp"
#include "coordinator/run/result_cache.hpp"
#include "tests/farm/fake_worker.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

enum class Fate { kOk, kTimeout, kCrash, kSilent };

/// From the genes alone (a digit of the sphere's value): one design in eight of each fault.
Fate fate_of(const std::vector<double>& genes) {
  switch (static_cast<long long>(std::floor(sphere(genes) * 1000)) % 8) {
    case 0: return Fate::kSilent;
    case 1: return Fate::kTimeout;
    case 2: return Fate::kCrash;
    default: return Fate::kOk;
  }
}

/// Serves `coordinator` from a worker double until it exits or `stop()` holds; the double
/// answers as fate_of says (a crash every time it is asked) and heartbeats when idle.
void serve(FarmProcess& coordinator, const Scenario& scenario, const std::function<bool()>& stop,
           std::chrono::milliseconds timeout = 90s) {
  FakeWorker fake(wait_for_endpoint(coordinator));
  const HelloMsg hello{"scripted", 77, 4};
  fake.send(hello);
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!coordinator.wait_exit(0ms) && !stop() && std::chrono::steady_clock::now() < until) {
    const auto m = fake.receive(20ms);
    if (!m) {
      fake.send(HeartbeatMsg{});
      continue;
    }
    if (std::holds_alternative<ReconnectMsg>(*m)) fake.send(hello);
    const auto* jobs = std::get_if<JobsMsg>(&*m);
    if (jobs == nullptr) continue;
    ResultsMsg answer;
    for (const JobResult& r : FakeWorker::answer(*jobs).results) {
      const auto& genes = std::find_if(jobs->jobs.begin(), jobs->jobs.end(), [&](const JobSpec& j) {
                            return j.job_id == r.job_id;
                          })->genes;
      switch (fate_of(genes)) {
        case Fate::kSilent: continue;  // never answered: lost at its deadline
        case Fate::kTimeout:
          answer.results.push_back({r.job_id, penalty_result(Reason::kTimeout, scenario.penalties.timeout)});
          break;
        case Fate::kCrash:
          answer.results.push_back({r.job_id, penalty_result(Reason::kCrashed, scenario.penalties.crashed)});
          break;
        case Fate::kOk: answer.results.push_back(r); break;
      }
    }
    if (!answer.results.empty()) fake.send(answer);
  }
}

std::vector<std::string> coordinator_args(const TempDir& dir, const std::string& run) {
  return {"coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*",
          "--run-dir", dir.path(run), "--heartbeat-ms", "100", "--liveness", "100",
          "--deadline-slack-s", "0.1", "--max-requeues", "0", "--drop-after-deadlines", "100000",
          "--checkpoint-s", "0.000001", "--quiet"};
}

long long history_lines(const std::string& run) {
  const std::string text = read_file(run + "/history.jsonl");
  return std::count(text.begin(), text.end(), '\n');
}

TEST(FarmResumeFigures, EveryCountOfResultAndStatusIsTheUninterruptedRunsAfterAResume) {
  TempDir dir;
  auto scenario_json = sphere_scenario(8, 8);
  scenario_json["timeout_s"] = 0.3;  // a job never answered is lost 0.4 s after its dispatch
  write_file(dir.path("s.json"), scenario_json.dump());
  const Scenario scenario = load_scenario(dir.path("s.json"));

  FarmProcess reference(coordinator_args(dir, "ref"));
  serve(reference, scenario, [] { return false; });
  ASSERT_EQ(reference.wait_exit(10s), std::optional<int>(0)) << reference.all_output();
  const auto expected = read_json(dir.path("ref/result.json"));
  const auto expected_status = read_json(dir.path("ref/status.json"));
  for (const char* fault : {"timeouts", "crashes", "lost"})
    ASSERT_GT(expected.at(fault).get<long long>(), 0) << fault << ": the run meets no such fault";

  {  // killed after its fourth generation's checkpoint
    FarmProcess doomed(coordinator_args(dir, "run"));
    serve(doomed, scenario, [&] { return history_lines(dir.path("run")) >= 4; });
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL)) << doomed.all_output();
  }
  CheckpointState checkpoint;
  ResultCache cache;
  ASSERT_TRUE(read_checkpoint(dir.path("run/checkpoint.bin"), checkpoint, cache));
  const RunFigures& f = checkpoint.figures;
  for (long long count : {f.told, f.simulated_before, f.unique_designs, f.timeouts, f.crashes, f.lost})
    ASSERT_GT(count, 0) << "a figure the restore carries is 0 in the checkpoint";
  ASSERT_FALSE(std::filesystem::exists(dir.path("run/result.json")));

  std::vector<std::string> resume = coordinator_args(dir, "run");
  resume.push_back("--resume");
  FarmProcess resumed(resume);
  serve(resumed, scenario, [] { return false; });
  ASSERT_EQ(resumed.wait_exit(10s), std::optional<int>(0)) << resumed.all_output();

  const auto actual = read_json(dir.path("run/result.json"));
  EXPECT_TRUE(actual.at("resumed").get<bool>());
  for (const char* figure : {"evaluations", "simulated", "unique_designs", "timeouts", "crashes",
                             "lost", "generations", "best_fitness", "best_genes"})
    EXPECT_EQ(actual.at(figure), expected.at(figure)) << figure;
  // status.json counts the run's evaluations and faults, and what this process simulated.
  const auto status = read_json(dir.path("run/status.json"));
  EXPECT_EQ(status.at("state"), "finished");
  for (const char* figure : {"evaluations", "timeouts", "crashes", "lost", "generation"})
    EXPECT_EQ(status.at(figure), expected_status.at(figure)) << figure;
  EXPECT_EQ(status.at("simulated"), actual.at("this_session").at("simulated"));
  EXPECT_LT(status.at("simulated").get<long long>(), actual.at("simulated").get<long long>());
}

}  // namespace
}  // namespace gripfarm::test
