// The broker's dispatch rules (coordinator/broker/dispatcher.hpp) without a socket and with a
// clock the test sets: who gets which jobs in which message, their deadlines, the per-worker
// limit, and what a passed deadline does. Expected values follow the rules in docs/farm.md.

#include "coordinator/broker/dispatcher.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace gripfarm {
namespace {

using std::chrono::seconds;

const Clock::time_point kT0 = Clock::time_point{} + std::chrono::hours(1);

struct Message {
  std::string worker;
  std::vector<std::uint64_t> jobs;
  bool operator==(const Message&) const = default;
};

void PrintTo(const Message& m, std::ostream* os) {
  *os << m.worker << ":[";
  for (std::uint64_t id : m.jobs) *os << ' ' << id;
  *os << " ]";
}

class DispatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string dir = ::testing::TempDir() + "/dispatcher_test";
    std::filesystem::create_directories(dir);
    pool.open_log(dir + "/" + ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                  ".jsonl");
    policy.batch_size = 1;
    policy.timeout_s = 10;
    policy.deadline_slack_s = 5;
    policy.max_message_bytes = 1 << 20;
    policy.max_requeues = 1;
    policy.drop_after_deadlines = 2;
  }

  WorkerState& join(const std::string& identity, int slots) {
    HelloMsg hello;
    hello.host = identity;
    hello.pid = 1;
    hello.slots = slots;
    return pool.join(identity, hello, kProtocolVersion, member_of(hello, kProtocolVersion, "", ""), kT0);
  }

  void add_jobs(int n) {
    for (int i = 0; i < n; ++i) {
      std::vector<double> genes{static_cast<double>(jobs.next_id())};
      jobs.create(gene_key(genes), genes, "[1]", 0, jobs.next_id());
    }
  }

  /// Dispatches, recording each message; `refuse` names a worker whose send fails (it is then
  /// removed and what it held re-queued, as the coordinator does).
  std::vector<Message> dispatch(Dispatcher& d, Clock::time_point now, const std::string& refuse = "") {
    std::vector<Message> sent;
    d.dispatch(pool, jobs, now, [&](WorkerState& w, const std::vector<JobState*>& js) {
      if (w.identity == refuse) {
        const std::string identity = w.identity;
        for (std::uint64_t id : pool.leave(identity, "dead", "")) {
          jobs.at(id).lease.holder.clear();
          jobs.enqueue(jobs.at(id), /*front=*/true);
        }
        return false;
      }
      Message m{w.identity, {}};
      for (const JobState* j : js) m.jobs.push_back(j->id);
      sent.push_back(m);
      return true;
    });
    return sent;
  }

  WorkerPool pool;
  JobTable jobs;
  DispatchPolicy policy;
};

TEST_F(DispatcherTest, TwoWorkersShareTheQueueEvenlyLeastRecentlyServedFirst) {
  join("a", 2);
  join("b", 2);  // joined last: served first
  add_jobs(4);
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {1, 2}}, {"a", {3, 4}}}));
  EXPECT_TRUE(jobs.queue_empty());
  EXPECT_EQ(jobs.at(1).lease.holder, "b");
  EXPECT_EQ(jobs.at(1).dispatches, 1);
  EXPECT_EQ(pool.at("a").in_flight.size(), 2u);
}

TEST_F(DispatcherTest, AFullWorkerGetsNoMoreThanItsSlots) {
  join("a", 1);
  add_jobs(3);
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1}}}));
  EXPECT_EQ(jobs.queue_size(), 2u);
  EXPECT_TRUE(dispatch(d, kT0).empty());  // still full
}

TEST_F(DispatcherTest, EachDeadlineCountsTheJobsQueuedAheadOfItPerSlot) {
  policy.batch_size = 2;  // limit: 2 slots x 2 = 4
  join("a", 2);
  add_jobs(3);
  Dispatcher d(policy);
  ASSERT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1, 2, 3}}}));
  // timeout 10 s x (jobs ahead per slot + 1) + slack 5 s: 0, 0 and 1 job ahead per slot.
  EXPECT_EQ(jobs.at(1).lease.deadline, kT0 + seconds(15));
  EXPECT_EQ(jobs.at(2).lease.deadline, kT0 + seconds(15));
  EXPECT_EQ(jobs.at(3).lease.deadline, kT0 + seconds(25));
}

