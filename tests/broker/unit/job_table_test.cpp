// The run's job table (coordinator/run/job_table.hpp) without a socket: the queue's order, who
// waits for an answer, and how long a finished job is remembered.

#include "coordinator/run/job_table.hpp"

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

JobState& add(JobTable& t, double gene, std::uint64_t waiter) {
  std::vector<double> genes{gene};
  return t.create(gene_key(genes), genes, "[1]", 0, waiter);
}

std::vector<std::uint64_t> drain(JobTable& t) {
  std::vector<std::uint64_t> ids;
  while (JobState* j = t.take()) ids.push_back(j->id);
  return ids;
}

TEST(JobTable, NewJobsQueueInOrderAndATakenJobPutBackComesFirst) {
  JobTable t;
  add(t, 1, 100);
  add(t, 2, 101);
  add(t, 3, 102);
  JobState* first = t.take();
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->id, 1u);
  EXPECT_FALSE(first->queued);
  t.put_back(*first);
  EXPECT_EQ(drain(t), (std::vector<std::uint64_t>{1, 2, 3}));
  EXPECT_TRUE(t.queue_empty());
}

TEST(JobTable, EnqueueAtTheFrontAndNeverTwice) {
  JobTable t;
  add(t, 1, 100);
  JobState& second = add(t, 2, 101);
  ASSERT_EQ(t.take()->id, 1u);
  ASSERT_EQ(t.take()->id, 2u);
  t.enqueue(second, /*front=*/false);
  t.enqueue(second, /*front=*/true);  // already queued: nothing changes
  EXPECT_EQ(t.queue_size(), 1u);
  JobState& first = t.at(1);
  t.enqueue(first, /*front=*/true);
  EXPECT_EQ(drain(t), (std::vector<std::uint64_t>{1, 2}));
}

TEST(JobTable, ALeasedOrFinishedJobIsNotTakenNorQueued) {
  JobTable t;
  JobState& leased = add(t, 1, 100);
  JobState& finished = add(t, 2, 101);
  add(t, 3, 102);
  leased.lease.holder = "worker-a";
  t.finish(finished);
  EXPECT_EQ(drain(t), (std::vector<std::uint64_t>{3}));
  t.enqueue(leased, /*front=*/true);
  t.enqueue(finished, /*front=*/true);
  EXPECT_TRUE(t.queue_empty());
}

TEST(JobTable, EveryWaiterIsAnsweredOnceAndTheKeyIsFreedByFinish) {
  JobTable t;
  JobState& job = add(t, 7, 100);
  const GeneKey key = job.key;
  ASSERT_EQ(t.active(key), std::optional<std::uint64_t>(job.id));
  t.add_waiter(job.id, 200);
  t.add_waiter(job.id, 300);
  EXPECT_EQ(t.active_count(), 1u);
  EXPECT_EQ(t.finish(job), (std::vector<std::uint64_t>{100, 200, 300}));
  EXPECT_TRUE(job.done);
  EXPECT_EQ(t.active(key), std::nullopt);
  EXPECT_EQ(t.active_count(), 0u);
  EXPECT_TRUE(t.finish(job).empty());  // a second finish tells no one again
}

TEST(JobTable, AFinishedJobIsKeptUntilTheLoopTurnsThenRememberedAsFinished) {
  JobTable t;
  JobState& job = add(t, 1, 100);
  t.finish(job);
  ASSERT_NE(t.find(1), nullptr);  // references stay valid for the rest of the turn
  EXPECT_FALSE(t.recently_finished(1));
  t.forget_finished();
  EXPECT_EQ(t.find(1), nullptr);
  EXPECT_TRUE(t.recently_finished(1));
  EXPECT_FALSE(t.recently_finished(2));
}

TEST(JobTable, OnlyTheLastRememberedFinishedIdsAreKnown) {
  JobTable t;
  const std::size_t n = JobTable::kRememberedFinished;
  for (std::size_t i = 0; i < n; ++i) t.finish(add(t, static_cast<double>(i), i));
  t.forget_finished();
  EXPECT_TRUE(t.recently_finished(1));  // exactly kRememberedFinished: all still known
  EXPECT_TRUE(t.recently_finished(n));
  t.finish(add(t, -1.0, 0));  // one more: the oldest is forgotten, the second oldest is not
  t.forget_finished();
  EXPECT_FALSE(t.recently_finished(1));
  EXPECT_TRUE(t.recently_finished(2));
  EXPECT_TRUE(t.recently_finished(n + 1));
}

TEST(JobTable, JobIdsIncreaseFromTheNextIdARestoreSets) {
  JobTable t;
  t.set_next_id(42);
  EXPECT_EQ(add(t, 1, 0).id, 42u);
  EXPECT_EQ(add(t, 2, 0).id, 43u);
  EXPECT_EQ(t.next_id(), 44u);
}

TEST(JobTable, ReplayedCrashAttemptsCountAsDispatches) {
  JobTable t;
  std::vector<double> genes{5};
  JobState& job = t.create(gene_key(genes), genes, "[5]", 1, 0);
  EXPECT_EQ(job.crash_attempts, 1);
  EXPECT_EQ(job.dispatches, 1);
}

}  // namespace
}  // namespace gripfarm
