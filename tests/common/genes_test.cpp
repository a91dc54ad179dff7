// Genes and results: parsing, strict JSON and round trips.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/eval_result.hpp"
#include "common/genes.hpp"

namespace gripfarm {
namespace {

TEST(Genes, ParsesEightCommaSeparatedNumbers) {
  const Genes g = Genes::parse_csv("9, 3, 9, 3, 5, 3, 5, 35");
  EXPECT_EQ(g.l1_mm, 9);
  EXPECT_EQ(g.beta_deg, 35);
}

TEST(Genes, RejectsWrongCountAndNonNumbersNamingTheGene) {
  EXPECT_THROW(Genes::parse_csv("1,2,3"), std::invalid_argument);
  try {
    Genes::parse_csv("1,2,3,4,x,6,7,8");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("l3 = 'x'"), std::string::npos);
  }
  EXPECT_THROW(Genes::parse_csv("1,2,3,4,5,6,7,nan"), std::invalid_argument);
}

TEST(Genes, JsonRoundTripAndStrictness) {
  const Genes g = Genes::parse_csv("1,2,3,4,5,6,7,8");
  EXPECT_EQ(genes_from_json(genes_to_json(g), "g"), g);
  auto j = genes_to_json(g);
  j["gamma"] = 1;
  EXPECT_THROW(genes_from_json(j, "g"), std::invalid_argument);
  j = genes_to_json(g);
  j.erase("w2");
  EXPECT_THROW(genes_from_json(j, "g"), std::invalid_argument);
}

TEST(EvalResult, JsonRoundTripKeepsEveryField) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = 3.5;
  r.f_weight_n = 0.1;
  r.f_support_n = 0.1 / 3.5;
  r.simulated = true;
  r.contacts.push_back({"left", 7, {1, 2}, 0.01, 0.5, {0, 1}, {-1, 0}, 0.5});
  r.tip_left_mm = {-3, 4};
  r.drive_force_n = {0, 0.2};
  r.steps = 900;
  const EvalResult back = eval_result_from_json(to_json(r));
  EXPECT_EQ(to_json(back).dump(), to_json(r).dump());
}

TEST(EvalResult, PenaltyNeedsAKnownReasonAndFitnessMustBeFinite) {
  EvalResult r = penalty_result(Reason::kTimeout, 40);
  nlohmann::json j = to_json(r);
  EXPECT_EQ(j["reason"], "timeout");
  EXPECT_EQ(eval_result_from_json(j).reason, Reason::kTimeout);
  j["reason"] = "bored";
  EXPECT_THROW(eval_result_from_json(j), std::invalid_argument);
  j = to_json(r);
  j["fitness"] = nullptr;
  EXPECT_THROW(eval_result_from_json(j), std::invalid_argument);
  j = to_json(r);
  j.erase("fitness");
  EXPECT_THROW(eval_result_from_json(j), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm
