// Protocol 3's hello (build id, protocol range), its new messages and the incarnation a welcome
// names and results echo: what is accepted, what is refused and with which field named
// (docs/protocol.md).

#include <regex>

#include <gtest/gtest.h>

#include "common/build_info.hpp"
#include "common/protocol.hpp"

namespace gripfarm {
namespace {

std::string decode_error(const std::string& payload) {
  try {
    decode(payload);
  } catch (const ProtocolError& e) {
    return e.what();
  }
  return "";
}

const std::string kBuild =
    R"("build":{"version":"0.1.0","commit":"abc","build_type":"Release","physics":"0123456789abcdef"})";

TEST(BuildInfo, NamesACommitOrUnknownAndASixteenDigitPhysicsId) {
  const BuildInfo& b = build_info();
  EXPECT_TRUE(std::regex_match(b.commit, std::regex("[0-9a-f]{40}(-dirty)?|unknown"))) << b.commit;
  EXPECT_TRUE(std::regex_match(b.physics, std::regex("[0-9a-f]{16}"))) << b.physics;
  EXPECT_FALSE(b.version.empty());
  EXPECT_NE(build_info_text().find("commit " + b.commit), std::string::npos);
}

TEST(HelloV3, CarriesThisBuildAndTheRangeAndRoundTrips) {
  const HelloMsg hello{"node7", 4242, 3};
  ASSERT_TRUE(hello.build);
  EXPECT_EQ(*hello.build, build_info());
  const std::string text = encode(hello);
  EXPECT_NE(text.find(R"("physics":")" + build_info().physics + "\""), std::string::npos) << text;
  EXPECT_NE(text.find(R"("protocol_min":3)"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("protocol_max":3)"), std::string::npos) << text;
  EXPECT_EQ(std::get<HelloMsg>(decode(text)), hello);
}

TEST(HelloV3, WithoutABuildIdIsRefusedNamingIt) {
  EXPECT_NE(decode_error(R"({"type":"hello","protocol":3,"host":"h","pid":1,"slots":1,)"
                         R"("protocol_min":3,"protocol_max":3})")
                .find("hello.build: missing"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"hello","protocol":3,"host":"h","pid":1,"slots":1,)" +
                         std::string(R"("build":{"version":"1","commit":"c","build_type":"",)") +
                         R"("physics":""},"protocol_min":3,"protocol_max":3})")
                .find("hello.build.physics"),
            std::string::npos);
}

TEST(HelloV3, ARangeThatDoesNotHoldItsOwnVersionIsRefused) {
  const std::string head = R"({"type":"hello","protocol":3,"host":"h","pid":1,"slots":1,)" + kBuild;
  EXPECT_EQ(decode_error(head + R"(,"protocol_min":3,"protocol_max":3})"), "");
  EXPECT_EQ(decode_error(head + R"(,"protocol_min":1,"protocol_max":9})"), "");
  EXPECT_NE(decode_error(head + R"(,"protocol_min":4,"protocol_max":5})").find("protocol_min"),
            std::string::npos);
  EXPECT_NE(decode_error(head + R"(,"protocol_min":1,"protocol_max":2})").find("protocol_min"),
            std::string::npos);
}

TEST(HelloV1AndV2, AreReadWithoutABuildAndTheirOldShapeIsWrittenForThem) {
  const auto v2 =
      std::get<HelloMsg>(decode(R"({"type":"hello","protocol":2,"host":"old","pid":9,"slots":2})"));
  EXPECT_FALSE(v2.build);
  EXPECT_EQ(v2.protocol_min, 2);
  EXPECT_EQ(v2.protocol_max, 2);
  const std::string v1 = encode(HelloMsg{"h", 1, 1}, 1);
  EXPECT_EQ(v1, R"({"host":"h","pid":1,"protocol":1,"slots":1,"type":"hello"})");
}

TEST(HelloProblem, NamesTheExtraFieldOfAVersion1Hello) {
  int version = 0;
  const auto problem =
      hello_problem(R"({"type":"hello","protocol":1,"host":"h","pid":1,"slots":1,"color":"red"})",
                    1 << 20, &version);
  ASSERT_TRUE(problem);
  EXPECT_NE(problem->find("hello.color: unknown field"), std::string::npos) << *problem;
  EXPECT_EQ(version, 1);
  // A build id is a protocol-3 field: in a version-2 hello it is an unknown one.
  const auto v2 =
      hello_problem(R"({"type":"hello","protocol":2,"host":"h","pid":1,"slots":1,)" + kBuild + "}",
                    1 << 20, &version);
  ASSERT_TRUE(v2);
  EXPECT_NE(v2->find("hello.build: unknown field"), std::string::npos) << *v2;
  EXPECT_EQ(version, 2);
}

TEST(HelloProblem, IsNoneForAGoodHelloAndForOtherMessages) {
  int version = 0;
  EXPECT_FALSE(hello_problem(encode(HelloMsg{"h", 1, 1}), 1 << 20, &version));
  EXPECT_EQ(version, 3);
  EXPECT_FALSE(hello_problem(R"({"type":"heartbeat","protocol":2,"x":1})", 1 << 20, &version));
  EXPECT_FALSE(hello_problem("not json", 1 << 20, &version));
  // An unsupported version is a problem too, answered in this coordinator's version.
  const auto v9 = hello_problem(R"({"type":"hello","protocol":9,"host":"h","pid":1,"slots":1})",
                                1 << 20, &version);
  ASSERT_TRUE(v9);
  EXPECT_NE(v9->find("version 9 not supported"), std::string::npos);
  EXPECT_EQ(version, kProtocolVersion);
}

TEST(NewMessages, RefusedFinishedAndStatusRoundTripAndAreStrict) {
  EXPECT_EQ(std::get<RefusedMsg>(decode(encode(RefusedMsg{"why"}))).reason, "why");
  EXPECT_EQ(std::get<FinishedMsg>(decode(encode(FinishedMsg{"run7"}))).run_id, "run7");
  EXPECT_TRUE(std::holds_alternative<StatusRequestMsg>(decode(encode(StatusRequestMsg{}))));
  const nlohmann::json doc{{"state", "running"}, {"workers", nlohmann::json::array()}};
  EXPECT_EQ(std::get<StatusMsg>(decode(encode(StatusMsg{doc}))).status, doc);
  EXPECT_NE(decode_error(R"({"type":"refused","protocol":3})").find("refused.reason: missing"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"finished","protocol":3,"run_id":"r","x":1})")
                .find("finished.x: unknown field"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"status","protocol":3,"status":[1]})").find("object"),
            std::string::npos);
}

