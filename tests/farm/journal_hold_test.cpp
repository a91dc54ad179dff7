// Journal format 5 (docs/journal.md): genes in Z85, exact to the bit and refused when they are
// not what the writer writes; lines held until they are due, the results of several workers'
// messages in one line, in the order they arrived.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "coordinator/run/genes_z85.hpp"
#include "coordinator/run/journal.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

constexpr const char* kRun = "00112233445566aa";

double from_bits(std::uint64_t u) {
  double x;
  std::memcpy(&x, &u, sizeof x);
  return x;
}

TEST(GenesZ85, TheRfcVectorAndEveryBitOfAwkwardGenesRoundTrip) {
  // RFC 32's test vector: the bytes 86 4F D2 6F B5 59 F7 5B are "HelloWorld"; a gene is written
  // most significant byte first.
  std::string text;
  append_genes_z85(text, std::vector<double>{from_bits(0x864FD26FB559F75BULL)});
  EXPECT_EQ(text, "HelloWorld");
  const std::vector<double> genes{-0.0, 5e-324, std::numeric_limits<double>::max(), 1.0 / 3,
                                  11.999999999999998, 0.9440000000000002, -45.0, 0.0};
  text.clear();
  append_genes_z85(text, genes);
  ASSERT_EQ(text.size(), 10 * genes.size());
  const std::vector<double> back = genes_from_z85(text);
  ASSERT_EQ(back.size(), genes.size());
  for (std::size_t i = 0; i < genes.size(); ++i) EXPECT_EQ(bits(back[i]), bits(genes[i])) << i;
}

