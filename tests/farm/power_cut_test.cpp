// A power cut, simulated: the coordinator is SIGKILLed mid-run and its journal cut at a byte the
// durability policy does not promise to keep (docs/journal.md, "Durability"). Under --sync
// checkpoint everything up to the last checkpoint's journal offset was fdatasynced before the
// checkpoint was written; anything after it may be gone, down to a torn line. --sync
// generation keeps more (its sync points include the checkpoint's), so a cut anywhere past the
// checkpoint's offset covers both. A resume from such a cut ends bit-identical to an
// uninterrupted run; a cut before the offset (what only --sync none allows) is refused, naming
// the checkpoint, and --repair recovers it.

#include <filesystem>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "coordinator/run/checkpoint.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/result_cache.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

class FarmPowerCut : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    write_file(dir_->path("s.json"), sphere_scenario(16, 12, 0.002).dump());
    FarmProcess reference({"run", "--scenario", dir_->path("s.json"), "--workers", "2",
                           "--run-dir", dir_->path("ref"), "--quiet"});
    ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();
    // The run that loses power: checkpoints as often as generations end, killed mid-run.
    FarmProcess doomed({"run", "--scenario", dir_->path("s.json"), "--workers", "2", "--run-dir",
                        dir_->path("cut"), "--sync", "checkpoint", "--checkpoint-s", "0.000001"});
    ASSERT_TRUE(doomed.wait_for_line("gen 6/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  /// A copy of the killed run's directory whose journal is cut to `bytes`.
  std::string cut_copy(const std::string& name, std::uintmax_t bytes) {
    const std::string copy = dir_->path(name);
    std::filesystem::copy(dir_->path("cut"), copy, std::filesystem::copy_options::recursive);
    std::filesystem::resize_file(copy + "/journal.jsonl", bytes);
    return copy;
  }

  static std::uint64_t checkpoint_offset() {
    CheckpointState state;
    ResultCache cache(1 << 20);
    if (!read_checkpoint(dir_->path("cut/checkpoint.bin"), state, cache)) return 0;
    return state.journal_offset;
  }

  /// The resumed journal is whole again: every line from the first sealed and parsed (the torn
  /// line the cut left was cut off before appending), none torn.
  static void expect_clean_journal(const std::string& run) {
    ResultCache cache(1 << 20);
    JournalReplay replay;
    EXPECT_NO_THROW(read_journal(run + "/journal.jsonl", JournalReadOptions{}, cache, replay));
    EXPECT_FALSE(replay.torn_last_line);
    EXPECT_EQ(replay.repaired_lines, 0);
  }

  void expect_uninterrupted_result(const std::string& run) {
    const auto expected = read_json(dir_->path("ref/result.json"));
    const auto actual = read_json(run + "/result.json");
    expect_same_fields(actual, expected,
                       {"best_genes", "best_fitness", "evaluations", "unique_designs", "generations"});
  }

  static TempDir* dir_;
};

TempDir* FarmPowerCut::dir_ = nullptr;

TEST_F(FarmPowerCut, AJournalCutAnywhereTheDurabilityBoundAllowsResumesToTheUninterruptedResult) {
  const std::uint64_t offset = checkpoint_offset();
  const auto size = std::filesystem::file_size(dir_->path("cut/journal.jsonl"));
  ASSERT_GT(offset, 0u) << "the killed run wrote no checkpoint";
  ASSERT_GE(size, offset) << "the journal is shorter than its checkpoint's offset";
  const unsigned seed = std::random_device{}();
  std::mt19937 rng(seed);
  // The bound's two ends and a byte in between, most likely in the middle of a line; as a set,
  // since they coincide when the kill came right after a checkpoint (nothing journaled since).
  std::set<std::uint64_t> cuts{offset};
  if (size > offset + 1) {
    cuts.insert(std::uniform_int_distribution<std::uint64_t>(offset, size - 1)(rng));
    cuts.insert(size - 1);
  }
  for (const std::uint64_t cut : cuts) {
    SCOPED_TRACE("journal cut to " + std::to_string(cut) + " of " + std::to_string(size) +
                 " bytes (checkpoint at " + std::to_string(offset) + ", random seed " +
                 std::to_string(seed) + ")");
    const std::string run = cut_copy("at-" + std::to_string(cut), cut);
    FarmProcess resumed({"run", "--resume", run, "--workers", "2", "--sync", "checkpoint"});
    ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
    EXPECT_EQ(resumed.count_lines("checkpoint at journal byte " + std::to_string(offset)), 1u)
        << resumed.all_output();
    expect_uninterrupted_result(run);
    expect_clean_journal(run);
  }
}

TEST_F(FarmPowerCut, AJournalCutBeforeTheCheckpointIsRefusedAndRepairedToTheUninterruptedResult) {
  const std::uint64_t offset = checkpoint_offset();
  ASSERT_GT(offset, 0u);
  const std::string run = cut_copy("before", offset - 1);  // one byte short of the bound
  FarmProcess refused({"run", "--resume", run, "--workers", "2"});
  EXPECT_EQ(refused.wait_exit(60s), std::optional<int>(2)) << refused.all_output();
  EXPECT_EQ(refused.count_lines("checkpoint.bin: covers " + std::to_string(offset) +
                                " journal bytes but .*journal.jsonl has " +
                                std::to_string(offset - 1)),
            1u)
      << refused.all_output();
  FarmProcess repaired({"run", "--resume", run, "--workers", "2", "--repair"});
  ASSERT_EQ(repaired.wait_exit(120s), std::optional<int>(0)) << repaired.all_output();
  expect_uninterrupted_result(run);
}

}  // namespace
}  // namespace gripfarm::test
