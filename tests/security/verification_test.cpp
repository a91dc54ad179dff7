// --verify-share's decisions (coordinator/broker/verification.hpp): which designs are re-evaluated and
// what two or three answers mean.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "coordinator/broker/verification.hpp"

namespace gripfarm {
namespace {

EvalResult ok(double fitness) {
  EvalResult r;
  r.penalised = false;
  r.reason = Reason::kNone;
  r.fitness = fitness;
  return r;
}

TEST(Verification, TheChosenShareIsSeededDeterministicAndAboutItsSize) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-5, 5);
  constexpr int kDesigns = 20000;
  int chosen = 0, chosen_other_seed = 0, both = 0;
  for (int i = 0; i < kDesigns; ++i) {
    const std::vector<double> genes{u(rng), u(rng), u(rng), u(rng)};
    const bool a = chosen_for_verification(7, genes, 0.25);
    EXPECT_EQ(a, chosen_for_verification(7, genes, 0.25)) << "deterministic";
    const bool b = chosen_for_verification(8, genes, 0.25);
    chosen += a;
    chosen_other_seed += b;
    both += a && b;
    EXPECT_FALSE(chosen_for_verification(7, genes, 0.0));
    EXPECT_TRUE(chosen_for_verification(7, genes, 1.0));
  }
  // Binomial(20000, 0.25): sd 61; 5 sd either side.
  EXPECT_NEAR(chosen, kDesigns / 4, 310);
  EXPECT_NEAR(chosen_other_seed, kDesigns / 4, 310);
  // Another seed chooses another, independent subset: about 1/16 in both (sd 34).
  EXPECT_NEAR(both, kDesigns / 16, 175);
}

TEST(Verification, AnswersAreComparedBitForBit) {
  EXPECT_TRUE(same_answer(ok(0.25), ok(0.25)));
  EXPECT_FALSE(same_answer(ok(0.25), ok(std::nextafter(0.25, 1.0))));
  EXPECT_FALSE(same_answer(ok(0.0), ok(-0.0))) << "bits, not ==";
  EvalResult hold = ok(0.25);
  hold.f_hold_n = 1.0;
  EXPECT_FALSE(same_answer(ok(0.25), hold));
  EXPECT_FALSE(same_answer(ok(40), penalty_result(Reason::kTipCrossing, 40)));
  EXPECT_FALSE(comparable(penalty_result(Reason::kTimeout, 40)));
  EXPECT_FALSE(comparable(penalty_result(Reason::kCrashed, 40)));
  EXPECT_TRUE(comparable(penalty_result(Reason::kNoContact, 350)));
}

TEST(Verification, TwoAgreeingAnswersSettleADesignAndADisagreementNeedsAThird) {
  const std::vector<EvalResult> agree{ok(1.5), ok(1.5)};
  EXPECT_EQ(decide(agree).verdict, Verdict::kAccept);
  EXPECT_EQ(decide(agree).accepted, 0u);
  const std::vector<EvalResult> differ{ok(1.5), ok(1.25)};
  EXPECT_EQ(decide(differ).verdict, Verdict::kNeedAnother);
  const std::vector<EvalResult> inconclusive{ok(1.5), penalty_result(Reason::kTimeout, 40)};
  EXPECT_EQ(decide(inconclusive).verdict, Verdict::kAccept) << "a timeout proves nothing";
  EXPECT_EQ(decide(std::vector<EvalResult>{ok(1.5)}).verdict, Verdict::kNeedAnother);
}

TEST(Verification, TheThirdAnswerDecidesWhoLied) {
  const auto first_lied = decide(std::vector<EvalResult>{ok(0.0), ok(1.5), ok(1.5)});
  EXPECT_EQ(first_lied.verdict, Verdict::kLiars);
  EXPECT_EQ(first_lied.accepted, 1u);
  EXPECT_EQ(first_lied.liars, std::vector<std::size_t>{0});
  const auto second_lied = decide(std::vector<EvalResult>{ok(1.5), ok(0.0), ok(1.5)});
  EXPECT_EQ(second_lied.accepted, 0u);
  EXPECT_EQ(second_lied.liars, std::vector<std::size_t>{1});
  const auto all_differ = decide(std::vector<EvalResult>{ok(1.0), ok(2.0), ok(3.0)});
  EXPECT_EQ(all_differ.accepted, 2u);
  EXPECT_EQ(all_differ.liars, (std::vector<std::size_t>{0, 1}));
  const auto timed_out =
      decide(std::vector<EvalResult>{ok(1.0), ok(2.0), penalty_result(Reason::kTimeout, 40)});
  EXPECT_EQ(timed_out.verdict, Verdict::kNeedAnother);
}

}  // namespace
}  // namespace gripfarm
