// The plausibility rule (coordinator/broker/plausibility.hpp, docs/security.md): real results from the
// simulator and the analytic objectives pass; each bound is probed on both sides.

#include <cmath>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/objectives.hpp"
#include "common/lift_verdict.hpp"
#include "common/protocol.hpp"
#include "coordinator/broker/plausibility.hpp"
#include "coordinator/broker/verification.hpp"
#include "worker/evaluate.hpp"

namespace gripfarm::test {
namespace {

const std::string kScenarios = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/";

std::vector<double> example_genes(const Scenario& s) {
  const auto a = s.example_genes->to_array();
  return {a.begin(), a.end()};
}

/// Scales `r`'s fitness by (1 + rel).
EvalResult off_by(EvalResult r, double rel) {
  r.fitness *= 1 + rel;
  return r;
}

class GripperPlausibility : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cylinder_ = new Scenario(load_scenario(kScenarios + "cylinder.json"));
    ok_ = new EvalResult(evaluate(*cylinder_, example_genes(*cylinder_)));
    prism_ = new Scenario(load_scenario(kScenarios + "prism45.json"));
    no_grip_ = new EvalResult(evaluate(*prism_, example_genes(*prism_)));
  }
  static void TearDownTestSuite() {
    delete cylinder_;
    delete ok_;
    delete prism_;
    delete no_grip_;
  }
  static std::string check(const EvalResult& r) {
    return implausibility(*cylinder_, example_genes(*cylinder_), r);
  }
  /// `r` with F_hold set to `f_hold` and every field that follows from it consistent.
  static EvalResult holding(double f_hold) {
    EvalResult r = *ok_;
    r.f_hold_n = f_hold;
    r.fitness = r.f_weight_n / f_hold;
    r.safety_factor = f_hold / r.f_weight_n;
    r.holds_2d = f_hold >= r.f_weight_n;
    r.lift = r.fitness <= cylinder_->lift_threshold;
    return r;
  }
  static Scenario* cylinder_;
  static EvalResult* ok_;
  static Scenario* prism_;
  static EvalResult* no_grip_;
};
Scenario* GripperPlausibility::cylinder_ = nullptr;
EvalResult* GripperPlausibility::ok_ = nullptr;
Scenario* GripperPlausibility::prism_ = nullptr;
EvalResult* GripperPlausibility::no_grip_ = nullptr;

TEST_F(GripperPlausibility, ARealSimulatedResultPasses) {
  ASSERT_FALSE(ok_->penalised);
  EXPECT_EQ(check(*ok_), "");
  ASSERT_EQ(no_grip_->reason, Reason::kNoGrip);
  EXPECT_EQ(implausibility(*prism_, example_genes(*prism_), *no_grip_), "");
}

TEST_F(GripperPlausibility, RealResultsReadBackFromTheWireArePlausibleAndTheSameAnswer) {
  // What a worker sends is verdict_json's share of the diagnostics (docs/protocol.md): enough
  // for the rule and for --verify-share's comparison, the bulky fields left behind.
  for (const auto& [scenario, result] : {std::pair{cylinder_, ok_}, std::pair{prism_, no_grip_}}) {
    ASSERT_FALSE(result->contacts.empty());
    const std::string sent = encode(ResultsMsg{{JobResult{7, *result}}, {}});
    const EvalResult got = std::get<ResultsMsg>(decode(sent)).results.at(0).result;
    EXPECT_TRUE(got.contacts.empty()) << sent;
    EXPECT_EQ(implausibility(*scenario, example_genes(*scenario), got), "") << sent;
    EXPECT_TRUE(same_answer(*result, got)) << sent;
  }
}

TEST_F(GripperPlausibility, TheTestersForgeriesAreCaught) {
  EvalResult zero = *ok_;
  zero.fitness = 0;
  EXPECT_NE(check(zero).find("outside [m*g / force cap"), std::string::npos) << check(zero);
  EvalResult negative = *ok_;
  negative.fitness = -1e300;
  EXPECT_NE(check(negative), "");
  EvalResult bare = penalty_result(Reason::kNone, 0.05);  // an ok without diagnostics
  bare.penalised = false;
  EXPECT_NE(check(bare).find("must carry its simulation diagnostics"), std::string::npos);
  EvalResult nan = *ok_;
  nan.fitness = std::nan("");
  EXPECT_NE(check(nan).find("not finite"), std::string::npos);
}

