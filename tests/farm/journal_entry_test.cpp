// Result entries of journal format 4 and 5 (docs/journal.md, "Result entries"): each one holds what
// the cache keeps of a result, read back bit for bit, and never the diagnostics; a journal
// of format 3 (results with their diagnostics) is still read and resumed.

#include <cstring>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/protocol.hpp"
#include "coordinator/run/journal.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

constexpr const char* kRun = "00112233445566aa";

void expect_same(const CachedResult& a, const CachedResult& b) {
  EXPECT_EQ(bits(a.fitness), bits(b.fitness));
  EXPECT_EQ(bits(a.thesis_fitness), bits(b.thesis_fitness));
  EXPECT_EQ(bits(a.f_hold_n), bits(b.f_hold_n));
  EXPECT_EQ(bits(a.safety_factor), bits(b.safety_factor));
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(a.penalised, b.penalised);
  EXPECT_EQ(a.simulated, b.simulated);
  EXPECT_EQ(a.holds_2d, b.holds_2d);
}

/// A simulated gripper result with every diagnostic filled, as a worker sends it.
EvalResult simulated_result() {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.simulated = true;
  r.f_weight_n = 0.0981;
  r.f_hold_n = 0.3813720498;
  r.safety_factor = r.f_hold_n / r.f_weight_n;
  r.fitness = r.f_weight_n / r.f_hold_n;
  r.f_support_n = 0.2;
  r.thesis_fitness = r.f_weight_n / r.f_support_n;
  r.holds_2d = true;
  r.lift = true;
  r.steps = 51234;
  r.wall_time_s = 0.0731;
  for (int i = 0; i < 6; ++i) {
    r.contacts.push_back(ContactReport{i % 2 ? "left" : "right", i, {1.25 * i, 3.5}, 0.01, 0.12,
                                       {0.6, 0.8}, {0.8, -0.6}, 0.05});
  }
  r.pullout = PulloutReport{true, true, "slip", 4.5, 1.2, 0.7, 0.31, 0.2, 0, 2.0, 1.1};
  return r;
}

/// A journal of one start line (format `format`), one dispatch per result and one result line
/// per result; returns its path.
std::string write_journal(const TempDir& dir, int format, const std::vector<std::string>& entries) {
  std::string text;
  std::string start = nlohmann::json{{"type", "start"},       {"format", format},
                                     {"run_id", kRun},        {"scenario_hash", "h"},
                                     {"scenario_crc", "c"},   {"seed", 1},
                                     {"resumed", false},      {"pid", 1}}
                          .dump();
  start.pop_back();
  text += Journal::seal(kRun, start);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const std::string id = std::to_string(i + 1);
    text += Journal::seal(kRun, R"({"type":"dispatch","worker":"w:1","jobs":[[)" + id + ",[" + id +
                                    ".5,2]]]");
    text += format >= 5 ? Journal::seal(kRun, R"({"type":"result","workers":["w:1"],"results":[[0,[)" +
                                                  entries[i] + "]]]")
                        : Journal::seal(kRun, R"({"type":"result","worker":"w:1","results":[)" +
                                                  entries[i] + "]");
  }
  const std::string path = dir.path("journal.jsonl");
  write_file(path, text);
  return path;
}

/// The result entry result_line() writes for job 1 (its text between "results":[[0,[ and ]]]).
std::string entry_of(const EvalResult& r, bool final = true) {
  const std::string line = Journal::result_line(kRun, "w:1", {Journal::Result{1, final, &r}});
  const auto from = line.find(R"("results":[[0,[)") + 15;
  const auto to = line.rfind(R"(]]],"crc")");
  return line.substr(from, to - from);
}

/// Reads `entries` back through read_journal; the cache holds each job's final result.
CachedResult read_back(const std::string& entry, int format = kJournalFormat) {
  TempDir dir;
  ResultCache cache(10);
  JournalReplay replay;
  read_journal(write_journal(dir, format, {entry}), JournalReadOptions{}, cache, replay);
  EXPECT_EQ(replay.results, 1);
  const CachedResult* hit = cache.find(gene_key({1.5, 2}));
  EXPECT_NE(hit, nullptr);
  return hit != nullptr ? *hit : CachedResult{};
}

