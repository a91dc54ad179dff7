// Simulations may run in several threads of one process at once, each with its own ODE world,
// and give the results they give alone.

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/worker/bundled_designs.hpp"

namespace gripfarm {
namespace {

TEST(Threads, TwoThreadsSimulatingAtOnceGetTheResultsOfOneThread) {
  const std::vector<std::string> names{"cylinder", "box", "polygon", "prism15"};
  std::vector<std::string> alone;
  for (const std::string& name : names) {
    EvalResult r = test::simulate_example(name);
    r.wall_time_s = 0;
    r.phase_wall = PhaseTimes{};
    alone.push_back(to_json(r).dump());
  }
  std::vector<std::string> together(names.size() * 2);
  auto work = [&](std::size_t offset) {
    for (std::size_t repeat = 0; repeat < 2; ++repeat) {
      for (std::size_t i = 0; i < names.size(); ++i) {
        EvalResult r = test::simulate_example(names[(i + offset) % names.size()]);
        r.wall_time_s = 0;
        r.phase_wall = PhaseTimes{};
        if (repeat == 1)
          together[offset * names.size() + (i + offset) % names.size()] = to_json(r).dump();
      }
    }
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(together[i], alone[i]) << names[i] << ", thread 1";
    EXPECT_EQ(together[names.size() + i], alone[i]) << names[i] << ", thread 2";
  }
}

}  // namespace
}  // namespace gripfarm
