// The worker's evaluation slots with real evaluation children (worker/service/evaluation_slots):
// a child on its last task is handed the next queued one at once, so that it starts it the
// moment it answers instead of after a round trip through the worker's loop.

#include <poll.h>

#include <chrono>
#include <vector>

#include <gtest/gtest.h>

#include "common/scenario.hpp"
#include "tests/membership/membership_support.hpp"
#include "worker/service/evaluation_slots.hpp"

namespace gripfarm::test {
namespace {

using namespace std::chrono_literals;

TEST(EvaluationSlots, AChildOnItsLastTaskHoldsTheNextQueuedOneAndAnswersItWithoutAnotherFeed) {
  const nlohmann::json doc = slow_scenario(4, 10, 0.2);
  const std::string hash = scenario_hash(parse_scenario(doc));
  std::vector<Message> sent_at_once;
  EvaluationSlots slots(1, [&](const Message& m) { sent_at_once.push_back(m); });
  slots.accept(JobsMsg{"run", hash, doc, {JobSpec{1, {0.1, 0.2, 0.3, 0.4}}}});
  slots.feed();  // the idle child takes job 1
  slots.accept(JobsMsg{"run", hash, std::nullopt, {JobSpec{2, {0.5, 0.6, 0.7, 0.8}}}});
  slots.feed();  // the child is busy with job 1, its last task: job 2 goes into its pipe

  // No feed() from here: job 2 is answered only if the child already holds it.
  std::vector<std::uint64_t> answered;
  for (const auto until = std::chrono::steady_clock::now() + 30s;
       answered.size() < 2 && std::chrono::steady_clock::now() < until;) {
    pollfd p{slots.output_fd(0), POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) slots.collect(0);
    for (const JobResult& r : slots.take_answers().results) answered.push_back(r.job_id);
  }
  EXPECT_EQ(answered, (std::vector<std::uint64_t>{1, 2}));
  EXPECT_TRUE(sent_at_once.empty()) << "no job was rejected";
}

}  // namespace
}  // namespace gripfarm::test
