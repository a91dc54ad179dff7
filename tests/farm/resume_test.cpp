// A coordinator SIGKILLed mid-run resumes from its journal: same result as an uninterrupted run,
// and no evaluation with a journaled result is dispatched again.

#include <algorithm>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "coordinator/run/crc32c.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/result_cache.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

TEST(FarmResume, AKilledRunResumesToTheUninterruptedResultWithoutReDispatchingJournaledWork) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 10, 0.003);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();

  {
    FarmProcess doomed(
        {"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("run")});
    ASSERT_TRUE(doomed.wait_for_line("gen 3/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path("run/result.json")));
  {  // as if the coordinator had died in the middle of writing a line
    std::ofstream torn(dir.path("run/journal.jsonl"), std::ios::app);
    torn << R"({"type":"result","job_id":99999,"gen)";
  }

  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_GE(resumed.count_lines("torn last line"), 1u) << resumed.all_output();
  EXPECT_GE(resumed.count_lines("no checkpoint"), 1u)
      << "killed before the first (30 s) checkpoint";

  const auto expected = read_json(dir.path("ref/result.json"));
  const auto actual = read_json(dir.path("run/result.json"));
  expect_same_fields(actual, expected, {"best_genes", "best_fitness", "evaluations"});
  EXPECT_TRUE(actual.at("resumed").get<bool>());

  std::set<std::string> journaled_before_resume;
  int starts = 0;
  long long redispatched = 0, dispatched_after = 0;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "start") ++starts;
    if (starts == 1 && j.at("type") == "result" && j.at("final").get<bool>()) {
      journaled_before_resume.insert(j.at("genes").dump());
    }
    if (starts == 2 && j.at("type") == "dispatch") {
      ++dispatched_after;
      redispatched += journaled_before_resume.contains(j.at("genes").dump());
    }
  }
  EXPECT_EQ(starts, 2);
  EXPECT_GT(journaled_before_resume.size(), 0u);
  EXPECT_GT(dispatched_after, 0);
  EXPECT_EQ(redispatched, 0);
}

TEST(FarmResume, AResumeWithADifferentScenarioIsRefused) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 2).dump());
  FarmProcess first({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                     dir.path("run"), "--quiet"});
  ASSERT_EQ(first.wait_exit(60s), std::optional<int>(0)) << first.all_output();
  FarmProcess again(
      {"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("run")});
  EXPECT_NE(again.wait_exit(20s).value_or(0), 0) << "a fresh run must not overwrite a run dir";
  FarmProcess changed({"coordinator", "--scenario", dir.path("s.json"), "--set", "seed=99",
                       "--run-dir", dir.path("run"), "--resume", "--bind", "tcp://127.0.0.1:*"});
  EXPECT_NE(changed.wait_exit(20s).value_or(0), 0);
  EXPECT_GE(changed.count_lines("differs from the run's snapshot"), 1u) << changed.all_output();
}

// ---- checksums, damage, repair, checkpoints (docs/journal.md) -------------------------------

TEST(Crc32c, MatchesThePublishedCheckValueAndSeesEveryBitFlip) {
  EXPECT_EQ(crc32c("123456789"), 0xE3069283U);
  EXPECT_EQ(crc32c(""), 0U);
  EXPECT_EQ(crc32c_hex(0xE3069283U), "e3069283");
  // Continuing over pieces equals one pass (the slicing loop and the byte loop agree).
  const std::string text = "a longer text that crosses several eight-byte blocks";
  EXPECT_EQ(crc32c(text.substr(13), crc32c(text.substr(0, 13))), crc32c(text));
  for (std::size_t bit = 0; bit < text.size() * 8; ++bit) {
    std::string flipped = text;
    flipped[bit / 8] = static_cast<char>(flipped[bit / 8] ^ (1 << (bit % 8)));
    ASSERT_NE(crc32c(flipped), crc32c(text)) << bit;
  }
}

/// The byte offset of the first character of the `nth` number after `marker` on the first line
/// containing it (numbers separated by , [ ]).
std::size_t digit_after(const std::string& journal, const std::string& marker, int nth) {
  std::size_t pos = journal.find(marker);
  if (pos == std::string::npos) throw std::runtime_error("no " + marker + " in the journal");
  pos += marker.size();
  for (int k = 0; k < nth; ++k) pos = journal.find_first_of(",", pos) + 1;
  pos = journal.find_first_of("0123456789", pos);
  return pos;
}

/// Line number (1-based) of byte `offset`.
long long line_of(const std::string& text, std::size_t offset) {
  return 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n');
}

void flip_low_bit(const std::string& path, std::size_t offset) {
  std::string text = read_file(path);
  text.at(offset) = static_cast<char>(text.at(offset) ^ 1);  // a digit stays a digit: '1' <-> '0'
  write_file(path, text);
}

class FarmDamage : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    write_file(dir_->path("s.json"), sphere_scenario(12, 6).dump());
    FarmProcess reference({"run", "--scenario", dir_->path("s.json"), "--workers", "2", "--run-dir",
                           dir_->path("ref"), "--quiet", "--checkpoint-s", "0"});
    ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();
    ASSERT_FALSE(std::filesystem::exists(dir_->path("ref/checkpoint.bin")));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  /// A copy of the finished reference run to damage.
  static std::string copy_of_reference(const std::string& name) {
    std::filesystem::copy(dir_->path("ref"), dir_->path(name),
                          std::filesystem::copy_options::recursive);
    return dir_->path(name);
  }
  /// Resuming `run` is refused (exit 2, naming `where` and --repair); with --repair it ends with
  /// the reference's result, simulating `resimulated_at_least` designs again.
  static void refused_then_repaired(const std::string& run, const std::string& where,
                                    int resimulated_at_least) {
    FarmProcess refused({"run", "--resume", run, "--workers", "1", "--quiet"});
    ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
    EXPECT_GE(refused.count_lines(where), 1u) << refused.all_output();
    EXPECT_GE(refused.count_lines("--repair"), 1u) << refused.all_output();

    FarmProcess repaired({"run", "--resume", run, "--workers", "1", "--quiet", "--repair"});
    ASSERT_EQ(repaired.wait_exit(60s), std::optional<int>(0)) << repaired.all_output();
    const auto expected = read_json(dir_->path("ref/result.json"));
    const auto actual = read_json(run + "/result.json");
    expect_same_fields(actual, expected, {"best_genes", "best_fitness", "evaluations"});
    EXPECT_GE(actual.at("simulated").get<long long>(), resimulated_at_least)
        << repaired.all_output();
    // The repair left a checkpoint past the damage: the next resume neither refuses nor simulates
    // (the run is finished: result.json stays as it is).
    const std::string result = read_file(run + "/result.json");
    FarmProcess again({"run", "--resume", run, "--workers", "1", "--quiet"});
    ASSERT_EQ(again.wait_exit(60s), std::optional<int>(0)) << again.all_output();
    EXPECT_EQ(again.count_lines("already finished"), 1u) << again.all_output();
    EXPECT_EQ(read_file(run + "/result.json"), result);
  }
  static TempDir* dir_;
};

