// A caught liar's results withdrawn (docs/security.md, "Re-evaluation"; docs/journal.md): the
// withdrawal line, the replay that leaves its jobs' results out, and the detection probability
// of --verify-share's sampling.

#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "common/scenario.hpp"
#include "coordinator/broker/verification.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/run_ledger.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm {
namespace {

constexpr const char* kRun = "00112233aabbccdd";

EvalResult ok(double fitness) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  r.wall_time_s = 0.5;
  return r;
}

JournalWithdrawal liar_withdrawal(std::vector<std::uint64_t> job_ids) {
  JournalWithdrawal w;
  w.worker = "liar:7";
  w.key = "K3y";
  w.connection = "00ab";
  w.reason = "--verify-share: its answer differs";
  w.t = 1797293877.049;
  w.job_ids = std::move(job_ids);
  return w;
}

/// Design A answered by the liar (job 1, fitness 0.9) and withdrawn, then again by an honest
/// worker (job 3, fitness 1.0); design B answered by the liar only (job 2, withdrawn too).
std::string journal_with_a_withdrawal(const test::TempDir& dir) {
  const std::string path = dir.path("journal.jsonl");
  const EvalResult lie_a = ok(0.9), lie_b = ok(2.5), truth_a = ok(1.0);
  const std::vector<double> a{1, 2}, b{3, 4};
  std::ofstream out(path, std::ios::binary);
  out << Journal::start_line(kRun, "hash", "crc", 1, false)
      << Journal::dispatch_line(kRun, "liar:7", {{1, a}, {2, b}})
      << Journal::result_line(kRun, "liar:7", {{1, true, &lie_a}, {2, true, &lie_b}})
      << Journal::withdrawal_line(kRun, liar_withdrawal({1, 2}))
      << Journal::dispatch_line(kRun, "honest:8", {{3, a}})
      << Journal::result_line(kRun, "honest:8", {{3, true, &truth_a}});
  return path;
}

TEST(Withdrawal, AWithdrawalLineRoundTripsThroughTheJournal) {
  test::TempDir dir;
  const std::string path = journal_with_a_withdrawal(dir);
  ResultCache cache;
  JournalReplay replay;
  read_journal(path, JournalReadOptions{}, cache, replay);
  ASSERT_EQ(replay.withdrawals.size(), 1u);
  const JournalWithdrawal& w = replay.withdrawals[0];
  EXPECT_EQ(w.worker, "liar:7");
  EXPECT_EQ(w.key, "K3y");
  EXPECT_EQ(w.connection, "00ab");
  EXPECT_EQ(w.reason, "--verify-share: its answer differs");
  EXPECT_DOUBLE_EQ(w.t, 1797293877.049);
  EXPECT_EQ(w.job_ids, (std::vector<std::uint64_t>{1, 2}));
}

TEST(Withdrawal, AReaderThatDoesNotLeaveTheJobsOutKeepsTheLiesFirstResult) {
  // Why a resume meeting a withdrawal reads again: in one pass the lie came first and won.
  test::TempDir dir;
  ResultCache cache;
  JournalReplay replay;
  read_journal(journal_with_a_withdrawal(dir), JournalReadOptions{}, cache, replay);
  EXPECT_EQ(cache.find(gene_key(std::vector<double>{1, 2}))->fitness, 0.9);
  EXPECT_EQ(replay.simulated, 3);
}

TEST(Withdrawal, TheReplayLeavesTheWithdrawnResultsOutAndTheHonestOneCounts) {
  test::TempDir dir;
  JournalReadOptions options;
  options.withdrawn = {1, 2};
  ResultCache cache;
  JournalReplay replay;
  read_journal(journal_with_a_withdrawal(dir), options, cache, replay);
  const CachedResult* a = cache.find(gene_key(std::vector<double>{1, 2}));
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->fitness, 1.0) << "the honest result, not the withdrawn lie";
  EXPECT_EQ(cache.find(gene_key(std::vector<double>{3, 4})), nullptr)
      << "a design only the liar answered has no result: it is simulated again";
  EXPECT_EQ(replay.results, 1);
  EXPECT_EQ(replay.simulated, 1) << "withdrawn results are not counted as simulated";
}