std::string refusal_of(const std::string& text) {
  try {
    genes_from_z85(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(GenesZ85, WhatTheWriterNeverWritesIsRefusedByName) {
  EXPECT_NE(refusal_of("HelloWorl").find("not a multiple of 10"), std::string::npos);
  EXPECT_NE(refusal_of("HelloWorld0").find("not a multiple of 10"), std::string::npos);
  EXPECT_NE(refusal_of("Hello\"orld").find("outside Z85's alphabet in gene 1"), std::string::npos);
  EXPECT_NE(refusal_of("HelloWorldHello\x01orld").find("alphabet in gene 2"), std::string::npos);
  EXPECT_NE(refusal_of("Hello_orld").find("alphabet"), std::string::npos);
  // "#" is digit 84: "#####" is 85^5 - 1, over 2^32 - 1; "%nSc0" is the largest group, 2^32 - 1.
  EXPECT_NE(refusal_of("#####00000").find("over 2^32 - 1"), std::string::npos);
  std::string largest;
  append_genes_z85(largest, std::vector<double>{from_bits(0xFFFFFFFF00000000ULL)});
  EXPECT_EQ(largest.substr(0, 5), "%nSc0");
  EXPECT_NE(refusal_of(largest).find("not a finite number"), std::string::npos) << "a NaN";
  std::string infinite;
  append_genes_z85(infinite, std::vector<double>{std::numeric_limits<double>::infinity()});
  EXPECT_NE(refusal_of(infinite).find("not a finite number"), std::string::npos);
  std::string finite;
  append_genes_z85(finite, std::vector<double>{std::numeric_limits<double>::max()});
  EXPECT_EQ(refusal_of(finite), "accepted");
}

EvalResult ok(double fitness) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  r.wall_time_s = 0.01;
  return r;
}

/// A journal with its start line written, holding lines for up to `hold_s`.
struct HeldJournal {
  TempDir dir;
  std::string path = dir.path("journal.jsonl");
  Journal journal;
  explicit HeldJournal(double hold_s) : journal(path, 0, kRun) {
    journal.set_max_hold_s(hold_s);
    journal.append(Journal::start_line(kRun, "hash", "crc", 1, false));
    journal.sync();
  }
  std::uintmax_t bytes() const { return std::filesystem::file_size(path); }
};

TEST(JournalHold, ACrashOnOneWorkerAndTheRetryOnAnotherKeepTheirOrderInOneLine) {
  HeldJournal held(3600);
  const std::vector<double> a{1.5, 2}, b{3.5, -4};
  held.journal.add_dispatches("w:1", {{1, a}});
  held.journal.add_dispatches("w:2", {{2, b}});
  const EvalResult one = ok(0.5), crash = penalty_result(Reason::kCrashed, 40), two = ok(0.25);
  held.journal.add_results("w:1", {{1, true, &one}});
  held.journal.add_results("w:2", {{2, false, &crash}});    // one more try: elsewhere
  held.journal.add_dispatches("w:1", {{2, b, 2, false}});  // the retry, on w:1
  held.journal.add_results("w:1", {{2, true, &two}});
  const std::uintmax_t before = held.bytes();
  held.journal.flush();
  EXPECT_GT(held.bytes(), before);

  ResultCache cache(10);
  JournalReplay replay;
  std::vector<std::string> workers;
  JournalReadOptions options;
  options.observe = [&](const JournalJobSeen& seen) {
    if (seen.entry != nullptr) workers.push_back(seen.worker + (seen.final ? "" : " crashed"));
  };
  read_journal(held.path, options, cache, replay);
  EXPECT_EQ(replay.dispatch_lines, 2) << "one dispatch line per worker";
  EXPECT_EQ(replay.result_lines, 1) << "one result line for both workers";
  EXPECT_EQ(workers, (std::vector<std::string>{"w:1", "w:2 crashed", "w:1"}));
  ASSERT_NE(cache.find(gene_key(a)), nullptr);
  ASSERT_NE(cache.find(gene_key(b)), nullptr);
  EXPECT_EQ(bits(cache.find(gene_key(b))->fitness), bits(0.25));
  EXPECT_TRUE(replay.crash_attempts.empty()) << "the crash came before its final result";
  EXPECT_TRUE(replay.open_jobs.empty());
  EXPECT_EQ(replay.max_job_id, 2u);
}

TEST(JournalHold, HeldLinesAreWrittenOnceDueByBytesOrAtOnceWithoutAHold) {
  HeldJournal held(3600);
  const std::uintmax_t start = held.bytes();
  const EvalResult r = ok(0.125);
  const std::vector<double> genes{1, 2, 3, 4, 5, 6, 7, 8};
  std::uint64_t id = 0;
  // Just below the byte bound nothing is written; the message that crosses it is.
  while (held.journal.size() - start + 200 < Journal::kMaxHoldBytes) {
    ++id;
    held.journal.add_dispatches("w:1", {{id, genes}});
    held.journal.add_results("w:1", {{id, true, &r}});
    held.journal.flush_if_due();
    ASSERT_EQ(held.bytes(), start) << "written at " << held.journal.size() - start << " bytes";
  }
  while (held.bytes() == start && held.journal.size() - start < Journal::kMaxHoldBytes + 1000) {
    ++id;
    held.journal.add_dispatches("w:1", {{id, genes}});
    held.journal.add_results("w:1", {{id, true, &r}});
    held.journal.flush_if_due();
  }
  EXPECT_GE(held.bytes() - start, Journal::kMaxHoldBytes);
  EXPECT_EQ(held.bytes(), held.journal.size()) << "nothing held after the write";

  HeldJournal eager(0);
  const std::uintmax_t eager_start = eager.bytes();
  eager.journal.add_results("w:1", {{1, true, &r}});
  EXPECT_EQ(eager.bytes(), eager_start);
  eager.journal.flush_if_due();
  EXPECT_GT(eager.bytes(), eager_start) << "--journal-hold-s 0 writes every loop turn";
}

TEST(JournalHold, AWithdrawalWrittenWithHeldResultsFollowsThem) {
  HeldJournal held(3600);
  const EvalResult lie = ok(0.5);
  held.journal.add_dispatches("liar:7", {{1, std::vector<double>{1, 2}}});
  held.journal.add_results("liar:7", {{1, true, &lie}});
  JournalWithdrawal w;
  w.worker = "liar:7";
  w.connection = "00";
  w.reason = "lied";
  w.t = 1;
  w.job_ids = {1};
  held.journal.append(Journal::withdrawal_line(kRun, w));
  held.journal.sync();
  const std::string text = read_file(held.path);
  EXPECT_LT(text.find(R"("type":"result")"), text.find(R"("type":"withdrawal")")) << text;
}

}  // namespace
}  // namespace gripfarm::test