TEST(JournalEntries, ASimulatedResultKeepsItsHoldingFiguresBitForBitAndNoDiagnostics) {
  const EvalResult r = simulated_result();
  const std::string entry = entry_of(r);
  EXPECT_EQ(entry.find("contacts"), std::string::npos) << entry;
  EXPECT_EQ(entry.find("diagnostics"), std::string::npos) << entry;
  // id, five numbers of up to 24 characters, null, true, two flags and the brackets.
  EXPECT_LE(entry.size(), 2 + 6 * 24 + 4 + 5 + 4 + 10u) << entry;
  expect_same(read_back(entry), CachedResult::of(r));
}

TEST(JournalEntries, APenaltyOfAPrecheckIsFourElementsAndRestoresItsThesisFigure) {
  const EvalResult r = graded_penalty_result(Reason::kTipGap, 370, 0.0933275128369);
  const std::string entry = entry_of(r);
  EXPECT_EQ(nlohmann::json::parse(entry).size(), 4u) << entry;
  const CachedResult back = read_back(entry);
  expect_same(back, CachedResult::of(r));
  EXPECT_EQ(bits(back.thesis_fitness), bits(r.fitness)) << "a penalty's thesis figure is itself";
}

TEST(JournalEntries, AnAnalyticResultIsThreeElementsAndACrashRetryCountsAnAttempt) {
  EvalResult ok;
  ok.penalised = false;
  ok.reason = Reason::kNone;
  ok.fitness = -0.0;  // its sign is a bit too
  ok.wall_time_s = 1e-6;
  EXPECT_EQ(nlohmann::json::parse(entry_of(ok)).size(), 3u) << entry_of(ok);
  expect_same(read_back(entry_of(ok)), CachedResult::of(ok));

  const EvalResult crashed = penalty_result(Reason::kCrashed, 40);
  const std::string retry = entry_of(crashed, /*final=*/false);
  EXPECT_EQ(retry, R"([1,40.0,0.0,"crashed",false])");
  TempDir dir;
  ResultCache cache(10);
  JournalReplay replay;
  read_journal(write_journal(dir, kJournalFormat, {retry}), JournalReadOptions{}, cache, replay);
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_EQ(replay.crash_attempts.at(gene_key({1.5, 2})), 1);
}

TEST(JournalEntries, AFormat3JournalWithDiagnosticsIsStillReadToTheSameCache) {
  const EvalResult r = simulated_result();
  nlohmann::json wire = job_result_to_json(JobResult{1, r});
  wire["final"] = true;
  expect_same(read_back(wire.dump(), 3), CachedResult::of(r));
}

TEST(JournalEntries, AFigureOutOfShapeIsADamagedLineAndAnUnknownFormatIsRefused) {
  for (const std::string bad : {R"([1,0.5,0.1,null,true,[1,2,3,2,0]])",  // a flag of 2
                                R"([1,0.5,0.1,null,true,[1,2,3,1]])",     // four figures
                                R"([1,0.5,0.1,null])",                   // null without figures
                                R"([1,0.5,0.1,null,true,[1,"x",3,1,0]])"}) {
    TempDir dir;
    ResultCache cache(10);
    JournalReplay replay;
    try {
      read_journal(write_journal(dir, kJournalFormat, {bad}), JournalReadOptions{}, cache, replay);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const JournalError& e) {
      EXPECT_NE(std::string(e.what()).find(":3: damaged line"), std::string::npos) << e.what();
    }
  }
  TempDir dir;
  ResultCache cache(10);
  JournalReplay replay;
  try {
    read_journal(write_journal(dir, kJournalFormat + 1, {}), JournalReadOptions{}, cache, replay);
    ADD_FAILURE() << "a journal of a later format was read";
  } catch (const JournalError& e) {
    EXPECT_NE(std::string(e.what()).find("journal format 6; this gripfarm reads journal formats 3 "
                                         "to 5"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace gripfarm::test