ResultsMsg one_result(std::uint64_t incarnation) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = 0.5;
  ResultsMsg m{{{7, r}}, "run7"};
  m.incarnation = incarnation;
  return m;
}

TEST(Incarnation, WelcomeAndResultsCarryItInProtocol3AndRoundTripOnBothPaths) {
  WelcomeMsg w{"run7", 100, 3, 4096, kMaxJobId};
  EXPECT_EQ(std::get<WelcomeMsg>(decode(encode(w))).incarnation, kMaxJobId);
  EXPECT_EQ(std::get<WelcomeMsg>(decode(encode(WelcomeMsg{"run7", 100, 3, 4096, 0}))).incarnation,
            0u)
      << "optional: 0 is not sent";
  const std::string plain = encode(one_result(12));  // the fast path (no diagnostics)
  EXPECT_NE(plain.find(R"("incarnation":12)"), std::string::npos) << plain;
  EXPECT_EQ(std::get<ResultsMsg>(decode(plain)).incarnation, 12u);
  ResultsMsg diagnosed = one_result(13);  // the JSON tree path
  diagnosed.results[0].result.simulated = true;
  diagnosed.results[0].result.f_weight_n = 0.1;
  const std::string tree = encode(diagnosed);
  EXPECT_NE(tree.find("diagnostics"), std::string::npos);
  EXPECT_EQ(std::get<ResultsMsg>(decode(tree)).incarnation, 13u);
  // Any layout reads the same (the general parser behind the fast one).
  EXPECT_EQ(std::get<ResultsMsg>(decode(R"({"protocol":3,"incarnation":5,"type":"results",)"
                                        R"("results":[{"job_id":1,"status":"ok","reason":null,)"
                                        R"("fitness":1,"wall_time_s":0}]})"))
                .incarnation,
            5u);
}

TEST(Incarnation, IsRefusedOutOfRangeAndInProtocols1And2) {
  const std::string results_tail =
      R"(,"results":[{"job_id":1,"status":"ok","reason":null,"fitness":1,"wall_time_s":0}]})";
  EXPECT_NE(decode_error(R"({"type":"results","protocol":3,"incarnation":0)" + results_tail)
                .find("results.incarnation: must be in [1, 9007199254740991]"),
            std::string::npos);
  EXPECT_EQ(decode_error(R"({"type":"results","protocol":3,"incarnation":9007199254740991)" +
                         results_tail),
            "");
  EXPECT_NE(decode_error(R"({"type":"results","protocol":3,"incarnation":9007199254740992)" +
                         results_tail)
                .find("results.incarnation"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"results","protocol":2,"incarnation":1)" + results_tail)
                .find("results.incarnation: unknown field"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"welcome","protocol":2,"run_id":"r","heartbeat_ms":1,)"
                         R"("liveness":1,"max_message_bytes":1024,"incarnation":1})")
                .find("welcome.incarnation: unknown field"),
            std::string::npos);
  EXPECT_NE(decode_error(R"({"type":"welcome","protocol":3,"run_id":"r","heartbeat_ms":1,)"
                         R"("liveness":1,"max_message_bytes":1024,"incarnation":-1})")
                .find("welcome.incarnation"),
            std::string::npos);
  // Versions 1 and 2 never write it.
  EXPECT_EQ(encode(one_result(12), 2).find("incarnation"), std::string::npos);
  EXPECT_EQ(encode(WelcomeMsg{"r", 1, 1, 1024, 3}, 1).find("incarnation"), std::string::npos);
  EXPECT_THROW(encode(WelcomeMsg{"r", 1, 1, 1024, kMaxJobId + 1}), ProtocolError);
}

}  // namespace
}  // namespace gripfarm
