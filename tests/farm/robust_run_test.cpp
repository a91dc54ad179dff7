// The robust objective through the farm (docs/robust.md): a design's variants are jobs of their
// own, so the answer cannot depend on how many workers ran them, on a worker killed while it
// held some, or on a coordinator killed and resumed; and it is the score of the variants as
// simulated here, bit for bit.

#include <signal.h>

#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "common/robust_objective.hpp"
#include "common/scenario.hpp"
#include "tests/farm/farm_harness.hpp"
#include "worker/evaluate.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::test {
namespace {

constexpr int kVariants = 4;

nlohmann::json robust_cylinder() {
  auto s = nlohmann::json::parse(
      read_file(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json"));
  s["ga"]["population_size"] = 6;
  s["ga"]["generations"] = 10;
  s["robust"]["variants"] = kVariants;
  return s;
}

class RobustRun : public ::testing::Test {
 protected:
  void SetUp() override { write_file(dir_.path("s.json"), robust_cylinder().dump()); }

  nlohmann::json run(const std::string& name, int workers) {
    FarmProcess p({"run", "--scenario", dir_.path("s.json"), "--workers", std::to_string(workers),
                   "--run-dir", dir_.path(name), "--quiet"});
    const auto code = p.wait_exit(180s);
    EXPECT_EQ(code, std::optional<int>(0)) << p.all_output();
    return read_json(dir_.path(name + "/result.json"));
  }

  /// Final results in `name`'s journal per job inputs: each variant must be scored once.
  std::map<std::string, int> final_results(const std::string& name) {
    std::map<std::string, int> finals;
    for (const auto& j : read_journal_lines(dir_.path(name + "/journal.jsonl"))) {
      if (j.at("type") == "result" && j.at("final").get<bool>()) ++finals[j.at("genes").dump()];
    }
    return finals;
  }

  static void expect_same_answer(const nlohmann::json& a, const nlohmann::json& b) {
    EXPECT_EQ(a.at("best_genes"), b.at("best_genes"));
    EXPECT_EQ(a.at("best_fitness"), b.at("best_fitness"));
    EXPECT_EQ(a.at("robust"), b.at("robust"));
    EXPECT_EQ(a.at("evaluations"), b.at("evaluations"));
  }

  TempDir dir_;
};

TEST(RobustJobs, AWorkerSimulatesTheVariantItIsGivenAndRefusesAJobWithoutOne) {
  const Scenario s = parse_scenario(robust_cylinder());
  const auto g = s.example_genes->to_array();
  const std::vector<double> inputs = variant_job_inputs(g, 2);
  const VariantCase c = variant_case(s, inputs);
  EXPECT_EQ(evaluate(s, inputs).fitness, simulate_gripper(c.scenario, c.genes).fitness);
  EXPECT_NE(evaluate(s, inputs).fitness, evaluate(s, variant_job_inputs(g, 3)).fitness);
  try {
    evaluate(s, std::vector<double>(g.begin(), g.end()));
    FAIL() << "a robust scenario's job without a variant index was simulated";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the 8 genes, then the variant index"), std::string::npos)
        << e.what();
  }
}

TEST_F(RobustRun, TheBestIsTheScoreOfItsVariantsAsSimulatedHereForOneTwoAndFourWorkers) {
  const auto one = run("one", 1);
  const auto two = run("two", 2);
  const auto four = run("four", 4);
  expect_same_answer(one, two);
  expect_same_answer(one, four);
  ASSERT_TRUE(one.contains("robust")) << one.dump();
  EXPECT_EQ(one.at("robust").at("variants"), kVariants);
  EXPECT_EQ(one.at("robust").at("safety_factors").size(), static_cast<std::size_t>(kVariants));

  // The score, from the variants simulated in this process (common/robust_objective.hpp).
  const Scenario s = parse_scenario(robust_cylinder());
  std::vector<double> best;
  for (std::string_view gene : kGeneNames)
    best.push_back(one.at("best_genes").at(gene).get<double>());
  std::vector<VariantOutcome> outcomes;
  int lifting = 0;
  for (int k = 0; k < kVariants; ++k) {
    const VariantCase c = variant_case(s, variant_job_inputs(best, k));
    const EvalResult r = simulate_gripper(c.scenario, c.genes);
    outcomes.push_back(variant_outcome(c.scenario, r));
    lifting += outcomes.back().lifts;
    EXPECT_EQ(one.at("robust").at("safety_factors").at(k).get<double>(),
              outcomes.back().safety_factor)
        << "variant " << k;
  }
  const RobustScore score = robust_score(s, outcomes);
  EXPECT_EQ(one.at("best_fitness").get<double>(), score.result.fitness);
  EXPECT_EQ(one.at("robust").at("lifting").get<int>(), lifting);
  EXPECT_EQ(one.at("robust").at("safety_factor_quantile").get<double>(),
            score.quantile_safety_factor);

  // Every design's variants are jobs of their own, each scored once, all K of them.
  const auto finals = final_results("two");
  std::map<std::string, std::set<int>> variants_of_design;
  for (const auto& [inputs, count] : finals) {
    EXPECT_EQ(count, 1) << inputs;
    auto v = nlohmann::json::parse(inputs).get<std::vector<double>>();
    ASSERT_EQ(v.size(), kGeneCount + 1) << inputs;
    const int k = static_cast<int>(v.back());
    v.pop_back();
    variants_of_design[nlohmann::json(v).dump()].insert(k);
  }
  EXPECT_GT(variants_of_design.size(), 6u);
  for (const auto& [design, ks] : variants_of_design)
    EXPECT_EQ(ks.size(), static_cast<std::size_t>(kVariants)) << design;
  EXPECT_EQ(two.at("simulated").get<std::size_t>(), finals.size());
}

TEST_F(RobustRun, AWorkerKilledWhileHoldingVariantsAndAKilledCoordinatorChangeNothing) {
  const auto reference = run("ref", 2);
  {
    FarmProcess p({"run", "--scenario", dir_.path("s.json"), "--workers", "2", "--run-dir",
                   dir_.path("killed"), "--heartbeat-ms", "100"});
    ASSERT_TRUE(p.wait_for_line("gen 1/", 60s)) << p.all_output();
    const std::set<pid_t> workers = children_of(p.pid());
    ASSERT_FALSE(workers.empty());
    ::kill(*workers.begin(), SIGKILL);  // its jobs in flight go back to the queue
    ASSERT_TRUE(p.wait_for_line("gen 4/", 60s)) << p.all_output();
    p.signal(SIGKILL);  // and the coordinator, mid-run
    ASSERT_EQ(p.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  FarmProcess resumed({"run", "--resume", dir_.path("killed"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(180s), std::optional<int>(0)) << resumed.all_output();
  const auto after = read_json(dir_.path("killed/result.json"));
  expect_same_answer(reference, after);
  for (const auto& [inputs, count] : final_results("killed")) EXPECT_EQ(count, 1) << inputs;
  // The killed worker held variant jobs: they were given out again, and still scored once.
  std::map<std::string, int> dispatches;
  int starts = 0, given_again = 0;
  for (const auto& j : read_journal_lines(dir_.path("killed/journal.jsonl"))) {
    starts += j.at("type") == "start";
    if (starts == 1 && j.at("type") == "dispatch")
      given_again += ++dispatches[j.at("genes").dump()] == 2;
  }
  EXPECT_GT(given_again, 0);
}

TEST(SeveralObjects, TheBundledCylindersDesignLiftsEveryOneOfThem) {
  const Scenario s = load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinders.json");
  ASSERT_EQ(cases_per_design(s), 3);
  for (int k = 0; k < 3; ++k) {
    const VariantCase c = case_of(s, *s.example_genes, k);
    const EvalResult r = simulate_gripper(c.scenario, c.genes);
    EXPECT_TRUE(r.lift) << "radius " << c.scenario.object.radius_mm << " mm: safety factor "
                        << r.safety_factor;
  }
}

TEST(SeveralObjects, ARunScoresEachBestByItsWorstObjectAsSimulatedHere) {
  TempDir dir;
  auto scenario = nlohmann::json::parse(
      read_file(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinders.json"));
  scenario["ga"]["population_size"] = 6;
  scenario["ga"]["generations"] = 3;
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess p({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                 dir.path("run"), "--quiet"});
  ASSERT_EQ(p.wait_exit(180s), std::optional<int>(0)) << p.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  ASSERT_TRUE(result.contains("objects")) << result.dump();
  ASSERT_EQ(result.at("objects").size(), 3u);
  const Scenario s = parse_scenario(scenario);
  std::vector<double> best;
  for (std::string_view gene : kGeneNames)
    best.push_back(result.at("best_genes").at(gene).get<double>());
  double worst = -1;
  bool all_lift = true;
  for (int k = 0; k < 3; ++k) {
    const VariantCase c = variant_case(s, variant_job_inputs(best, k));
    const EvalResult r = simulate_gripper(c.scenario, c.genes);
    const auto& reported = result.at("objects").at(k);
    EXPECT_EQ(reported.at("fitness").get<double>(), r.fitness) << "object " << k;
    EXPECT_EQ(reported.at("lift").get<bool>(), r.lift) << "object " << k;
    worst = std::max(worst, r.fitness);
    all_lift = all_lift && r.lift;
  }
  EXPECT_EQ(result.at("best_fitness").get<double>(), worst);
  EXPECT_EQ(result.at("lift").get<bool>(), all_lift);
}

}  // namespace
}  // namespace gripfarm::test