TEST(Withdrawal, OnlyTheJobsNamedAreLeftOut) {
  test::TempDir dir;
  JournalReadOptions options;
  options.withdrawn = {2};
  ResultCache cache;
  JournalReplay replay;
  read_journal(journal_with_a_withdrawal(dir), options, cache, replay);
  EXPECT_EQ(cache.find(gene_key(std::vector<double>{1, 2}))->fitness, 0.9);
  EXPECT_EQ(cache.find(gene_key(std::vector<double>{3, 4})), nullptr);
}

TEST(Withdrawal, AWithdrawalLineWhoseJobsWereChangedIsRefusedLikeAnyDamagedLine) {
  test::TempDir dir;
  const std::string path = journal_with_a_withdrawal(dir);
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = text.find("\"job_ids\":[1,2]");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 15, "\"job_ids\":[1,9]");  // withdraw another job than the liar's
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  ResultCache cache;
  JournalReplay replay;
  EXPECT_THROW(read_journal(path, JournalReadOptions{}, cache, replay), JournalError);
  EXPECT_THROW(read_withdrawals(path, kRun, text.size()), JournalError);
}

TEST(Withdrawal, TheLinesACheckpointCoversAreFoundWithoutReplayingThem) {
  test::TempDir dir;
  const std::string path = journal_with_a_withdrawal(dir);
  std::ifstream in(path);
  std::string line;
  std::uint64_t before_withdrawal = 0;
  for (int i = 0; i < 3 && std::getline(in, line); ++i) before_withdrawal += line.size() + 1;
  std::getline(in, line);
  const std::uint64_t after_withdrawal = before_withdrawal + line.size() + 1;
  EXPECT_TRUE(read_withdrawals(path, kRun, before_withdrawal).empty());
  const auto found = read_withdrawals(path, kRun, after_withdrawal);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].job_ids, (std::vector<std::uint64_t>{1, 2}));
  EXPECT_THROW(read_withdrawals(path, "ffffffffffffffff", after_withdrawal), JournalError)
      << "sealed for another run";
}

/// A run directory whose journal holds design A's result from a liar (job 1), and a checkpoint
/// written before or after the liar's withdrawal.
class LedgerWithALiar : public ::testing::Test {
 protected:
  const Scenario scenario_ = load_scenario(std::string(GRIPFARM_SOURCE_DIR) +
                                           "/tests/security/scenarios/rastrigin_small.json");
  test::TempDir dir_;
  const std::vector<double> a_{1, 2, 3, 4};

  std::unique_ptr<Optimizer> fresh() const {
    return make_optimizer(scenario_.ga, scenario_.bounds, scenario_.seed);
  }
  void write_run(bool checkpoint_after_withdrawal) {
    RunLedger run(scenario_, LedgerOptions{dir_.path("run"), false, false, 30.0}, [](auto&) {});
    run.lock();
    auto optimizer = fresh();
    ResultCache cache;
    JobTable jobs;
    run.open(optimizer, cache, [this] { return fresh(); });
    run.start_session();
    const EvalResult lie = ok(0.5);
    run.journal().append(Journal::dispatch_line(run.run_id(), "liar:7", {{1, a_}}));
    run.journal().append(Journal::result_line(run.run_id(), "liar:7", {{1, true, &lie}}));
    cache.insert(gene_key(a_), CachedResult::of(lie));
    if (!checkpoint_after_withdrawal) run.write_checkpoint(*optimizer, jobs, cache);
    run.withdraw(liar_withdrawal({1}));
    if (checkpoint_after_withdrawal) {
      cache.clear();  // as the rebuild leaves it
      run.write_checkpoint(*optimizer, jobs, cache);
    }
  }
};

