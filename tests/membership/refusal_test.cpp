// A worker the coordinator cannot use is told so (`refused`) instead of being dropped in silence:
// a different physics id (the test-only --test-physics), or a malformed hello such as a
// protocol-1 hello with an extra field. The coordinator keeps running (docs/protocol.md).

#include <gtest/gtest.h>

#include "../farm/fake_worker.hpp"
#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

constexpr int kRefusedExit = 5;  // docs/protocol.md, "Refusals"

struct Coordinator {
  TempDir dir;
  std::unique_ptr<FarmProcess> process;
  std::string endpoint;
  explicit Coordinator(const nlohmann::json& scenario) {
    write_file(dir.path("s.json"), scenario.dump());
    process = std::make_unique<FarmProcess>(std::vector<std::string>{
        "coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*", "--run-dir",
        dir.path("run"), "--heartbeat-ms", "100", "--quiet"});
    endpoint = wait_for_endpoint(*process);
  }
};

TEST(Refusal, AWorkerOfAnotherPhysicsIsRefusedExitsWithItsCodeAndTheRunGoesOn) {
  Coordinator c(slow_scenario(6, 10, 0.01));
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  FarmProcess other({"worker", "--connect", c.endpoint, "--test-physics", "0123456789abcdef"});
  ASSERT_EQ(other.wait_exit(20s), std::optional<int>(kRefusedExit)) << other.all_output();
  EXPECT_TRUE(
      other.wait_for_line("refused by the coordinator: build mismatch: the worker's "
                          "physics id 0123456789abcdef .*differs",
                          1s))
      << other.all_output();
  EXPECT_TRUE(c.process->wait_for_line("refused .*build mismatch", 5s)) << c.process->all_output();

  // The coordinator is still there: a worker of this build joins and finishes the run.
  FarmProcess same({"worker", "--connect", c.endpoint, "--exit-when-finished"});
  ASSERT_EQ(c.process->wait_exit(60s), std::optional<int>(0)) << c.process->all_output();
  EXPECT_EQ(same.wait_exit(20s), std::optional<int>(0)) << same.all_output();
  const auto events = read_jsonl(c.dir.path("run/workers.jsonl"));
  std::size_t refused = 0, joined = 0;
  for (const auto& e : events) {
    if (e["event"] == "refused") {
      ++refused;
      EXPECT_EQ(e["pid"], other.pid());
      EXPECT_EQ(e["build"]["physics"], "0123456789abcdef");
      EXPECT_NE(e["reason"].get<std::string>().find("build mismatch"), std::string::npos);
    }
    if (e["event"] == "join") {
      ++joined;
      EXPECT_EQ(e["pid"], same.pid());
      EXPECT_EQ(e["build"]["physics"], physics_of_this_build());
    }
  }
  EXPECT_EQ(refused, 1u);
  EXPECT_EQ(joined, 1u);
}

TEST(Refusal, AProtocol1HelloWithAnExtraFieldIsAnsweredWithARefusalNamingTheField) {
  Coordinator c(slow_scenario(6, 100000, 0.01));
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  FakeWorker extra(c.endpoint);
  extra.send_raw(R"({"type":"hello","protocol":1,"host":"old","pid":7,"slots":1,"color":"red"})");
  const auto answer = extra.receive(10s);
  ASSERT_TRUE(answer && std::holds_alternative<RefusedMsg>(*answer));
  EXPECT_NE(std::get<RefusedMsg>(*answer).reason.find("hello.color: unknown field"),
            std::string::npos)
      << std::get<RefusedMsg>(*answer).reason;
  EXPECT_TRUE(c.process->wait_for_line("refused unknown peer .*hello.color: unknown field", 5s))
      << c.process->all_output();

  // The same hello without the extra field is a protocol-1 worker as before: welcomed.
  FakeWorker old(c.endpoint);
  old.send_raw(R"({"type":"hello","protocol":1,"host":"old","pid":8,"slots":1})");
  const auto welcome = old.receive(10s);
  ASSERT_TRUE(welcome && std::holds_alternative<WelcomeMsg>(*welcome));
  EXPECT_TRUE(c.process->wait_for_line("old:8 joined .*protocol 1 .*no build id", 5s))
      << c.process->all_output();
  c.process->signal(SIGTERM);
  EXPECT_EQ(c.process->wait_exit(20s), std::optional<int>(128 + SIGTERM));
}

}  // namespace
}  // namespace gripfarm::test
