// Wire messages: every type survives encode -> decode, and every kind of broken payload is
// refused with a ProtocolError naming the problem.

#include "common/protocol.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "common/scenario.hpp"

namespace gripfarm {
namespace {

Message round_trip(const Message& m) { return decode(encode(m)); }

EvalResult ok_result(double fitness) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  r.wall_time_s = 0.25;
  return r;
}

void expect_refused(const std::string& payload, const std::string& fragment) {
  try {
    decode(payload, 4096);
    FAIL() << "accepted: " << payload.substr(0, 200);
  } catch (const ProtocolError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Protocol, HelloRoundTrips) {
  const HelloMsg hello{"node7", 4242, 3};
  EXPECT_EQ(std::get<HelloMsg>(round_trip(hello)), hello);
}

TEST(Protocol, WelcomeRoundTrips) {
  const WelcomeMsg welcome{"abc123", 250, 4, 1 << 20};
  EXPECT_EQ(std::get<WelcomeMsg>(round_trip(welcome)), welcome);
}

TEST(Protocol, HeartbeatByeAndReconnectRoundTrip) {
  EXPECT_TRUE(std::holds_alternative<HeartbeatMsg>(round_trip(HeartbeatMsg{})));
  EXPECT_TRUE(std::holds_alternative<ByeMsg>(round_trip(ByeMsg{})));
  EXPECT_TRUE(std::holds_alternative<ReconnectMsg>(round_trip(ReconnectMsg{})));
}

TEST(Protocol, JobsRoundTripWithAndWithoutTheScenario) {
  JobsMsg jobs{"run1",
               "00ff",
               nlohmann::json{{"objective", "sphere"}},
               {{1, {0.5, -0.0, 1e-300}}, {kMaxJobId, {3.0}}}};
  EXPECT_EQ(std::get<JobsMsg>(round_trip(jobs)), jobs);
  jobs.scenario.reset();
  const auto back = std::get<JobsMsg>(round_trip(jobs));
  EXPECT_EQ(back, jobs);
  EXPECT_TRUE(std::signbit(back.jobs[0].genes[1]))
      << "-0.0 must stay -0.0 (genes are compared bit for bit)";
}

TEST(Protocol, GenesRoundTripBitForBit) {
  const std::vector<double> genes{0.1, 1.0 / 3.0, -2.5e-17, 5.119999999999999,
                                  std::nextafter(1.0, 2.0)};
  const auto back = std::get<JobsMsg>(round_trip(JobsMsg{"r", "h", std::nullopt, {{7, genes}}}));
  for (std::size_t i = 0; i < genes.size(); ++i) {
    EXPECT_EQ(std::memcmp(&genes[i], &back.jobs[0].genes[i], sizeof(double)), 0) << i;
  }
}

TEST(Protocol, ResultsRoundTripIncludingPenaltiesAndDiagnostics) {
  EvalResult timeout = penalty_result(Reason::kTimeout, 40);
  timeout.wall_time_s = 1.5;
  EvalResult simulated = ok_result(3.25);
  simulated.simulated = true;
  simulated.f_weight_n = 0.1;
  simulated.f_support_n = 0.2;
  simulated.steps = 1200;
  ResultsMsg msg;
  msg.results = {{1, ok_result(2.0)}, {2, timeout}, {3, simulated}};
  const auto back = std::get<ResultsMsg>(round_trip(msg));
  ASSERT_EQ(back.results.size(), 3u);
  EXPECT_EQ(back.results[0].job_id, 1u);
  EXPECT_FALSE(back.results[0].result.penalised);
  EXPECT_EQ(back.results[0].result.fitness, 2.0);
  EXPECT_EQ(back.results[1].result.reason, Reason::kTimeout);
  EXPECT_EQ(back.results[1].result.fitness, 40);
  EXPECT_EQ(back.results[1].result.wall_time_s, 1.5);
  EXPECT_TRUE(back.results[2].result.simulated);
  EXPECT_EQ(back.results[2].result.steps, 1200);
  EXPECT_EQ(back.results[2].result.f_support_n, 0.2);
}

TEST(Protocol, AnalyticResultsTravelWithoutDiagnostics) {
  const auto j = job_result_to_json(JobResult{5, ok_result(1.0)});
  EXPECT_FALSE(j.contains("diagnostics"));
  EXPECT_EQ(j.at("status"), "ok");
  EXPECT_TRUE(j.at("reason").is_null());
}

TEST(Protocol, RejectRoundTrips) {
  const RejectMsg reject{{4, 5}, "unknown_scenario", "send it again"};
  EXPECT_EQ(std::get<RejectMsg>(round_trip(reject)), reject);
}

TEST(Protocol, RefusesGarbageBytes) {
  expect_refused(std::string("\xff\x00\x13garbage", 10), "not valid JSON");
}

TEST(Protocol, RefusesMalformedJson) {
  expect_refused(R"({"type":"hello","protocol":)", "not valid JSON");
}

TEST(Protocol, RefusesANonObject) { expect_refused("[1,2,3]", "must be a JSON object"); }

TEST(Protocol, RefusesAnUnknownType) {
  expect_refused(R"({"type":"gossip","protocol":2})", "unknown type");
}

TEST(Protocol, RefusesAWrongProtocolVersion) {
  expect_refused(R"({"type":"heartbeat","protocol":4})", "version 4 not supported");
  expect_refused(R"({"type":"heartbeat","protocol":0})", "version 0 not supported");
  expect_refused(R"({"type":"heartbeat","protocol":"2"})", "not supported");
  expect_refused(R"({"type":"heartbeat"})", "protocol: missing");
  // The fast paths give up on an unsupported version and the general path names it.
  expect_refused(
      R"({"type":"results","protocol":4,"results":[{"job_id":1,"status":"ok","reason":null,"fitness":1.0,"wall_time_s":0.0}]})",
      "version 4 not supported");
  expect_refused(
      R"({"type":"jobs","protocol":0,"run_id":"r","scenario_hash":"h","jobs":[{"job_id":1,"genes":[1.0]}]})",
      "version 0 not supported");
}

TEST(Protocol, RefusesAnOversizedPayload) {
  expect_refused(R"({"type":"heartbeat","protocol":2,"pad":")" + std::string(5000, 'x') + "\"}",
                 "oversized");
}

TEST(Protocol, RefusesUnknownFields) {
  expect_refused(R"({"type":"heartbeat","protocol":2,"extra":1})", "unknown field");
}

TEST(Protocol, RefusesNaNOrMissingFitness) {
  const std::string head =
      R"({"type":"results","protocol":2,"results":[{"job_id":1,"status":"ok","reason":null,)";
  expect_refused(head + R"("fitness":NaN,"wall_time_s":0}]})", "not valid JSON");
  expect_refused(head + R"("fitness":null,"wall_time_s":0}]})", "fitness");
  expect_refused(head + R"("fitness":"1.0","wall_time_s":0}]})", "fitness");
  expect_refused(head + R"("wall_time_s":0}]})", "fitness");
}

TEST(Protocol, RefusesResultsWithBadStatusReasonOrJobId) {
  expect_refused(
      R"({"type":"results","protocol":2,"results":[{"job_id":1,"status":"great","reason":null,"fitness":1,"wall_time_s":0}]})",
      "status");
  expect_refused(
      R"({"type":"results","protocol":2,"results":[{"job_id":1,"status":"penalty","reason":"bored","fitness":1,"wall_time_s":0}]})",
      "reason");
  expect_refused(
      R"({"type":"results","protocol":2,"results":[{"job_id":0,"status":"ok","reason":null,"fitness":1,"wall_time_s":0}]})",
      "job_id");
  expect_refused(
      R"({"type":"results","protocol":2,"results":[{"job_id":-3,"status":"ok","reason":null,"fitness":1,"wall_time_s":0}]})",
      "job_id");
  expect_refused(R"({"type":"results","protocol":2,"results":[]})", "non-empty");
}

TEST(Protocol, RefusesJobsWithoutFiniteGenes) {
  expect_refused(
      R"({"type":"jobs","protocol":2,"run_id":"r","scenario_hash":"h","jobs":[{"job_id":1,"genes":[1,"x"]}]})",
      "genes");
  expect_refused(
      R"({"type":"jobs","protocol":2,"run_id":"r","scenario_hash":"h","jobs":[{"job_id":1,"genes":[]}]})",
      "genes");
  expect_refused(
      R"({"type":"jobs","protocol":2,"run_id":"r","scenario_hash":"","jobs":[{"job_id":1,"genes":[1]}]})",
      "scenario_hash");
}

TEST(Protocol, RefusesAHelloWithoutSlots) {
  expect_refused(R"({"type":"hello","protocol":2,"host":"h","pid":1})", "slots");
  expect_refused(R"({"type":"hello","protocol":2,"host":"h","pid":1,"slots":0})", "slots");
}

TEST(Protocol, RefusesARejectWithAnUnknownError) {
  expect_refused(R"({"type":"reject","protocol":2,"job_ids":[1],"error":"tired"})", "error");
}

TEST(Protocol, EncodeRefusesNonFiniteValues) {
  EXPECT_THROW(encode(ResultsMsg{{{1, ok_result(std::numeric_limits<double>::quiet_NaN())}}, {}}),
               ProtocolError);
  EXPECT_THROW(
      encode(JobsMsg{"r", "h", std::nullopt, {{1, {std::numeric_limits<double>::infinity()}}}}),
      ProtocolError);
  EXPECT_THROW(encode(JobsMsg{"r", "h", std::nullopt, {{0, {1.0}}}}), ProtocolError);
}

// The compact forms this implementation writes are read by a fast path; the general parser reads
// everything else. Both must agree on what they accept and on the values.
TEST(Protocol, FastAndGeneralPathsAgreeOnResults) {
  const std::string compact =
      R"({"type":"results","protocol":2,"results":[{"job_id":7,"status":"ok","reason":null,"fitness":0.1,"wall_time_s":0.25},)"
      R"({"job_id":9007199254740991,"status":"penalty","reason":"timeout","fitness":-0.0,"wall_time_s":3}]})";
  std::string spaced = compact;  // same document, but not in the compact form: general path
  spaced.insert(1, " ");
  const auto a = std::get<ResultsMsg>(decode(compact));
  const auto b = std::get<ResultsMsg>(decode(spaced));
  ASSERT_EQ(a.results.size(), 2u);
  ASSERT_EQ(b.results.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(a.results[i].job_id, b.results[i].job_id);
    EXPECT_EQ(a.results[i].result.penalised, b.results[i].result.penalised);
    EXPECT_EQ(a.results[i].result.reason, b.results[i].result.reason);
    EXPECT_EQ(std::signbit(a.results[i].result.fitness), std::signbit(b.results[i].result.fitness));
    EXPECT_EQ(a.results[i].result.fitness, b.results[i].result.fitness);
    EXPECT_EQ(a.results[i].result.wall_time_s, b.results[i].result.wall_time_s);
  }
  EXPECT_EQ(a.results[1].result.reason, Reason::kTimeout);
  EXPECT_TRUE(std::signbit(a.results[1].result.fitness));
}

TEST(Protocol, FastPathStillRefusesBadValues) {
  const std::string head = R"({"type":"results","protocol":2,"results":[)";
  expect_refused(
      head + R"({"job_id":0,"status":"ok","reason":null,"fitness":1.0,"wall_time_s":0.1}]})",
      "job_id");
  expect_refused(
      head + R"({"job_id":1,"status":"ok","reason":null,"fitness":1.0,"wall_time_s":-0.1}]})",
      "wall_time_s");
  expect_refused(
      head + R"({"job_id":1,"status":"ok","reason":null,"fitness":1e999,"wall_time_s":0.1}]})",
      "not valid JSON");  // as the general parser says
  expect_refused(
      head +
          R"({"job_id":1,"status":"penalty","reason":"bored","fitness":1.0,"wall_time_s":0.1}]})",
      "reason");
  expect_refused(
      head + R"({"job_id":1,"status":"ok","reason":null,"fitness":1.0,"wall_time_s":0.1,"x":1}]})",
      "unknown field");
  expect_refused(
      head + R"({"job_id":1,"status":"ok","reason":null,"fitness":01,"wall_time_s":0.1}]})",
      "not valid JSON");
  expect_refused(head + R"(]})", "non-empty");
  const std::string jobs =
      R"({"type":"jobs","protocol":2,"run_id":"r","scenario_hash":"h","jobs":[)";
  expect_refused(jobs + R"({"job_id":1,"genes":[]}]})", "genes");
  expect_refused(jobs + R"({"job_id":1,"genes":[1.0,1e999]}]})", "not valid JSON");
  expect_refused(
      R"({"type":"jobs","protocol":2,"run_id":"r","scenario_hash":"","jobs":[{"job_id":1,"genes":[1.0]}]})",
      "scenario_hash");
}

TEST(Protocol, FastPathReadsCompactJobs) {
  const JobsMsg m{
      "run", "abcd", std::nullopt, {JobSpec{3, {0.1, -0.0, 1e-300, 5.0}}, JobSpec{4, {2.5}}}};
  const auto back =
      std::get<JobsMsg>(decode(encode_jobs("run", "abcd", nullptr,
                                           {PreparedJob{3, genes_to_json_text(m.jobs[0].genes)},
                                            PreparedJob{4, genes_to_json_text(m.jobs[1].genes)}})));
  EXPECT_EQ(back, m);
  EXPECT_TRUE(std::signbit(back.jobs[0].genes[1]));
}

// ---- versions -----------------------------------------------------------------------------

TEST(ProtocolVersion, MessagesCarryVersion3AndReportIt) {
  EXPECT_EQ(kProtocolVersion, 3);
  const std::vector<Message> all{HelloMsg{"h", 1, 1},
                                 WelcomeMsg{"r", 100, 3, 4096},
                                 HeartbeatMsg{},
                                 JobsMsg{"r", "h", std::nullopt, {{1, {0.5}}}},
                                 ResultsMsg{{{1, ok_result(1.5)}}, ""},
                                 RejectMsg{{1}, "bad_job", "d"},
                                 ByeMsg{},
                                 ReconnectMsg{},
                                 RefusedMsg{"no"},
                                 FinishedMsg{"r"},
                                 StatusRequestMsg{},
                                 StatusMsg{nlohmann::json{{"state", "running"}}}};
  for (const Message& m : all) {
    const std::string text = encode(m);
    EXPECT_NE(text.find(R"("protocol":3)"), std::string::npos) << text;
    int version = 0;
    const Message back = decode(text, kDefaultMaxMessageBytes, &version);
    EXPECT_EQ(version, 3) << text;
    EXPECT_EQ(message_type(back), message_type(m));
  }
}

TEST(ProtocolVersion, Version1MessagesAreReadAndWrittenForVersion1Peers) {
  const std::vector<Message> all{HelloMsg{"h", 1, 1},
                                 WelcomeMsg{"r", 100, 3, 4096},
                                 HeartbeatMsg{},
                                 JobsMsg{"r", "h", nlohmann::json{{"a", 1}}, {{1, {0.5}}}},
                                 JobsMsg{"r", "h", std::nullopt, {{2, {0.25, -1.0}}}},  // fast path
                                 ResultsMsg{{{1, ok_result(1.5)}}, ""},                 // fast path
                                 RejectMsg{{1}, "bad_job", "d"},
                                 ByeMsg{},
                                 ReconnectMsg{}};
  for (const Message& m : all) {
    const std::string text = encode(m, 1);
    EXPECT_NE(text.find(R"("protocol":1)"), std::string::npos) << text;
    EXPECT_EQ(text.find(R"("protocol":2)"), std::string::npos) << text;
    int version = 0;
    const Message back = decode(text, kDefaultMaxMessageBytes, &version);
    EXPECT_EQ(version, 1) << text;
    EXPECT_EQ(message_type(back), message_type(m));
  }
  const std::string genes = genes_to_json_text({0.5});
  const std::string jobs = encode_jobs("r", "h", nullptr, {{3, genes}}, 1);
  EXPECT_TRUE(jobs.starts_with(R"({"type":"jobs","protocol":1,)")) << jobs;
  int version = 0;
  EXPECT_EQ(std::get<JobsMsg>(decode(jobs, kDefaultMaxMessageBytes, &version)).jobs[0].job_id, 3u);
  EXPECT_EQ(version, 1);
}

TEST(ProtocolVersion, EncodeRefusesUnsupportedVersions) {
  EXPECT_THROW(encode(HeartbeatMsg{}, 0), ProtocolError);
  EXPECT_THROW(encode(HeartbeatMsg{}, 4), ProtocolError);
  EXPECT_THROW(encode_jobs("r", "h", nullptr, {}, 4), ProtocolError);
}

// ---- scenario hash --------------------------------------------------------------------------

TEST(ScenarioHash, Fnv1a64MatchesThePublishedTestVectors) {
  // Fowler/Noll/Vo's FNV-1a 64 test vectors: the empty string hashes to the offset basis.
  EXPECT_EQ(fnv1a64_hex(""), "cbf29ce484222325");
  EXPECT_EQ(fnv1a64_hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(fnv1a64_hex("foobar"), "85944171f73967e8");
  EXPECT_EQ(kFnv1a64OffsetBasis, 0xcbf29ce484222325ULL);
  EXPECT_EQ(kProtocol1HashBasis, kFnv1a64OffsetBasis / 10);  // version 1 lost the last digit
}

TEST(ScenarioHash, Version2IsFnv1aOfTheCompactDumpAndVersion1KeepsTheOldBasis) {
  const Scenario s = parse_scenario(
      nlohmann::json{{"objective", "sphere"}, {"dimension", 3}, {"name", "h\xc3\xa9"}});
  const std::string dump = s.source_json().dump();
  EXPECT_EQ(scenario_hash(s), fnv1a64_hex(dump));
  EXPECT_EQ(scenario_hash_for_protocol(s, 2), fnv1a64_hex(dump));
  EXPECT_EQ(scenario_hash_for_protocol(s, 1), fnv1a64_hex(dump, 1469598103934665603ULL));
  EXPECT_NE(scenario_hash_for_protocol(s, 1), scenario_hash_for_protocol(s, 2));
  EXPECT_EQ(scenario_hash_for_protocol(s, 3), scenario_hash_for_protocol(s, 2));
  EXPECT_THROW(scenario_hash_for_protocol(s, 4), ProtocolError);
}

}  // namespace
}  // namespace gripfarm