TempDir* FarmDamage::dir_ = nullptr;

TEST_F(FarmDamage, AnUntouchedFinishedRunResumesWithoutSimulatingAnything) {
  const std::string run = copy_of_reference("untouched");
  FarmProcess resumed({"run", "--resume", run, "--workers", "1", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("already finished"), 1u) << resumed.all_output();
  EXPECT_EQ(read_file(run + "/result.json"), read_file(dir_->path("ref/result.json")));
}

TEST_F(FarmDamage, AResultJsonWhoseRunIdIsNotAStringIsWrittenAgainByTheResume) {
  const std::string run = copy_of_reference("result-run-id");
  write_file(run + "/result.json", R"({"run_id": 5, "best_fitness": 0})");
  FarmProcess resumed({"run", "--resume", run, "--workers", "1", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("already finished"), 0u) << resumed.all_output();
  const auto expected = read_json(dir_->path("ref/result.json"));
  const auto actual = read_json(run + "/result.json");
  expect_same_fields(actual, expected, {"run_id", "best_genes", "best_fitness", "evaluations"});
}

/// A copy of the reference run whose journal has one bit flipped in a digit `shift` characters
/// into the `nth` number after `marker`; returns the run dir and "journal.jsonl:LINE:".
std::pair<std::string, std::string> flip_journal_digit(const std::string& name,
                                                       const std::string& marker, int nth,
                                                       std::size_t shift) {
  const std::string run = FarmDamage::copy_of_reference(name);
  const std::string journal = read_file(run + "/journal.jsonl");
  const std::size_t at = digit_after(journal, marker, nth) + shift;
  EXPECT_TRUE(std::isdigit(static_cast<unsigned char>(journal.at(at))))
      << journal.substr(at - 10, 30);
  flip_low_bit(run + "/journal.jsonl", at);
  return {run, "journal.jsonl:" + std::to_string(line_of(journal, at)) + ":"};
}

TEST_F(FarmDamage, ABitFlipInAResultsFitnessIsRefusedAndRepaired) {
  // The first run of the first result line is worker 0's: `"results":[[0,[[ID,FITNESS,...`.
  const auto [run, where] = flip_journal_digit("fitness", R"("results":[[0,[[)", 1, 0);
  refused_then_repaired(run, where, 1);
}

TEST_F(FarmDamage, ABitFlipInAResultsJobIdIsRefusedAndRepaired) {
  const auto [run, where] = flip_journal_digit("job-id", R"("results":[[0,[[)", 0, 0);
  refused_then_repaired(run, where, 1);
}

TEST_F(FarmDamage, ABitFlipInADispatchedGeneIsRefusedAndRepaired) {
  const auto [run, where] =
      flip_journal_digit("genes", R"("jobs":[[)", 1, 0);  // a digit of the first job's Z85 genes
  refused_then_repaired(run, where, 1);
}

// A line whose checksum is right but which nests 100,000 arrays deep (someone who can write the
// run dir): refused by the depth limit before parsing, never a stack overflow.
TEST_F(FarmDamage, ADeeplyNestedLineWithAValidChecksumIsRefusedByTheDepthLimit) {
  const std::string run = copy_of_reference("nested");
  const std::string journal = read_file(run + "/journal.jsonl");
  const std::size_t lines =
      static_cast<std::size_t>(std::count(journal.begin(), journal.end(), '\n'));
  const std::string run_id =
      nlohmann::json::parse(journal.substr(0, journal.find('\n'))).at("run_id").get<std::string>();
  write_file(run + "/journal.jsonl",
             journal + Journal::seal(run_id, R"({"type":"results","x":)" + std::string(100000, '[')));
  FarmProcess refused({"run", "--resume", run, "--workers", "1", "--quiet"});
  ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_EQ(refused.count_lines("nests deeper than 64 levels"), 1u) << refused.all_output();
  refused_then_repaired(run, "journal.jsonl:" + std::to_string(lines + 1) + ":", 0);
}

TEST_F(FarmDamage, AChangedSnapshotIsRefused) {
  const std::string run = copy_of_reference("snapshot");
  std::string snapshot = read_file(run + "/scenario.json");
  const std::size_t at = snapshot.find("farm-test");
  ASSERT_NE(at, std::string::npos);
  snapshot[at] = 'F';  // still valid JSON, and a valid scenario: only the checksum sees it
  write_file(run + "/scenario.json", snapshot);
  FarmProcess refused({"run", "--resume", run, "--workers", "1", "--quiet"});
  EXPECT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_GE(refused.count_lines("scenario.json: checksum mismatch"), 1u) << refused.all_output();
}

TEST_F(FarmDamage, AJournalOfTheFormerFormatIsRefusedNamingItsFormat) {
  const std::string run = copy_of_reference("format1");
  write_file(
      run + "/journal.jsonl",
      R"({"type":"start","run_id":"x","scenario_hash":"y","seed":11,"resumed":false,"pid":1})"
      "\n");
  FarmProcess refused({"run", "--resume", run, "--workers", "1", "--quiet"});
  EXPECT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_GE(refused.count_lines("journal format 1"), 1u) << refused.all_output();
}

TEST_F(FarmDamage, ACheckpointedRunResumesFromItsCheckpointAndADamagedOneIsRefusedAndRepaired) {
  write_file(dir_->path("c.json"), sphere_scenario(12, 6).dump());
  FarmProcess run({"run", "--scenario", dir_->path("c.json"), "--workers", "2", "--run-dir",
                   dir_->path("ck"), "--quiet", "--checkpoint-s", "0.000001"});
  ASSERT_EQ(run.wait_exit(120s), std::optional<int>(0)) << run.all_output();
  EXPECT_EQ(read_json(dir_->path("ck/result.json")).at("best_fitness"),
            read_json(dir_->path("ref/result.json")).at("best_fitness"));
  const std::string checkpoint = dir_->path("ck/checkpoint.bin");
  ASSERT_TRUE(std::filesystem::exists(checkpoint));
  {
    const std::string result = read_file(dir_->path("ck/result.json"));
    FarmProcess resumed({"run", "--resume", dir_->path("ck"), "--workers", "1"});
    ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
    EXPECT_GE(resumed.count_lines("checkpoint at journal byte"), 1u) << resumed.all_output();
    EXPECT_EQ(resumed.count_lines("already finished"), 1u) << resumed.all_output();
    EXPECT_EQ(read_file(dir_->path("ck/result.json")), result);
  }
  const auto size = std::filesystem::file_size(checkpoint);
  flip_low_bit(checkpoint, static_cast<std::size_t>(size / 2));
  FarmProcess refused({"run", "--resume", dir_->path("ck"), "--workers", "1", "--quiet"});
  ASSERT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_GE(refused.count_lines("checkpoint.bin: damaged checkpoint"), 1u) << refused.all_output();
  EXPECT_GE(refused.count_lines("--repair"), 1u) << refused.all_output();
  FarmProcess repaired({"run", "--resume", dir_->path("ck"), "--workers", "1", "--repair"});
  ASSERT_EQ(repaired.wait_exit(60s), std::optional<int>(0)) << repaired.all_output();
  EXPECT_GE(repaired.count_lines("ignoring the checkpoint"), 1u) << repaired.all_output();
  EXPECT_EQ(read_json(dir_->path("ck/result.json")).at("best_genes"),
            read_json(dir_->path("ref/result.json")).at("best_genes"));
}

TEST(FarmResume, AFinishedRunWritesAFinalCheckpointOnlyPastFourMiBOfJournal) {
  // docs/journal.md "Checkpoints": a finished run with at most 4 MiB journaled since its last
  // checkpoint writes none at its end (a resume replays that tail), one past it. No checkpoint
  // is due on the way here (30 s, 32 MiB). Both resume as finished runs, their result unchanged.
  TempDir dir;
  constexpr std::uintmax_t kFinalCheckpointJournalBytes = std::uintmax_t{4} << 20;
  for (const int generations : {180, 260}) {  // journals of about 3.5 and 4.8 MiB
    SCOPED_TRACE(std::to_string(generations) + " generations");
    const std::string run = dir.path("run" + std::to_string(generations));
    const std::string scenario = dir.path("s" + std::to_string(generations) + ".json");
    write_file(scenario, sphere_scenario(400, generations).dump());
    FarmProcess finished(
        {"run", "--scenario", scenario, "--workers", "2", "--run-dir", run, "--quiet"});
    ASSERT_EQ(finished.wait_exit(120s), std::optional<int>(0)) << finished.all_output();
    const std::uintmax_t journal = std::filesystem::file_size(run + "/journal.jsonl");
    const bool past = journal > kFinalCheckpointJournalBytes;
    ASSERT_EQ(past, generations == 260) << journal << " journal bytes";
    EXPECT_EQ(std::filesystem::exists(run + "/checkpoint.bin"), past);
    const std::string result = read_file(run + "/result.json");
    FarmProcess again({"run", "--resume", run, "--workers", "1", "--quiet"});
    ASSERT_EQ(again.wait_exit(60s), std::optional<int>(0)) << again.all_output();
    EXPECT_EQ(again.count_lines("already finished"), 1u) << again.all_output();
    EXPECT_EQ(again.count_lines("checkpoint at journal byte"), past ? 1u : 0u)
        << again.all_output();
    EXPECT_EQ(read_file(run + "/result.json"), result);
  }
}

TEST(FarmResume, AKilledRunResumesFromAMidRunCheckpointToTheUninterruptedResult) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 12, 0.002);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();
  {
    FarmProcess doomed({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                        dir.path("run"), "--checkpoint-s", "0.000001"});
    ASSERT_TRUE(doomed.wait_for_line("gen 5/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  ASSERT_TRUE(std::filesystem::exists(dir.path("run/checkpoint.bin")));
  FarmProcess resumed(
      {"run", "--resume", dir.path("run"), "--workers", "2", "--checkpoint-s", "0.000001"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_GE(resumed.count_lines("checkpoint at journal byte"), 1u) << resumed.all_output();
  const auto expected = read_json(dir.path("ref/result.json"));
  const auto actual = read_json(dir.path("run/result.json"));
  expect_same_fields(actual, expected,
                     {"best_genes", "best_fitness", "evaluations", "unique_designs", "generations"});
}

TEST(FarmResume, ADesignThatCrashedOnceBeforeTheKillIsOnItsLastAttemptAfterResume) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 4);
  scenario["fault"] = {
      {"crash_probability", 0.2}};  // decided per genes: a crashing design always crashes
  write_file(dir.path("s.json"), scenario.dump());
  // A line per message (--journal-hold-s 0), so that a line can end right after the crash.
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                         dir.path("ref"), "--quiet", "--checkpoint-s", "0", "--journal-hold-s",
                         "0"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();
  const auto expected = read_json(dir.path("ref/result.json"));
  ASSERT_GT(expected.at("crashes").get<long long>(), 0);

  // "Killed" right after the first line recording a crash that gets one more try.
  std::filesystem::copy(dir.path("ref"), dir.path("run"), std::filesystem::copy_options::recursive);
  std::filesystem::remove(dir.path("run/result.json"));
  const std::string journal = read_file(dir.path("run/journal.jsonl"));
  const std::size_t crash = journal.find(R"(,"crashed",false])");
  ASSERT_NE(crash, std::string::npos);
  const std::size_t cut = journal.find('\n', crash) + 1;
  const std::size_t id_start = journal.rfind('[', crash) + 1;
  const std::uint64_t crashed_job = std::stoull(journal.substr(id_start, crash - id_start));
  write_file(dir.path("run/journal.jsonl"), journal.substr(0, cut));
  nlohmann::json crashed_genes;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "dispatch" && j.at("job_id") == crashed_job) crashed_genes = j.at("genes");
  }
  ASSERT_FALSE(crashed_genes.is_null());

  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  int starts = 0, attempts_after = 0, results_after = 0;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "start") ++starts;
    if (starts < 2 || j.value("genes", nlohmann::json()) != crashed_genes) continue;
    if (j.at("type") == "dispatch") {
      ++attempts_after;
      EXPECT_EQ(j.at("attempt"), 2) << "the crash limit was reset by the resume";
    }
    if (j.at("type") == "result") {
      ++results_after;
      EXPECT_TRUE(j.at("final").get<bool>()) << "the design was given a third try";
      EXPECT_EQ(j.at("result").at("reason"), "crashed");
    }
  }
  EXPECT_EQ(attempts_after, 1);
  EXPECT_EQ(results_after, 1);
  const auto actual = read_json(dir.path("run/result.json"));
  expect_same_fields(actual, expected, {"best_genes", "crashes"});
}