TEST_F(DispatcherTest, QuickEvaluationsBatchAndKeepTwoMessagesInFlightPerSlot) {
  Dispatcher d(policy);
  WorkerState& w = join("a", 3);
  EXPECT_EQ(d.limit_of(w), 3u);  // no evaluation seen: one job per slot
  d.observe_evaluation(0.0199);  // under 20 ms: 2 ms / 19.9 ms rounds down to one job a message
  EXPECT_TRUE(d.quick_evaluations());
  EXPECT_EQ(d.auto_batch(), 1);
  EXPECT_EQ(d.limit_of(w), 6u);
  Dispatcher slow(policy);
  slow.observe_evaluation(0.02);  // exactly 20 ms: not quick
  EXPECT_FALSE(slow.quick_evaluations());
  EXPECT_EQ(slow.limit_of(w), 3u);
  Dispatcher quick(policy);
  quick.observe_evaluation(0.00049);  // 2 ms / 0.49 ms: 4 jobs a message, two messages a slot
  EXPECT_EQ(quick.auto_batch(), 4);
  EXPECT_EQ(quick.limit_of(w), 24u);
  quick.observe_evaluation(0.0015);  // running mean 0.9 x 0.49 + 0.1 x 1.5 = 0.591 ms: 3
  EXPECT_EQ(quick.auto_batch(), 3);
}

TEST_F(DispatcherTest, AWorkerWhoseSendFailsLeavesItsJobsToTheNext) {
  join("a", 2);
  join("b", 2);  // served first, but its connection is gone
  add_jobs(2);
  Dispatcher d(policy);
  // Fair shares count the slots of the workers there when dispatch began (4): b's planned job
  // goes back to the queue, and a gets ceil(2 jobs x 2 slots / 4 slots) = 1 job a message.
  EXPECT_EQ(dispatch(d, kT0, "b"), (std::vector<Message>{{"a", {1}}, {"a", {2}}}));
  EXPECT_FALSE(pool.contains("b"));
}

TEST_F(DispatcherTest, AJobGoesElsewhereAfterCrashingOnAWorkerUnlessNoOneElseCanTakeIt) {
  join("a", 1);
  join("b", 1);  // served first
  add_jobs(2);
  jobs.at(1).lease.excluded.insert("b");
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {2}}, {"a", {1}}}));
}

TEST_F(DispatcherTest, AJobThatCrashedOnTheOnlyWorkerGoesBackToIt) {
  join("b", 1);
  add_jobs(1);
  jobs.at(1).lease.excluded.insert("b");
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {1}}}));
}

TEST_F(DispatcherTest, AMessageHoldsOnlyTheJobsThatFitTheSizeLimit) {
  policy.batch_size = 4;
  join("a", 1);
  add_jobs(3);
  // Room for exactly two entries of "[1]".
  policy.max_message_bytes = 2 * job_entry_bytes("[1]");
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1, 2}}, {"a", {3}}}));
  policy.max_message_bytes = 2 * job_entry_bytes("[1]") - 1;  // one byte short: one a message
  Dispatcher tight(policy);
  for (std::uint64_t id : {1, 2, 3}) {
    pool.release(jobs.at(id));
    jobs.enqueue(jobs.at(id), /*front=*/false);
  }
  EXPECT_EQ(dispatch(tight, kT0),
            (std::vector<Message>{{"a", {1}}, {"a", {2}}, {"a", {3}}}));
}

TEST_F(DispatcherTest, APassedDeadlineRequeuesTheJobThenScoresItLost) {
  join("a", 1);
  add_jobs(1);
  Dispatcher d(policy);
  ASSERT_EQ(dispatch(d, kT0).size(), 1u);
  const Clock::time_point deadline = jobs.at(1).lease.deadline;
  EXPECT_TRUE(d.expire(pool, jobs, deadline).jobs.empty());  // due at, not before, the deadline
  const auto first = d.expire(pool, jobs, deadline + std::chrono::nanoseconds(1));
  ASSERT_EQ(first.jobs.size(), 1u);
  EXPECT_EQ(first.jobs[0].job_id, 1u);
  EXPECT_EQ(first.jobs[0].worker, "a:1");
  EXPECT_FALSE(first.jobs[0].lost);  // 1 re-queue of max_requeues 1
  EXPECT_TRUE(first.to_drop.empty());  // 1 of drop_after_deadlines 2
  EXPECT_TRUE(jobs.at(1).lease.excluded.contains("a"));
  EXPECT_TRUE(jobs.at(1).lease.holder.empty());
  EXPECT_TRUE(pool.at("a").in_flight.empty());

  // Only a can take it: given to a again, late again, then lost and a dropped.
  ASSERT_EQ(dispatch(d, kT0 + seconds(100)), (std::vector<Message>{{"a", {1}}}));
  const auto second = d.expire(pool, jobs, kT0 + seconds(200));
  ASSERT_EQ(second.jobs.size(), 1u);
  EXPECT_TRUE(second.jobs[0].lost);
  EXPECT_EQ(second.to_drop, (std::vector<std::string>{"a"}));
  EXPECT_TRUE(jobs.queue_empty());  // a lost job is not re-queued
}