TEST_F(GripperPlausibility, AnOkFitnessMustBeWeightOverHoldWithinRounding) {
  EXPECT_EQ(check(off_by(*ok_, 0.5 * kPlausibilityRelTolerance)), "");
  EXPECT_NE(check(off_by(*ok_, 2 * kPlausibilityRelTolerance)).find("not f_weight_n / f_hold_n"),
            std::string::npos);
  EvalResult heavy = *ok_;
  heavy.f_weight_n *= 1 + 2 * kPlausibilityRelTolerance;
  EXPECT_NE(check(heavy).find("not the scenario's m*g"), std::string::npos);
  EvalResult lift = *ok_;
  lift.lift = !lift.lift;
  EXPECT_NE(check(lift).find("lift"), std::string::npos);
  EvalResult factor = *ok_;
  factor.safety_factor *= 1.001;
  EXPECT_NE(check(factor).find("safety_factor"), std::string::npos);
}

TEST_F(GripperPlausibility, FHoldIsCappedByPhysicsOnBothSides) {
  const double cap = plausible_force_cap_n(*cylinder_, example_genes(*cylinder_));
  // By hand, solid model: (1 + mu) * k * widest width * contact sites, 2 halves * (5 top + 2 * 5
  // vertical + 2 * 3 tip elements) * (2 ends + 1 feature, the cylinder's centre) = 126.
  const Genes g = *cylinder_->example_genes;
  const double widest = std::max({g.w1_mm, g.w2_mm, g.w3_mm}) * 1e-3;
  EXPECT_DOUBLE_EQ(cap,
                   (1 + cylinder_->object.mu) * cylinder_->contact.stiffness_n_m * widest * 126);
  EXPECT_EQ(check(holding(cap * (1 - 1e-9))), "");
  EXPECT_NE(check(holding(cap * (1 + 1e-9))).find("outside [m*g / force cap"), std::string::npos);
  // Holding almost nothing is no_grip, not ok: the bound F_hold * no_grip > F_weight.
  const double least = ok_->f_weight_n / cylinder_->penalties.no_grip;
  EXPECT_EQ(check(holding(least * (1 + 1e-9))), "");
  EXPECT_NE(check(holding(least * (1 - 1e-9))), "");
  EvalResult negative_hold = holding(1.0);
  negative_hold.f_hold_n = -1.0;
  EXPECT_NE(check(negative_hold), "");
}

TEST_F(GripperPlausibility, APenaltyCarriesExactlyTheScenarioPenaltyForItsReason) {
  for (const auto& [reason, value] :
       {std::pair{Reason::kTipCrossing, cylinder_->penalties.tip_crossing},
        {Reason::kUpperEdgeHit, cylinder_->penalties.upper_edge_hit},
        {Reason::kNoContact, cylinder_->penalties.no_contact},
        {Reason::kUnstable, cylinder_->penalties.unstable},
        {Reason::kTimeout, cylinder_->penalties.timeout},
        {Reason::kCrashed, cylinder_->penalties.crashed}}) {
    const EvalResult exact = penalty_result(reason, value);
    EXPECT_EQ(check(exact), "") << reason_code(reason);
    EXPECT_NE(check(penalty_result(reason, std::nextafter(value, 0.0))), "")
        << reason_code(reason);
    EXPECT_NE(check(penalty_result(reason, std::nextafter(value, 1e9))), "")
        << reason_code(reason);
  }
  EXPECT_NE(check(penalty_result(Reason::kLost, cylinder_->penalties.timeout)).find("lost"),
            std::string::npos)
      << "lost is the coordinator's";
}

// A penalised design lifts nothing, whatever lift_threshold a user sets (docs/model.md, "The
// lift verdict"): the simulator never says so, and the coordinator refuses a result that does.
TEST_F(GripperPlausibility, APenalisedResultNeverLiftsEvenUnderAThresholdAboveItsFitness) {
  Scenario thesis = *cylinder_;
  thesis.fitness_kind = FitnessKind::kThesis;
  const double penalty = thesis.penalties.upper_edge_hit;
  thesis.lift_threshold = penalty;  // an unpenalised fitness this high would lift (f <= threshold)
  EvalResult penalised = penalty_result(Reason::kUpperEdgeHit, penalty);
  EXPECT_FALSE(penalised.lift);
  EXPECT_FALSE(lifts(thesis, penalised));
  EXPECT_FALSE(lifts(thesis, true, 0.0, penalty));
  EXPECT_TRUE(lifts(thesis, false, 0.0, penalty)) << "the same fitness, not penalised, lifts";
  EXPECT_FALSE(lifts(thesis, false, 0.0, std::nextafter(penalty, 1e9)));
  EXPECT_EQ(implausibility(thesis, example_genes(thesis), penalised), "");
  penalised.lift = true;
  EXPECT_EQ(implausibility(thesis, example_genes(thesis), penalised),
            "a penalised result with lift true");
}

