#pragma once
// --verify-share (docs/security.md, "Re-evaluation"): a seeded, deterministic share of designs is
// evaluated again on another worker and the answers compared bit for bit (evaluations are
// deterministic). Two answers that agree settle the design; two that differ go to a third
// worker, and the answer two of them give wins: the worker that gave the other one lied and is
// dropped. Pure decisions here; the coordinator holds the answers and dispatches.

#include <cstdint>
#include <span>
#include <vector>

#include "common/eval_result.hpp"

namespace gripfarm {

/// A worker's first answers (per CURVE key, or per connection without keys) are all verified
/// whatever the share, so a worker that lies from the start is caught at its first answer; the
/// share then checks each later answer with probability X (docs/security.md).
inline constexpr long long kProbationAnswers = 8;

/// The chance that a worker lying on every answer after its probation is caught within
/// `answers` of them when a share `share` is verified: 1 - (1 - share)^answers.
double caught_within(double share, long long answers);
/// The least share that catches such a worker within `answers` with `probability`.
double share_for(double probability, long long answers);

/// True for the designs chosen for re-evaluation: a hash of `seed` and the genes' bits below
/// `share` (0: none, 1: all); the same designs whatever the number of workers or arrival order.
bool chosen_for_verification(std::uint64_t seed, std::span<const double> genes, double share);

/// Answers that can be compared: deterministic ones (not timeout, crashed or lost, which
/// depend on the machine).
bool comparable(const EvalResult& r);

/// Bit for bit: status, reason, fitness and the simulation's reported figures.
bool same_answer(const EvalResult& a, const EvalResult& b);

enum class Verdict {
  kAccept,       ///< answers[accepted] settles it; nobody lied (or the check was inconclusive)
  kNeedAnother,  ///< the answers disagree (or the last is not comparable): ask another worker
  kLiars,        ///< answers[accepted] settles it; the workers in `liars` gave other answers
};

struct VerifyDecision {
  Verdict verdict{Verdict::kNeedAnother};
  std::size_t accepted{0};         ///< index into the answers
  std::vector<std::size_t> liars;  ///< indices into the answers
};

/// What the answers so far (in arrival order, each from a different worker, the first one
/// comparable) mean. Two: agree -> accept the first; the second not comparable -> accept the
/// first (inconclusive); differ -> need a third. Three: the two that agree win, the other lied;
/// all differ -> accept the third, the first two lied; the third not comparable -> need another.
VerifyDecision decide(std::span<const EvalResult> answers);

}  // namespace gripfarm