TEST_F(LedgerWithALiar, AResumeIgnoresACheckpointWrittenBeforeTheWithdrawal) {
  write_run(/*checkpoint_after_withdrawal=*/false);
  RunLedger resumed(scenario_, LedgerOptions{dir_.path("run"), true, false, 30.0}, [](auto&) {});
  resumed.lock();
  auto optimizer = fresh();
  ResultCache cache;
  const RunLedger::Opened opened = resumed.open(optimizer, cache, [this] { return fresh(); });
  EXPECT_FALSE(opened.restored) << "the checkpoint holds the withdrawn result";
  EXPECT_EQ(cache.find(gene_key(a_)), nullptr);
  ASSERT_EQ(resumed.withdrawals().size(), 1u);
  EXPECT_EQ(resumed.withdrawals()[0].job_ids, (std::vector<std::uint64_t>{1}));
  EXPECT_EQ(resumed.figures().simulated_total(), 0);
}

TEST_F(LedgerWithALiar, AResumeFromACheckpointAfterTheWithdrawalStillNamesIt) {
  write_run(/*checkpoint_after_withdrawal=*/true);
  RunLedger resumed(scenario_, LedgerOptions{dir_.path("run"), true, false, 30.0}, [](auto&) {});
  resumed.lock();
  auto optimizer = fresh();
  ResultCache cache;
  const RunLedger::Opened opened = resumed.open(optimizer, cache, [this] { return fresh(); });
  EXPECT_TRUE(opened.restored);
  EXPECT_EQ(cache.find(gene_key(a_)), nullptr);
  ASSERT_EQ(resumed.withdrawals().size(), 1u) << "found before the checkpoint's offset, for result.json";
  EXPECT_EQ(resumed.withdrawals()[0].worker, "liar:7");
  EXPECT_EQ(resumed.withdrawals()[0].key, "K3y");
}

TEST(VerificationOdds, ALiarOnEveryAnswerIsCaughtWithOneMinusTheMissedShareToTheN) {
  EXPECT_NEAR(caught_within(0.1, 50), 1 - std::pow(0.9, 50), 1e-15);
  EXPECT_NEAR(caught_within(0.1, 50), 0.99485, 1e-5);
  EXPECT_EQ(caught_within(0.0, 1000), 0.0);
  EXPECT_EQ(caught_within(1.0, 1), 1.0);
  // 99 % within 50 answers needs a share of 8.8 %: 8.7 % falls short, 8.9 % is enough.
  const double share = share_for(0.99, 50);
  EXPECT_NEAR(share, 0.08799, 1e-5);  // 1 - exp(ln(0.01) / 50)
  EXPECT_NEAR(caught_within(share, 50), 0.99, 1e-12);
  EXPECT_LT(caught_within(0.087, 50), 0.99);
  EXPECT_GT(caught_within(0.089, 50), 0.99);
}

TEST(VerificationOdds, TheChosenDesignsCatchALiarAsOftenAsTheFormulaSays) {
  // 4000 liars each answering 50 random designs, every answer a lie: the share the genes' hash
  // picks must find the fraction 1 - (1 - X)^50 of them (binomial bounds, 5 sd).
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-5, 5);
  constexpr int kLiars = 4000, kAnswers = 50;
  for (const double share : {0.02, 0.05}) {
    int caught = 0;
    for (int liar = 0; liar < kLiars; ++liar) {
      bool found = false;
      for (int a = 0; a < kAnswers; ++a) {
        const std::vector<double> genes{u(rng), u(rng), u(rng), u(rng)};
        found = chosen_for_verification(5, genes, share) || found;
      }
      caught += found;
    }
    const double p = caught_within(share, kAnswers);
    const double sd = std::sqrt(kLiars * p * (1 - p));
    EXPECT_NEAR(caught, kLiars * p, 5 * sd) << "share " << share;
  }
}

}  // namespace
}  // namespace gripfarm
