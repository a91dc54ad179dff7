// A worker the coordinator cannot use is told so (`refused`) instead of being dropped in silence:
// a different physics id (the test-only --test-physics), a malformed hello such as a protocol-1
// hello with an extra field, or a protocol 1 or 2 hello (no build id: its physics is unchecked)
// unless --allow-old-protocol. Each refusal reaches the worker as a message and workers.jsonl;
// the coordinator keeps running (docs/protocol.md).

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
  explicit Coordinator(const nlohmann::json& scenario, std::vector<std::string> extra = {}) {
    write_file(dir.path("s.json"), scenario.dump());
    std::vector<std::string> args{
        "coordinator", "--scenario",    dir.path("s.json"), "--bind", "tcp://127.0.0.1:*",
        "--run-dir",   dir.path("run"), "--heartbeat-ms",   "100",    "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    process = std::make_unique<FarmProcess>(args);
    endpoint = wait_for_endpoint(*process);
  }
  /// workers.jsonl's `refused` lines.
  std::vector<nlohmann::json> refusals() const {
    std::vector<nlohmann::json> out;
    for (auto& e : read_jsonl(dir.path("run/workers.jsonl")))
      if (e["event"] == "refused") out.push_back(e);
    return out;
  }
};

/// The reason of the `refused` message `answer` holds ("" when it is something else).
std::string refusal_reason(const std::optional<Message>& answer) {
  if (!answer || !std::holds_alternative<RefusedMsg>(*answer)) return "";
  return std::get<RefusedMsg>(*answer).reason;
}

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

  const auto refused = c.refusals();
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_NE(refused[0]["reason"].get<std::string>().find("hello.color: unknown field"),
            std::string::npos);
  c.process->signal(SIGTERM);
  EXPECT_EQ(c.process->wait_exit(20s), std::optional<int>(128 + SIGTERM));
}

TEST(Refusal, Protocol1And2HellosAreRefusedNamingTheReasonWithoutAllowOldProtocol) {
  Coordinator c(slow_scenario(6, 100000, 0.01));
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  for (int version : {1, 2}) {
    FakeWorker old(c.endpoint);
    old.send_raw(R"({"type":"hello","protocol":)" + std::to_string(version) +
                 R"(,"host":"old","pid":)" + std::to_string(version) + R"(,"slots":1})");
    const std::string reason = refusal_reason(old.receive(10s));
    EXPECT_NE(reason.find("protocol " + std::to_string(version) +
                          " hello: a worker of protocol 1 or 2 sends no build id"),
              std::string::npos)
        << reason;
    EXPECT_NE(reason.find("--allow-old-protocol"), std::string::npos) << reason;
  }
  // A protocol-3 hello on the same coordinator is welcomed: only the old versions are refused.
  FakeWorker current(c.endpoint);
  current.send(HelloMsg{"new", 3, 1});
  const auto welcome = current.receive(10s);
  EXPECT_TRUE(welcome && std::holds_alternative<WelcomeMsg>(*welcome));
  EXPECT_TRUE(c.process->wait_for_line("refused old:2 .*protocol 2 hello", 5s))
      << c.process->all_output();
  const auto refused = c.refusals();
  ASSERT_EQ(refused.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(refused[i]["pid"], static_cast<int>(i) + 1);
    EXPECT_EQ(refused[i]["protocol"], static_cast<int>(i) + 1);
    EXPECT_NE(refused[i]["reason"].get<std::string>().find("sends no build id"), std::string::npos);
  }
  c.process->signal(SIGTERM);
  EXPECT_EQ(c.process->wait_exit(20s), std::optional<int>(128 + SIGTERM));
}

TEST(Refusal, WithAllowOldProtocolProtocol1And2WorkersAreServedInTheirVersion) {
  Coordinator c(slow_scenario(6, 100000, 0.01), {"--allow-old-protocol"});
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  for (int version : {1, 2}) {
    FakeWorker old(c.endpoint);
    old.send_raw(R"({"type":"hello","protocol":)" + std::to_string(version) +
                 R"(,"host":"old","pid":)" + std::to_string(version + 7) + R"(,"slots":1})");
    const auto welcome = old.receive(10s);
    ASSERT_TRUE(welcome && std::holds_alternative<WelcomeMsg>(*welcome));
    EXPECT_EQ(std::get<WelcomeMsg>(*welcome).incarnation, 0u)
        << "versions 1 and 2 have no incarnation field";
    EXPECT_TRUE(c.process->wait_for_line("old:" + std::to_string(version + 7) +
                                             " joined .*protocol " + std::to_string(version) +
                                             " .*no build id",
                                         5s))
        << c.process->all_output();
  }
  EXPECT_TRUE(c.refusals().empty());
  c.process->signal(SIGTERM);
  EXPECT_EQ(c.process->wait_exit(20s), std::optional<int>(128 + SIGTERM));
}

}  // namespace
}  // namespace gripfarm::test
