// checkpoint.bin read in one streamed pass (coordinator/run/checkpoint.cpp): what was written
// comes back, cache included, and damage anywhere in the file is refused as a damaged
// checkpoint, even though the cache is rebuilt before the trailer's checksum is read.

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "coordinator/run/checkpoint.hpp"
#include "coordinator/run/journal.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

CheckpointState some_state() {
  CheckpointState s;
  s.run_id = "0123456789abcdef";
  s.scenario_hash = "feedfacecafebeef";
  s.journal_offset = 123'456;
  s.next_job_id = 4'001;
  s.figures.told = 4'000;
  s.figures.unique_designs = 3'990;
  s.figures.simulated_before = 3'995;
  s.optimizer_state = std::string(5'000, 'o');
  s.open_jobs[4'000] = gene_key({1, 2, 3});
  s.crash_attempts[gene_key({4, 5, 6})] = 1;
  s.earlier_sessions_s = 12.5;
  s.session_start_t = 1'797'293'877.049;
  s.session_s = 3.25;
  return s;
}

/// A cache of `designs` 8-gene designs, more than one read buffer's worth (1 MiB) of them.
void fill(ResultCache& cache, int designs) {
  for (int i = 0; i < designs; ++i) {
    CachedResult r;
    r.fitness = i * 0.125;
    r.f_hold_n = i;
    cache.insert(gene_key({double(i), 1, 2, 3, 4, 5, 6, 7}), r);
  }
}

TEST(CheckpointFile, ComesBackAsWrittenWithACacheLargerThanItsReadBuffer) {
  TempDir dir;
  const std::string path = dir.path("checkpoint.bin");
  ResultCache cache;
  fill(cache, 20'000);  // about 2 MB in the file
  write_checkpoint(path, some_state(), cache);
  CheckpointState back;
  ResultCache restored;
  ASSERT_TRUE(read_checkpoint(path, back, restored));
  const CheckpointState expected = some_state();
  EXPECT_EQ(back.run_id, expected.run_id);
  EXPECT_EQ(back.journal_offset, expected.journal_offset);
  EXPECT_EQ(back.next_job_id, expected.next_job_id);
  EXPECT_EQ(back.figures.simulated_before, expected.figures.simulated_before);
  EXPECT_EQ(back.optimizer_state, expected.optimizer_state);
  EXPECT_EQ(back.open_jobs, expected.open_jobs);
  EXPECT_EQ(back.crash_attempts, expected.crash_attempts);
  EXPECT_EQ(back.session_start_t, expected.session_start_t);
  std::string a, b;
  cache.write(a);
  restored.write(b);
  EXPECT_EQ(a, b);
  EXPECT_FALSE(read_checkpoint(dir.path("none.bin"), back, restored));
}

TEST(CheckpointFile, AFlippedBitOrACutAnywhereIsADamagedCheckpoint) {
  TempDir dir;
  const std::string path = dir.path("checkpoint.bin");
  ResultCache cache;
  fill(cache, 20'000);
  write_checkpoint(path, some_state(), cache);
  const std::string good = read_file(path);
  // The magic, the format line, the state, the cache's count, a key, a figure, the last
  // entry, the trailer.
  const std::vector<std::size_t> offsets{0,       21,      40,          good.size() / 3,
                                         good.size() / 2, good.size() - 20, good.size() - 14,
                                         good.size() - 3};
  for (const std::size_t at : offsets) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    write_file(path, bad);
    CheckpointState s;
    ResultCache c;
    try {
      read_checkpoint(path, s, c);
      ADD_FAILURE() << "a bit flipped at byte " << at << " of " << good.size() << " was read";
    } catch (const JournalError& e) {
      EXPECT_NE(std::string(e.what()).find("checkpoint.bin: damaged checkpoint"),
                std::string::npos)
          << e.what();
    }
  }
  for (const std::size_t length : {std::size_t{10}, good.size() / 2, good.size() - 1}) {
    write_file(path, good.substr(0, length));
    CheckpointState s;
    ResultCache c;
    EXPECT_THROW(read_checkpoint(path, s, c), JournalError) << "cut at " << length;
  }
  write_file(path, good);
  CheckpointState s;
  ResultCache c;
  EXPECT_TRUE(read_checkpoint(path, s, c)) << "the undamaged file reads";
}

}  // namespace
}  // namespace gripfarm::test
