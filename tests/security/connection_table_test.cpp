// The bookkeeping behind the limits before authentication (docs/security.md): connections per
// address and in all, counted by descriptor; and the per-source log limiter with its summaries.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "coordinator/broker/connection_table.hpp"
#include "coordinator/broker/fd_budget.hpp"
#include "coordinator/broker/log_limiter.hpp"

namespace gripfarm::test {
namespace {

using Verdict = ConnectionTable::Verdict;

TEST(ConnectionTable, TheConnectionPastThePerAddressLimitIsRefusedAndOneClosingMakesRoom) {
  ConnectionTable t({3, 0});
  EXPECT_EQ(t.accepted(10, "10.0.0.7"), Verdict::admitted);
  EXPECT_EQ(t.accepted(11, "10.0.0.7"), Verdict::admitted);
  EXPECT_EQ(t.accepted(12, "10.0.0.7"), Verdict::admitted);  // the limit itself: admitted
  EXPECT_EQ(t.accepted(13, "10.0.0.7"), Verdict::too_many_from_address);
  EXPECT_EQ(t.accepted(14, "10.0.0.8"), Verdict::admitted);  // another address is not affected
  t.closed(13);  // the refused one holds its descriptor until libzmq closes it
  t.closed(10);
  EXPECT_EQ(t.from("10.0.0.7"), 2u);
  EXPECT_EQ(t.accepted(15, "10.0.0.7"), Verdict::admitted);
  EXPECT_EQ(t.open(), 4u);
}

TEST(ConnectionTable, TheConnectionPastTheTotalIsRefusedWhateverItsAddress) {
  ConnectionTable t({0, 2});
  EXPECT_EQ(t.accepted(5, "a"), Verdict::admitted);
  EXPECT_EQ(t.accepted(6, "b"), Verdict::admitted);
  EXPECT_EQ(t.accepted(7, "c"), Verdict::too_many_in_all);
  t.closed(7);
  t.closed(5);
  EXPECT_EQ(t.accepted(8, "c"), Verdict::admitted);
}

TEST(ConnectionTable, NonIpPeersAreNotLimitedPerAddressAndAReusedDescriptorIsCountedOnce) {
  ConnectionTable t({1, 0});
  EXPECT_EQ(t.accepted(3, ""), Verdict::admitted);
  EXPECT_EQ(t.accepted(4, ""), Verdict::admitted);
  EXPECT_EQ(t.accepted(9, "10.0.0.7"), Verdict::admitted);
  // Descriptor 9 reused before its close was reported: the old entry goes, not the limit.
  EXPECT_EQ(t.accepted(9, "10.0.0.7"), Verdict::admitted);
  EXPECT_EQ(t.from("10.0.0.7"), 1u);
  t.closed(42);  // unknown: ignored
  EXPECT_EQ(t.open(), 3u);
}

TEST(FdBudget, ConnectionsAreTheLimitLessWhatIsOpenAndTheReserve) {
  EXPECT_EQ((FdBudget{1024, 20, 256}).connections(), 748u);
  EXPECT_EQ((FdBudget{100, 20, 256}).connections(), 1u);  // never 0 or negative
  const FdBudget raised = raise_fd_limit();
  EXPECT_GE(raised.reserve, std::max<std::size_t>(kFdReserve, raised.limit / 8));
  EXPECT_GT(raised.in_use, 2u);  // stdin, stdout, stderr at least
}

struct Lines {
  std::vector<std::string> all;
  LogLimiter::Logger logger() {
    return [this](const std::string& line) { all.push_back(line); };
  }
};

TEST(LogLimiter, OneLinePerSourcePerPeriodAndASummaryOfTheRest) {
  Lines lines;
  LogLimiter limit("hellos", lines.logger(), std::chrono::seconds(10));
  const auto t0 = LogLimiter::Clock::time_point{} + std::chrono::hours(1);
  EXPECT_TRUE(limit.line("10.0.0.7", "refused hello 1", t0));
  for (int i = 2; i <= 299; ++i)
    EXPECT_FALSE(limit.line("10.0.0.7", "refused hello", t0 + std::chrono::milliseconds(i)));
  EXPECT_TRUE(limit.line("10.0.0.8", "another source", t0));
  limit.flush(t0 + std::chrono::milliseconds(9999));  // the period has not ended
  EXPECT_EQ(lines.all.size(), 2u);
  limit.flush(t0 + std::chrono::seconds(10));
  ASSERT_EQ(lines.all.size(), 3u);
  EXPECT_EQ(lines.all[2], "refused 298 more hellos from 10.0.0.7 in the last 10 s");
  // A new period: the next line is written again.
  EXPECT_TRUE(limit.line("10.0.0.7", "again", t0 + std::chrono::seconds(11)));
}

TEST(LogLimiter, ABurstOfLinesPerSourceIsWrittenBeforeTheRestAreSummarised) {
  Lines lines;
  LogLimiter limit("hellos", lines.logger(), std::chrono::seconds(10), 4096, 3);
  const auto t0 = LogLimiter::Clock::time_point{} + std::chrono::hours(1);
  for (int i = 1; i <= 3; ++i) EXPECT_TRUE(limit.line("10.0.0.7", "line", t0)) << i;
  EXPECT_FALSE(limit.line("10.0.0.7", "the fourth", t0));
  EXPECT_FALSE(limit.line("10.0.0.7", "the fifth", t0));
  EXPECT_TRUE(limit.line("10.0.0.8", "another source has its own burst", t0));
  limit.flush(t0 + std::chrono::seconds(10));
  ASSERT_EQ(lines.all.size(), 5u);
  EXPECT_EQ(lines.all[4], "refused 2 more hellos from 10.0.0.7 in the last 10 s");
}

TEST(LogLimiter, BeyondItsSourcesAllNewOnesShareOneWindow) {
  Lines lines;
  LogLimiter limit("connections", lines.logger(), std::chrono::seconds(10), 2);
  const auto t0 = LogLimiter::Clock::time_point{} + std::chrono::hours(1);
  EXPECT_TRUE(limit.line("a", "a", t0));
  EXPECT_TRUE(limit.line("b", "b", t0));
  EXPECT_TRUE(limit.line("c", "first of the others", t0));
  for (int i = 0; i < 1000; ++i) EXPECT_FALSE(limit.line("key" + std::to_string(i), "x", t0));
  limit.flush(t0 + std::chrono::seconds(10));
  ASSERT_EQ(lines.all.size(), 4u);
  EXPECT_EQ(lines.all[3], "refused 1000 more connections from other sources in the last 10 s");
}

}  // namespace
}  // namespace gripfarm::test