TEST_F(GripperPlausibility, NoGripIsThePenaltyPlusItsGrade) {
  const auto genes = example_genes(*prism_);
  const double base = prism_->penalties.no_grip;
  EvalResult r = *no_grip_;
  EXPECT_EQ(r.fitness, base + r.pullout.grade);
  r.fitness = base + r.pullout.grade + 1e-6;
  EXPECT_NE(implausibility(*prism_, genes, r).find("pullout.grade"), std::string::npos);
  r = *no_grip_;
  r.fitness = std::nextafter(base, 0.0);
  EXPECT_NE(implausibility(*prism_, genes, r), "");
  r.fitness = base + 1;
  EXPECT_NE(implausibility(*prism_, genes, r), "");
  // One that held more than F_weight / no_grip would not be no_grip.
  r = *no_grip_;
  r.f_hold_n = r.f_weight_n / base * (1 + 1e-9);
  r.safety_factor = r.f_hold_n / r.f_weight_n;
  EXPECT_NE(implausibility(*prism_, genes, r).find("would not be no_grip"), std::string::npos);
  r.f_hold_n = r.f_weight_n / base * (1 - 1e-9);
  r.safety_factor = r.f_hold_n / r.f_weight_n;
  EXPECT_EQ(implausibility(*prism_, genes, r), "");
}

TEST_F(GripperPlausibility, TheThesisFitnessIsWeightOverSupport) {
  Scenario thesis = load_scenario(kScenarios + "cylinder.json", {"fitness.kind=\"thesis\""});
  const auto genes = example_genes(thesis);
  const EvalResult r = evaluate(thesis, genes);
  ASSERT_FALSE(r.penalised);
  EXPECT_EQ(implausibility(thesis, genes, r), "");
  EXPECT_NE(implausibility(thesis, genes, off_by(r, 2 * kPlausibilityRelTolerance)), "");
  EXPECT_NE(implausibility(thesis, genes, *no_grip_).find("thesis"), std::string::npos);
}

TEST(AnalyticPlausibility, TheFitnessIsRecomputedFromTheGenes) {
  for (const char* objective : {"sphere", "rastrigin", "rosenbrock", "rotated_ellipsoid"}) {
    Scenario s = parse_scenario({{"objective", objective}, {"dimension", 3}});
    const std::vector<double> genes{0.5, -1.25, 2.0};
    EvalResult r;
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = analytic_objective(objective, genes);
    EXPECT_EQ(implausibility(s, genes, r), "") << objective;
    const double slack = kAnalyticRelTolerance * (1 + std::abs(r.fitness));
    EvalResult near = r, far = r;
    near.fitness += 0.5 * slack;
    far.fitness += 2 * slack;
    EXPECT_EQ(implausibility(s, genes, near), "") << objective;
    EXPECT_NE(implausibility(s, genes, far), "") << objective;
    far.fitness = -1e300;
    EXPECT_NE(implausibility(s, genes, far), "") << objective;
    far.fitness = 0;
    EXPECT_NE(implausibility(s, genes, far), "") << objective;
  }
}

TEST(AnalyticPlausibility, OnlyTimeoutsAndCrashesArePenalties) {
  Scenario s = parse_scenario(
      {{"objective", "synthetic"}, {"dimension", 2}, {"synthetic", {{"function", "rastrigin"}}}});
  const std::vector<double> genes{0.1, 0.2};
  EXPECT_EQ(implausibility(s, genes, penalty_result(Reason::kTimeout, 40)), "");
  EXPECT_EQ(implausibility(s, genes, penalty_result(Reason::kCrashed, 40)), "");
  EXPECT_NE(implausibility(s, genes, penalty_result(Reason::kTimeout, 39.999)), "");
  EXPECT_NE(implausibility(s, genes, penalty_result(Reason::kNoGrip, 60)), "");
  EvalResult ok;
  ok.penalised = false;
  ok.reason = Reason::kNone;
  ok.fitness = rastrigin(genes);
  EXPECT_EQ(implausibility(s, genes, ok), "") << "synthetic: its function, without the sleep";
  EvalResult inconsistent = ok;
  inconsistent.reason = Reason::kTimeout;
  EXPECT_NE(implausibility(s, genes, inconsistent).find("status ok with reason"),
            std::string::npos);
}

}  // namespace
}  // namespace gripfarm::test
