#include "coordinator/broker/verification.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace gripfarm {

namespace {

std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

}  // namespace

double caught_within(double share, long long answers) {
  return 1.0 - std::pow(1.0 - std::clamp(share, 0.0, 1.0), static_cast<double>(answers));
}

double share_for(double probability, long long answers) {
  return 1.0 - std::pow(1.0 - probability, 1.0 / static_cast<double>(answers));
}

bool chosen_for_verification(std::uint64_t seed, std::span<const double> genes, double share) {
  if (share <= 0) return false;
  if (share >= 1) return true;
  std::uint64_t h = 0xcbf29ce484222325ULL ^ (seed * 0x9E3779B97F4A7C15ULL);
  for (const double g : genes) {
    h = (h ^ bits(g)) * 0x100000001b3ULL;
    h ^= h >> 29;
  }
  return static_cast<double>(h >> 11) * 0x1.0p-53 < share;
}

bool comparable(const EvalResult& r) {
  return !(r.penalised && (r.reason == Reason::kTimeout || r.reason == Reason::kCrashed ||
                           r.reason == Reason::kLost));
}

bool same_answer(const EvalResult& a, const EvalResult& b) {
  return a.penalised == b.penalised && a.reason == b.reason && bits(a.fitness) == bits(b.fitness) &&
         a.simulated == b.simulated && bits(a.f_weight_n) == bits(b.f_weight_n) &&
         bits(a.f_hold_n) == bits(b.f_hold_n) && bits(a.f_support_n) == bits(b.f_support_n) &&
         bits(a.thesis_fitness) == bits(b.thesis_fitness) && a.steps == b.steps;
}

VerifyDecision decide(std::span<const EvalResult> answers) {
  VerifyDecision d;
  if (answers.size() < 2) return d;
  if (answers.size() == 2) {
    if (!comparable(answers[1]) || same_answer(answers[0], answers[1]))
      d.verdict = Verdict::kAccept;
    return d;
  }
  const EvalResult& third = answers[2];
  if (!comparable(third)) return d;
  if (same_answer(third, answers[0])) return {Verdict::kLiars, 0, {1}};
  if (same_answer(third, answers[1])) return {Verdict::kLiars, 1, {0}};
  return {Verdict::kLiars, 2, {0, 1}};
}

}  // namespace gripfarm