TEST_F(DispatcherTest, ADisabledOrLastResortWorkerIsSkipped) {
  join("a", 1);
  WorkerState& b = join("b", 1);
  pool.disable(b);
  add_jobs(2);
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1}}}));
  EXPECT_EQ(d.total_capacity(pool), 1u);  // a disabled worker adds none
  pool.release(jobs.at(1));  // a's room again; b stays out, even after a job of it is released
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {2}}}));
}

TEST_F(DispatcherTest, ALastResortWorkerGetsJobsOnlyOnceNoRegularWorkerIsLeft) {
  pool.mark_dropped("c:1");  // c let its deadlines pass before
  join("a", 1);
  join("c", 1);  // joined last, but a last resort: not served while a is there
  add_jobs(3);
  Dispatcher d(policy);
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1}}}));
  EXPECT_EQ(d.total_capacity(pool), 2u);  // it still counts as capacity
  for (std::uint64_t id : pool.leave("a", "dead", "")) {
    jobs.at(id).lease.holder.clear();
    jobs.enqueue(jobs.at(id), /*front=*/true);
  }
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"c", {1}}}));
}

TEST_F(DispatcherTest, AWorkerIsServedAgainInTheOrderItsRoomCameBack) {
  join("a", 1);
  join("b", 1);
  join("c", 1);  // served first: c, b, a
  add_jobs(5);
  Dispatcher d(policy);
  ASSERT_EQ(dispatch(d, kT0), (std::vector<Message>{{"c", {1}}, {"b", {2}}, {"a", {3}}}));
  // Everyone is full: nobody is left in the ready queue, so a dispatch visits no worker.
  EXPECT_EQ(pool.next_ready(false), nullptr);
  pool.release(jobs.at(3));  // a answered first, then c
  pool.release(jobs.at(1));
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {4}}, {"c", {5}}}));
}

TEST_F(DispatcherTest, AWorkerServedWithRoomLeftGoesToTheBackOfTheQueue) {
  join("a", 3);
  join("b", 1);  // served first
  add_jobs(20);
  Dispatcher d(policy);
  d.observe_evaluation(0.001);  // quick: auto batch 2; messages of 2 x slots, rooms b 4, a 12
  // 4 slots, 20 outstanding: fair shares b 5, a 15, less what each holds. Each is served one
  // message at a time and goes to the back while it has room; full, it leaves the queue.
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {1, 2}},
                                                    {"a", {3, 4, 5, 6, 7, 8}},
                                                    {"b", {9, 10}},
                                                    {"a", {11, 12, 13, 14, 15, 16}}}));
  EXPECT_EQ(jobs.queue_size(), 4u);
  pool.release(jobs.at(1));  // b has room for one again
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {17}}}));
}

TEST_F(DispatcherTest, QuickEvaluationsGoOneAutoBatchPerSlotInOneMessage) {
  join("a", 3);
  add_jobs(30);
  Dispatcher d(policy);
  d.observe_evaluation(0.00049);  // auto batch 4: 12 jobs a message, room 3 x 4 x 2 = 24
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}},
                                                    {"a", {13, 14, 15, 16, 17, 18, 19, 20, 21,
                                                           22, 23, 24}}}));
}

TEST_F(DispatcherTest, AWorkerThatCanTakeNoQueuedJobStaysReadyForLaterOnes) {
  join("a", 1);
  join("b", 2);  // served first
  add_jobs(1);
  jobs.at(1).lease.excluded.insert("b");
  Dispatcher d(policy);
  ASSERT_EQ(dispatch(d, kT0), (std::vector<Message>{{"a", {1}}}));
  add_jobs(1);  // a is full: only b can take it, and b is still in the ready queue
  EXPECT_EQ(dispatch(d, kT0), (std::vector<Message>{{"b", {2}}}));
}

TEST_F(DispatcherTest, TheCapacitySumsFollowJoinsLeasesReleasesAndLeaves) {
  join("a", 2);
  join("b", 3);
  add_jobs(4);
  Dispatcher d(policy);
  dispatch(d, kT0);
  EXPECT_EQ(pool.usable(false).workers, 2u);
  EXPECT_EQ(pool.usable(false).slots, 5u);
  EXPECT_EQ(pool.usable(false).in_flight, 4u);
  EXPECT_EQ(d.total_capacity(pool), 5u);
  pool.release(jobs.at(1));
  EXPECT_EQ(pool.usable(false).in_flight, 3u);
  const std::size_t held_by_b = pool.at("b").in_flight.size();
  pool.leave("b", "dead", "");
  EXPECT_EQ(pool.usable(false).workers, 1u);
  EXPECT_EQ(pool.usable(false).slots, 2u);
  EXPECT_EQ(pool.usable(false).in_flight, 3u - held_by_b);
  EXPECT_EQ(d.total_capacity(pool), 2u);
}

}  // namespace
}  // namespace gripfarm
