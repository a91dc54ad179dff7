// One run directory, one run: a second coordinator on a directory in use is refused naming the
// holder; every journal line's checksum is bound to the run id, so a line copied from another
// run's journal is refused on resume (naming the file and line); a checkpoint of another run is
// blamed on checkpoint.bin; results that name another run are refused (docs/journal.md,
// docs/security.md).

#include <unistd.h>

#include <filesystem>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "coordinator/run/crc32c.hpp"
#include "tests/farm/fake_worker.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::string run_id_of(const std::string& journal_path) {
  return nlohmann::json::parse(lines_of(read_file(journal_path)).at(0)).at("run_id");
}

std::string this_host() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return host;
}

TEST(FarmRunDirLock, ASecondCoordinatorOnARunDirInUseIsRefusedNamingTheHolder) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 3).dump());
  // A coordinator without workers: it holds the directory until it is killed.
  FarmProcess first({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                     "tcp://127.0.0.1:*", "--run-dir", dir.path("run")});
  const std::string endpoint = wait_for_endpoint(first);
  ASSERT_FALSE(endpoint.empty()) << first.all_output();
  const std::string journal_before = read_file(dir.path("run/journal.jsonl"));
  ASSERT_FALSE(journal_before.empty());
  const std::string holder = "pid " + std::to_string(first.pid()) + " on host " + this_host();

  // The same directory from `run --resume`, a fresh `run`, and a coordinator on the same port
  // (told about the directory, not about the port).
  const std::vector<std::vector<std::string>> seconds{
      {"run", "--resume", dir.path("run"), "--workers", "1", "--quiet"},
      {"run", "--scenario", dir.path("s.json"), "--run-dir", dir.path("run"), "--workers", "1",
       "--quiet"},
      {"coordinator", "--resume", "--scenario", dir.path("s.json"), "--bind", endpoint,
       "--run-dir", dir.path("run")}};
  for (const auto& args : seconds) {
    FarmProcess second(args);
    ASSERT_EQ(second.wait_exit(30s), std::optional<int>(2)) << second.all_output();
    EXPECT_EQ(second.count_lines("is in use by another gripfarm coordinator \\(" + holder), 1u)
        << args[0] << " " << args[1] << ":\n"
        << second.all_output();
  }
  EXPECT_EQ(read_file(dir.path("run/journal.jsonl")), journal_before)
      << "a refused coordinator wrote to the journal";
  const auto lock = nlohmann::json::parse(read_file(dir.path("run/lock")));
  EXPECT_EQ(lock.at("pid").get<long long>(), first.pid());

  // The kernel drops the lock with its holder: no stale lock after a SIGKILL.
  first.signal(SIGKILL);
  ASSERT_EQ(first.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("0 damaged lines skipped"), 1u) << resumed.all_output();
}

/// Two finished runs of the same scenario with different seeds, checkpoints at the end only.
class FarmForeignRun : public ::testing::Test {
 protected:
  void SetUp() override {
    write_file(dir.path("s.json"), sphere_scenario(8, 4).dump());
    for (const auto& [name, seed] : {std::pair{"a", "1"}, std::pair{"b", "2"}}) {
      // Checkpoints at every generation's end: a finished run this short writes none at its end.
      FarmProcess run({"run", "--scenario", dir.path("s.json"), "--seed", seed, "--run-dir",
                       dir.path(name), "--workers", "2", "--quiet", "--checkpoint-s", "0.000001"});
      ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
    }
    ASSERT_NE(run_id_of(dir.path("a/journal.jsonl")), run_id_of(dir.path("b/journal.jsonl")));
  }
  TempDir dir;
};

TEST_F(FarmForeignRun, AResultLineCopiedFromAnotherRunsJournalIsRefusedOnResume) {
  // Run b's journal up to its last dispatch before its first result, then a result line of run
  // a for jobs b has open: the same job ids, a valid line of its own run.
  const auto b = lines_of(read_file(dir.path("b/journal.jsonl")));
  std::string kept;
  std::set<std::uint64_t> open;
  std::size_t n = 0;
  for (; n < b.size(); ++n) {
    const auto j = nlohmann::json::parse(b[n]);
    if (j.at("type") == "result") break;
    if (j.at("type") == "dispatch")
      for (const auto& job : j.at("jobs")) open.insert(job.at(0).get<std::uint64_t>());
    kept += b[n] + "\n";
  }
  ASSERT_FALSE(open.empty());
  std::string foreign;
  for (const auto& line : lines_of(read_file(dir.path("a/journal.jsonl")))) {
    const auto j = nlohmann::json::parse(line);
    if (j.at("type") != "result") continue;
    bool all_open = true;
    for (const auto& run : j.at("results"))  // [worker index, [entries]]
      for (const auto& r : run.at(1)) all_open = all_open && open.contains(r.at(0).get<std::uint64_t>());
    if (all_open) {
      foreign = line;
      break;
    }
  }
  ASSERT_FALSE(foreign.empty()) << "no result line of run a answers only jobs b has open";
  std::filesystem::remove(dir.path("b/checkpoint.bin"));
  std::filesystem::remove(dir.path("b/result.json"));
  write_file(dir.path("b/journal.jsonl"), kept + foreign + "\n");

  FarmProcess refused({"run", "--resume", dir.path("b"), "--workers", "1", "--quiet"});
  ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  const std::string where = "journal.jsonl:" + std::to_string(n + 1) + ":";
  EXPECT_EQ(refused.count_lines(where + ".*copied from another run's journal"), 1u)
      << refused.all_output();

  // --repair skips it; its jobs are simulated again and the run ends as b did.
  FarmProcess repaired({"run", "--resume", dir.path("b"), "--repair", "--workers", "2", "--quiet"});
  ASSERT_EQ(repaired.wait_exit(60s), std::optional<int>(0)) << repaired.all_output();
  EXPECT_EQ(repaired.count_lines("--repair: skipping damaged line"), 1u) << repaired.all_output();
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--seed", "2", "--run-dir",
                         dir.path("b-again"), "--workers", "2", "--quiet"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();
  EXPECT_EQ(read_json(dir.path("b/result.json")).at("best_genes"),
            read_json(dir.path("b-again/result.json")).at("best_genes"));
  EXPECT_EQ(read_json(dir.path("b/result.json")).at("best_fitness"),
            read_json(dir.path("b-again/result.json")).at("best_fitness"));
}