TEST(ResultCache, EvictsTheOldestBeyondItsBoundAndRoundTripsInInsertionOrder) {
  ResultCache cache(3);
  const auto key = [](double x) { return gene_key({x, -x}); };
  const auto result = [](double f) {
    CachedResult r;
    r.fitness = f;
    return r;
  };
  EXPECT_TRUE(cache.insert(key(1), result(10)));
  EXPECT_TRUE(cache.insert(key(2), result(20)));
  EXPECT_FALSE(cache.insert(key(1), result(99))) << "the first result of a design wins";
  EXPECT_TRUE(cache.insert(key(3), result(30)));
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.evictions(), 0);
  EXPECT_TRUE(cache.insert(key(4), result(40)));  // one over the bound: the oldest (1) goes
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.evictions(), 1);
  EXPECT_EQ(cache.find(key(1)), nullptr);
  ASSERT_NE(cache.find(key(2)), nullptr);
  EXPECT_EQ(cache.find(key(2))->fitness, 20);

  std::string bytes;
  cache.write(bytes);
  ResultCache copy(3);
  std::string_view in(bytes);
  copy.read(in);
  EXPECT_TRUE(in.empty());
  EXPECT_EQ(copy.size(), 3u);
  EXPECT_TRUE(copy.insert(key(5), result(50)));  // the copy evicts what the original would: 2
  EXPECT_EQ(copy.find(key(2)), nullptr);
  EXPECT_NE(copy.find(key(3)), nullptr);
  std::string_view cut(bytes.data(), bytes.size() - 1);
  EXPECT_THROW(copy.read(cut), std::runtime_error);
}

