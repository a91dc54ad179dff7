// --max-message-bytes: refused at start-up when the scenario's first jobs message cannot fit,
// below the documented floor, and honoured exactly at the limit: results are split across
// messages, and a result too big for any message is answered as an error.

#include <optional>
#include <regex>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"
#include "worker/service/result_messages.hpp"

namespace gripfarm::test {
namespace {

/// A sphere on `dimension` genes with explicit bounds, so both the scenario document and each
/// job's genes grow with it.
nlohmann::json wide_sphere(int dimension) {
  auto s = sphere_scenario(8, 3);
  s["dimension"] = dimension;
  s["bounds"] = {{"lower", std::vector<double>(static_cast<std::size_t>(dimension), -5.12)},
                 {"upper", std::vector<double>(static_cast<std::size_t>(dimension), 5.12)}};
  return s;
}

TEST(FarmMessageLimits, ALimitBelowTheScenariosFirstJobsMessageIsRefusedAtStartUpAndItsSizeWorks) {
  TempDir dir;
  constexpr int kDimension = 400;
  write_file(dir.path("s.json"), wide_sphere(kDimension).dump());
  FarmProcess probe({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                     dir.path("probe"), "--max-message-bytes", "4096", "--quiet"});
  ASSERT_EQ(probe.wait_exit(30s), std::optional<int>(2)) << probe.all_output();
  std::smatch m;
  const std::string out = probe.all_output();
  ASSERT_TRUE(std::regex_search(
      out, m, std::regex("--max-message-bytes 4096: too small .* takes up to (\\d+) bytes")))
      << out;
  const std::size_t needed = std::stoul(m[1].str());
  // Every gene takes at least one digit and a comma; the document repeats two bounds per gene.
  EXPECT_GT(needed, 3u * 2 * kDimension);
  EXPECT_FALSE(std::filesystem::exists(dir.path("probe/journal.jsonl")))
      << "refused before touching the run dir";

  FarmProcess below({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                     dir.path("below"), "--max-message-bytes", std::to_string(needed - 1),
                     "--quiet"});
  EXPECT_EQ(below.wait_exit(30s), std::optional<int>(2)) << below.all_output();

  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();
  FarmProcess at({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                  dir.path("at"), "--max-message-bytes", std::to_string(needed), "--quiet"});
  EXPECT_EQ(at.wait_exit(60s), std::optional<int>(0)) << at.all_output();
  EXPECT_EQ(at.count_lines("oversized"), 0u) << at.all_output();
  EXPECT_EQ(read_json(dir.path("at/result.json")).at("best_genes"),
            read_json(dir.path("ref/result.json")).at("best_genes"));
}

TEST(FarmMessageLimits, ALimitBelowTheFloorIsRefusedInsteadOfHangingTheRun) {
  // 1024 was accepted and hung a gripper run: its results (about 1.1 kB) were dropped as oversized.
  TempDir dir;
  for (const std::string limit : {"1024", "4095"}) {
    FarmProcess run({"run", "--scenario",
                     std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json", "--workers",
                     "1", "--run-dir", dir.path("run" + limit), "--max-message-bytes", limit,
                     "--quiet"});
    const auto code = run.wait_exit(30s);
    ASSERT_TRUE(code) << "hung with --max-message-bytes " << limit;
    EXPECT_NE(*code, 0);
    EXPECT_TRUE(run.wait_for_line("max-message-bytes", 0ms)) << run.all_output();
  }
}

TEST(FarmMessageLimits, QuickResultsAreSplitAcrossMessagesAtTheFloor) {
  TempDir dir;
  const auto scenario = sphere_scenario(200, 3);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();
  FarmProcess small({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--slots", "2",
                     "--run-dir", dir.path("small"), "--max-message-bytes", "4096", "--quiet"});
  EXPECT_EQ(small.wait_exit(60s), std::optional<int>(0)) << small.all_output();
  EXPECT_EQ(small.count_lines("oversized|passed its deadline"), 0u) << small.all_output();
  const auto result = read_json(dir.path("small/result.json"));
  EXPECT_EQ(result.at("best_genes"), read_json(dir.path("ref/result.json")).at("best_genes"));
  EXPECT_EQ(result.at("evaluations"), read_json(dir.path("ref/result.json")).at("evaluations"));
}

JobResult sphere_result(std::uint64_t id, double fitness) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  return JobResult{id, r};
}

TEST(ResultMessages, ResultsAreSplitIntoMessagesWithinTheLimitInOrder) {
  std::vector<JobResult> results;
  for (std::uint64_t id = 1; id <= 300; ++id)
    results.push_back(sphere_result(id, 0.5 * static_cast<double>(id)));
  const std::size_t one = encode(ResultsMsg{{results.front()}, {}}).size();
  const std::size_t limit = 10 * one;  // room for about ten per message
  const PackedResults packed = pack_results(results, limit);
  EXPECT_TRUE(packed.refused.empty());
  EXPECT_GE(packed.payloads.size(), 300u / 10);
  std::vector<std::uint64_t> ids;
  for (const auto& p : packed.payloads) {
    EXPECT_LE(p.size(), limit);
    const Message message = decode(p, limit);
    for (const auto& r : std::get<ResultsMsg>(message).results) {
      EXPECT_EQ(r.result.fitness, 0.5 * static_cast<double>(r.job_id));
      ids.push_back(r.job_id);
    }
  }
  ASSERT_EQ(ids.size(), 300u);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], i + 1);
  // All of them in one message when the limit allows it (the 256-per-message batches aside).
  EXPECT_EQ(pack_results(results, kDefaultMaxMessageBytes).payloads.size(), 2u);
}

TEST(ResultMessages, AResultTooBigForAnyMessageIsRefusedAsABadJobNamingBothSizes) {
  JobResult big = sphere_result(7, 1.0);
  big.result.simulated = true;  // sent with its diagnostics (verdict_json)
  const std::size_t size = encode(ResultsMsg{{big}, {}}).size();
  ASSERT_GT(size, encode(ResultsMsg{{sphere_result(7, 1.0)}, {}}).size() + 100);
  const PackedResults packed =
      pack_results({sphere_result(6, 2.0), big, sphere_result(8, 3.0)}, size - 1);
  ASSERT_EQ(packed.refused.size(), 1u);
  EXPECT_EQ(packed.refused.front().job_ids, std::vector<std::uint64_t>{7});
  EXPECT_EQ(packed.refused.front().error, "bad_job");
  EXPECT_NE(packed.refused.front().detail.find(std::to_string(size) + " bytes"), std::string::npos)
      << packed.refused.front().detail;
  EXPECT_NE(packed.refused.front().detail.find(std::to_string(size - 1)), std::string::npos);
  std::vector<std::uint64_t> sent;
  for (const auto& p : packed.payloads) {
    const Message message = decode(p);
    for (const auto& r : std::get<ResultsMsg>(message).results) sent.push_back(r.job_id);
  }
  EXPECT_EQ(sent, (std::vector<std::uint64_t>{6, 8})) << "the others still go";
  // At exactly its size it fits.
  const PackedResults fits = pack_results({big}, size);
  EXPECT_TRUE(fits.refused.empty());
  EXPECT_EQ(fits.payloads.size(), 1u);
}

}  // namespace
}  // namespace gripfarm::test