TEST_F(FarmForeignRun, ACheckpointOfAnotherRunIsBlamedOnTheCheckpointFile) {
  // Run c: the same scenario and seed as run a (so the same scenario hash), another run.
  FarmProcess c({"run", "--scenario", dir.path("s.json"), "--seed", "1", "--run-dir",
                 dir.path("c"), "--workers", "2", "--quiet"});
  ASSERT_EQ(c.wait_exit(60s), std::optional<int>(0)) << c.all_output();
  ASSERT_TRUE(std::filesystem::exists(dir.path("a/checkpoint.bin")));
  std::filesystem::copy_file(dir.path("a/checkpoint.bin"), dir.path("c/checkpoint.bin"),
                             std::filesystem::copy_options::overwrite_existing);
  std::filesystem::remove(dir.path("c/result.json"));
  FarmProcess refused({"run", "--resume", dir.path("c"), "--workers", "1", "--quiet"});
  ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  const std::string a_id = run_id_of(dir.path("a/journal.jsonl"));
  const std::string c_id = run_id_of(dir.path("c/journal.jsonl"));
  EXPECT_EQ(refused.count_lines("c/checkpoint.bin: written by run " + a_id +
                                ", but .*journal.jsonl is the journal of run " + c_id),
            1u)
      << refused.all_output();
  EXPECT_EQ(refused.count_lines("journal.jsonl:1"), 0u) << refused.all_output();
  // --repair ignores it and replays c's own journal.
  FarmProcess repaired({"run", "--resume", dir.path("c"), "--repair", "--workers", "1", "--quiet"});
  ASSERT_EQ(repaired.wait_exit(60s), std::optional<int>(0)) << repaired.all_output();
  EXPECT_EQ(read_json(dir.path("c/result.json")).at("best_genes"),
            read_json(dir.path("a/result.json")).at("best_genes"));
}

TEST(FarmForeignJournal, AJournalOfFormat2IsRefusedNamingItsFormat) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 2).dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--run-dir", dir.path("run"),
                   "--workers", "1", "--quiet"});
  ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  // Its start line as gripfarm before format 3 wrote it: format 2, the checksum of the line alone.
  auto lines = lines_of(read_file(dir.path("run/journal.jsonl")));
  std::string body = lines[0].substr(0, lines[0].size() - 18);
  body = std::regex_replace(body, std::regex(R"("format":[0-9]+)"), R"("format":2)");
  lines[0] = body + R"(,"crc":")" + crc32c_hex(crc32c(body)) + "\"}";
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  write_file(dir.path("run/journal.jsonl"), text);
  std::filesystem::remove(dir.path("run/result.json"));
  FarmProcess refused({"run", "--resume", dir.path("run"), "--workers", "1", "--quiet"});
  ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_EQ(refused.count_lines("journal format 2 .*not bound to the run id"), 1u)
      << refused.all_output();
}

TEST(FarmForeignResults, ResultsNamingAnotherRunAreRefusedAndTheWorkerAskedToSayHelloAgain) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(4, 2).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run")});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FakeWorker fake(endpoint);
  fake.send(HelloMsg{"foreign-host", 4242, 4});
  const auto jobs = fake.wait_for_jobs(10s);
  ASSERT_TRUE(jobs.has_value());
  ResultsMsg answer = FakeWorker::answer(*jobs);
  answer.run_id = "0123456789abcdef";  // another run's
  ASSERT_NE(answer.run_id, jobs->run_id);
  fake.send(answer);
  bool reconnect = false;
  for (auto until = std::chrono::steady_clock::now() + 10s;
       !reconnect && std::chrono::steady_clock::now() < until;) {
    const auto m = fake.receive(100ms);
    reconnect = m && std::holds_alternative<ReconnectMsg>(*m);
  }
  EXPECT_TRUE(reconnect);
  ASSERT_TRUE(coordinator.wait_for_line("dropped " + std::to_string(jobs->jobs.size()) +
                                        " result\\(s\\) from foreign-host:4242: they answer run "
                                        "0123456789abcdef, not this run " +
                                        jobs->run_id)) << coordinator.all_output();
  const auto journal_has_result = [&] {
    for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl")))
      if (j.at("type") == "result") return true;
    return false;
  };
  EXPECT_FALSE(journal_has_result()) << "a result of another run was journaled";
  // The same answers naming this run count.
  fake.send(HelloMsg{"foreign-host", 4242, 4});
  const auto again = fake.wait_for_jobs(10s);
  ASSERT_TRUE(again.has_value());
  ResultsMsg honest = FakeWorker::answer(*again);
  honest.run_id = again->run_id;
  fake.send(honest);
  for (auto until = std::chrono::steady_clock::now() + 10s;
       !journal_has_result() && std::chrono::steady_clock::now() < until;)
    (void)fake.receive(50ms);
  EXPECT_TRUE(journal_has_result()) << coordinator.all_output();
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "result") {
      EXPECT_EQ(j.at("worker"), "foreign-host:4242");
    }
  }
}

}  // namespace
}  // namespace gripfarm::test