TEST(FarmResume, ABoundedCacheEndsWithTheUnboundedResultAcrossAKillAndResume) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(16, 12, 0.002).dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();
  const auto expected = read_json(dir.path("ref/result.json"));
  {
    FarmProcess doomed({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                        dir.path("run"), "--cache-designs", "8", "--checkpoint-s", "0.000001"});
    ASSERT_TRUE(doomed.wait_for_line("gen 5/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  FarmProcess resumed(
      {"run", "--resume", dir.path("run"), "--workers", "2", "--quiet", "--cache-designs", "8"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  const auto actual = read_json(dir.path("run/result.json"));
  expect_same_fields(actual, expected, {"best_genes", "best_fitness", "evaluations"});
  // Elites come back every generation; with 8 designs cached some are evicted and simulated again.
  EXPECT_GT(actual.at("unique_designs").get<long long>(),
            expected.at("unique_designs").get<long long>());
}

TEST(FarmResume, ASteadyStateRunResumesFromACheckpointWithOutstandingJobsAndUsesItsWholeBudget) {
  TempDir dir;
  auto scenario = sphere_scenario(8, 30, 0.002);
  scenario["ga"]["algorithm"] = "steady_state";
  write_file(dir.path("s.json"), scenario.dump());
  {
    FarmProcess doomed({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--slots", "2",
                        "--run-dir", dir.path("run"), "--checkpoint-s", "0.000001"});
    ASSERT_TRUE(doomed.wait_for_line("gen 10/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_GE(resumed.count_lines("checkpoint at journal byte"), 1u) << resumed.all_output();
  const auto actual = read_json(dir.path("run/result.json"));
  EXPECT_EQ(actual.at("evaluations").get<long long>(), 8 * 30);
  EXPECT_EQ(actual.at("stop_reason"), "max_evaluations");
}

TEST(FarmRunDir, ASnapshotThatCannotBeWrittenIsReportedWithTheSystemsReason) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 2).dump());
  std::filesystem::create_directories(dir.path("run/scenario.json"));  // rename() fails: EISDIR
  FarmProcess run(
      {"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("run")});
  EXPECT_EQ(run.wait_exit(30s), std::optional<int>(2)) << run.all_output();
  EXPECT_GE(run.count_lines("scenario.json: cannot replace \\(Is a directory\\)"), 1u)
      << run.all_output();
  // The failed write leaves no temporary file behind.
  for (const auto& entry : std::filesystem::directory_iterator(dir.path("run")))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace gripfarm::test
