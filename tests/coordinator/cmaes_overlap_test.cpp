// "cmaes_overlap": two generations out at a time, each sampled one update behind. The hand-out
// (the next generation before any result, never a third), the run being the same for any number
// of slots and any arrival order, no slot waiting while there are at most lambda of them, a
// restarted run ignoring the ended run's generation, checkpoints at any moment, the budget, and
// convergence on the sphere and Rosenbrock against the plain cmaes and the lag's theory.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "common/objectives.hpp"
#include "coordinator/optimizers/algorithms.hpp"
#include "coordinator/optimizers/cmaes.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "coordinator/optimizers/random_draws.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "tests/coordinator/cmaes_theory.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::kNoLimit;
constexpr auto kAll = std::numeric_limits<std::size_t>::max();

GaOptions overlap_options(long long budget, int lambda) {
  GaOptions o;
  o.algorithm = "cmaes_overlap";
  o.fitness_limit = kNoLimit;
  o.max_evaluations = budget;
  o.lambda = lambda;
  return o;
}

Cmaes make_overlap(const GaOptions& o, std::uint64_t seed) {
  return Cmaes(o, kCube, seed, Cmaes::Overlap::kLagOne);
}

std::string bits(const GeneVector& v) {
  std::string s(v.size() * sizeof(double), '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

/// What a farm run handed out, in order, and how long its slots waited.
struct FarmTrace {
  std::vector<std::uint64_t> ids;
  std::vector<std::string> genes_bits;
  std::string best_bits;
  double idle_slot_time{0};  ///< slot x time with nothing to do while designs were still to come
  double busy_slot_time{0};
};

/// A farm of `slots` slots in simulated time: every free slot asks for a design, each evaluation
/// takes an exponential time (mean 1, drawn from `timing_seed`; 1 exactly for timing_seed 0),
/// results are told as they finish (at equal times in hand-out order).
/// `checkpoint_every` > 0 replaces the optimiser by a fresh one restored from its checkpoint
/// after every that many results (`fresh` builds it with another seed).
FarmTrace run_farm(std::unique_ptr<Optimizer> optimizer, std::size_t slots,
                   std::uint64_t timing_seed, double (*f)(std::span<const double>),
                   long long budget, int checkpoint_every = 0,
                   std::unique_ptr<Optimizer> (*fresh)() = nullptr) {
  FarmTrace trace;
  Engine timing(timing_seed);
  std::multimap<double, Individual> running;  // by finishing time
  double now = 0;
  long long asked = 0, told = 0;
  while (!optimizer->done()) {
    if (running.size() < slots) {
      for (Individual& ind : optimizer->ask(slots - running.size())) {
        trace.ids.push_back(ind.id);
        trace.genes_bits.push_back(bits(ind.genes));
        ++asked;
        const double duration = timing_seed == 0 ? 1.0 : -std::log(1 - uniform01(timing));
        running.emplace(now + duration, std::move(ind));
      }
    }
    if (running.empty()) throw std::logic_error("nothing out and nothing to ask");
    const auto next = running.begin();
    const double span = next->first - now;
    trace.busy_slot_time += static_cast<double>(running.size()) * span;
    if (asked < budget) trace.idle_slot_time += static_cast<double>(slots - running.size()) * span;
    now = next->first;
    optimizer->tell(next->second.id, f(next->second.genes));
    running.erase(next);
    if (checkpoint_every > 0 && ++told % checkpoint_every == 0 && !optimizer->done()) {
      StateWriter out;
      optimizer->checkpoint(out);
      optimizer = fresh();
      StateReader in(out.text());
      optimizer->restore(in);
      in.finish();
    }
  }
  trace.best_bits = bits(GeneVector{optimizer->best_fitness()}) + bits(optimizer->best_genes()) +
                    optimizer->stop_reason();
  return trace;
}

std::unique_ptr<Optimizer> rastrigin_run() {
  GaOptions o = overlap_options(3000, 6);
  o.restarts = 3;
  o.stagnation_generations = 15;  // restarts within the budget, with generations out at them
  return std::make_unique<Cmaes>(o, kCube, 5, Cmaes::Overlap::kLagOne);
}

std::unique_ptr<Optimizer> rastrigin_run_other_seed() {
  GaOptions o = overlap_options(3000, 6);
  o.restarts = 3;
  o.stagnation_generations = 15;
  return std::make_unique<Cmaes>(o, kCube, 99, Cmaes::Overlap::kLagOne);
}

TEST(CmaesOverlap, TheTableBuildsItAsTheLagOneVariantFedLikeGenerations) {
  const Algorithm& a = algorithm_named("cmaes_overlap");
  EXPECT_EQ(a.supply, Supply::kOverlapping);
  EXPECT_EQ(a.budget, Budget::kEvaluations);
  EXPECT_NE(dynamic_cast<Cmaes*>(make_optimizer(overlap_options(100, 10), kCube, 1).get()),
            nullptr);
}

TEST(CmaesOverlap, HandsOutTheNextGenerationBeforeAnyResultButNeverAThird) {
  Cmaes cmaes = make_overlap(overlap_options(1000, 10), 1);
  const std::vector<Individual> first = cmaes.ask(kAll);
  ASSERT_EQ(first.size(), 20u);
  EXPECT_TRUE(cmaes.ask(kAll).empty());
  for (std::size_t k = 0; k + 1 < 10; ++k) cmaes.tell(first[k].id, 1.0 + k);
  EXPECT_TRUE(cmaes.ask(kAll).empty()) << "generation 0 is not complete";
  cmaes.tell(first[9].id, 1.0);
  EXPECT_EQ(cmaes.history().size(), 1u);
  const std::vector<Individual> third = cmaes.ask(kAll);
  ASSERT_EQ(third.size(), 10u);
  EXPECT_EQ(third.front().id, first.back().id + 1);
}

// Results are used one generation at a time in generation order: generation 1 complete before
// generation 0 waits for it, and then both are used at once.
TEST(CmaesOverlap, AGenerationCompleteBeforeTheOneBeforeItWaitsForIt) {
  Cmaes cmaes = make_overlap(overlap_options(1000, 10), 2);
  const std::vector<Individual> first = cmaes.ask(kAll);
  ASSERT_EQ(first.size(), 20u);
  const GeneVector mean_before = cmaes.mean();
  for (std::size_t k = 10; k < 20; ++k) cmaes.tell(first[k].id, sphere(first[k].genes));
  EXPECT_TRUE(cmaes.history().empty());
  EXPECT_EQ(cmaes.mean(), mean_before);
  EXPECT_EQ(cmaes.outstanding().size(), 10u);
  for (std::size_t k = 0; k < 10; ++k) cmaes.tell(first[k].id, sphere(first[k].genes));
  EXPECT_EQ(cmaes.history().size(), 2u);
  EXPECT_EQ(cmaes.generation_in_run(), 2);
  EXPECT_EQ(cmaes.ask(kAll).size(), 20u);
}

TEST(CmaesOverlap, TheRunIsTheSameForAnyNumberOfSlotsAndAnyArrivalOrder) {
  const FarmTrace reference = run_farm(rastrigin_run(), 1, 1, &rastrigin, 3000);
  ASSERT_EQ(reference.ids.size(), 3000u);
  const auto counted = rastrigin_run();
  drive(*counted, &rastrigin);
  EXPECT_GE(dynamic_cast<const Cmaes&>(*counted).restarts_done(), 2)
      << "the run should restart with generations out";
  for (const std::size_t slots : {2u, 3u, 4u, 16u, 64u}) {
    for (const std::uint64_t timing : {2u, 3u}) {
      const FarmTrace t = run_farm(rastrigin_run(), slots, timing, &rastrigin, 3000);
      EXPECT_EQ(t.ids, reference.ids) << slots << " slots";
      EXPECT_TRUE(t.genes_bits == reference.genes_bits) << slots << " slots";
      EXPECT_EQ(t.best_bits, reference.best_bits) << slots << " slots";
    }
  }
}

// The no-idling claim. With equal evaluation times every slot starts and ends together, so at
// each of those moments everything handed out is told: the oldest generation out then has some
// members not yet handed out (else it would be complete) and the next none, at least lambda + 1
// in all. So up to lambda + 1 slots never wait (until the budget is handed out); beyond 2 lambda
// slots some always do, as at most two generations are out. The plain cmaes waits whenever lambda
// is no multiple of the slots.
std::unique_ptr<Optimizer> sphere_run(const std::string& algorithm) {
  GaOptions o = overlap_options(2000, 10);
  o.algorithm = algorithm;
  o.restarts = 0;
  return make_optimizer(o, kCube, 4);
}

double idle_share(const FarmTrace& t) {
  return t.idle_slot_time / (t.idle_slot_time + t.busy_slot_time);
}

TEST(CmaesOverlap, WithEqualEvaluationTimesNoSlotEverWaitsWithUpToLambdaPlusOneSlots) {
  for (const std::size_t slots : {1u, 2u, 3u, 10u, 11u}) {
    const FarmTrace t = run_farm(sphere_run("cmaes_overlap"), slots, 0, &sphere, 2000);
    EXPECT_EQ(t.idle_slot_time, 0.0) << slots << " slots";
    EXPECT_GT(t.busy_slot_time, 0.0);
  }
  const FarmTrace more = run_farm(sphere_run("cmaes_overlap"), 21, 0, &sphere, 2000);
  EXPECT_GT(more.idle_slot_time, 0.0) << "21 slots, lambda 10: slots wait";
  EXPECT_EQ(run_farm(sphere_run("cmaes"), 2, 0, &sphere, 2000).idle_slot_time, 0.0);
  EXPECT_GT(run_farm(sphere_run("cmaes"), 3, 0, &sphere, 2000).idle_slot_time, 0.0);
}

// With exponential times a straggler of generation g can outlast all of g + 1: slots then wait,
// but far less than at the plain cmaes's barrier, where at every generation's end all slots but
// the straggler's wait; the fewer slots per lambda, the rarer (docs/optimizers.md has the shares).
TEST(CmaesOverlap, WithSpreadEvaluationTimesSlotsWaitFarLessThanAtTheBarrier) {
  for (const std::size_t slots : {2u, 4u, 8u, 16u}) {
    const double overlap = idle_share(run_farm(sphere_run("cmaes_overlap"), slots, 7, &sphere, 2000));
    const double plain = idle_share(run_farm(sphere_run("cmaes"), slots, 7, &sphere, 2000));
    std::printf("%zu slots: idle %.2f %% (plain cmaes %.2f %%)\n", slots, 100 * overlap,
                100 * plain);
    EXPECT_LT(overlap, slots <= 4 ? plain / 5 : plain) << slots << " slots";
  }
}

// A restart ends the run whose generation is still out: its results are recorded (history, best)
// but move nothing, and the restarted run samples its second generation only then.
TEST(CmaesOverlap, AGenerationOutWhenARestartBeginsUpdatesNothing) {
  GaOptions o = overlap_options(100000, 6);
  o.restarts = 1;
  o.stagnation_generations = 10;
  Cmaes cmaes = make_overlap(o, 3);
  std::vector<Individual> out = cmaes.ask(kAll);
  std::size_t next = 0;
  while (cmaes.restarts_done() == 0) {
    ASSERT_LT(next, out.size()) << "no restart";
    cmaes.tell(out[next].id, rastrigin(out[next].genes));
    if (++next == out.size()) {
      out = cmaes.ask(kAll);
      next = 0;
    }
  }
  ASSERT_EQ(cmaes.generation_in_run(), 0);
  const GeneVector mean = cmaes.mean();
  const double sigma = cmaes.sigma();
  const Eigen::MatrixXd c = cmaes.covariance();
  const std::size_t generations = cmaes.history().size();
  // Each ask took both generations out, so the rest of `out` is the ended run's second one.
  const std::vector<Individual> stale(out.begin() + static_cast<long>(next), out.end());
  ASSERT_EQ(stale.size(), 6u) << "the ended run's last generation (lambda 6) is out";
  EXPECT_EQ(cmaes.ask(kAll).size(), 12u) << "and the restarted run's first (12)";
  for (const Individual& ind : stale) cmaes.tell(ind.id, rastrigin(ind.genes));
  EXPECT_EQ(cmaes.history().size(), generations + 1);
  EXPECT_EQ(cmaes.mean(), mean);
  EXPECT_EQ(cmaes.sigma(), sigma);
  EXPECT_EQ(cmaes.covariance(), c);
  EXPECT_EQ(cmaes.generation_in_run(), 0);
  EXPECT_EQ(cmaes.ask(kAll).size(), 12u) << "the restarted run's second generation";
  EXPECT_EQ(cmaes.outstanding().size(), 24u);
}

// A checkpoint after every single result (so also with a generation complete before the one
// before it, and with the ended run's generation out after a restart), each restored into an
// optimiser made with another seed, continues exactly as the uninterrupted run.
TEST(CmaesOverlap, ACheckpointAfterAnyResultContinuesBitForBit) {
  const FarmTrace reference = run_farm(rastrigin_run(), 3, 4, &rastrigin, 3000);
  const FarmTrace resumed =
      run_farm(rastrigin_run(), 3, 4, &rastrigin, 3000, 1, &rastrigin_run_other_seed);
  EXPECT_EQ(resumed.ids, reference.ids);
  EXPECT_TRUE(resumed.genes_bits == reference.genes_bits);
  EXPECT_EQ(resumed.best_bits, reference.best_bits);
}

TEST(CmaesOverlap, AStateWithAGenerationTooManyOrOfThePlainCmaesIsRefused) {
  Cmaes overlap = make_overlap(overlap_options(1000, 10), 1);
  (void)overlap.ask(15);
  StateWriter out;
  overlap.checkpoint(out);
  GaOptions plain_options = overlap_options(1000, 10);
  plain_options.algorithm = "cmaes";
  Cmaes plain(plain_options, kCube, 1);
  StateReader plain_in(out.text());
  EXPECT_THROW(
      {
        plain.restore(plain_in);
        plain_in.finish();
      },
      std::runtime_error);
  StateWriter plain_out;
  Cmaes(plain_options, kCube, 1).checkpoint(plain_out);
  Cmaes fresh = make_overlap(overlap_options(1000, 10), 1);
  StateReader overlap_in(plain_out.text());
  EXPECT_THROW(
      {
        fresh.restore(overlap_in);
        overlap_in.finish();
      },
      std::runtime_error);
}

TEST(CmaesOverlap, StopsAtTheEvaluationBudgetCuttingTheLastGeneration) {
  Cmaes cmaes = make_overlap(overlap_options(95, 10), 1);
  EXPECT_EQ(drive(cmaes, &rastrigin), 95);
  EXPECT_EQ(cmaes.stop_reason(), "max_evaluations");
  ASSERT_EQ(cmaes.history().size(), 10u);
  EXPECT_EQ(cmaes.history()[8].evaluations, 90);
}

// The lag's theory: with c_m = 1 the new mean is the recombination of the generation just used,
// which was sampled around the mean before the latest update. So the even and the odd
// generations' means form two chains, each advancing one (mu/mu_w, lambda)-ES step per two
// generations: ln f falls at most by half the plain progress-rate bound per generation. The plain
// cmaes reaches 40 % of its bound; asked here: a line (R^2 > 0.98) with a slope between a sixth
// (half the plain test's third) and half of the bound (measured 0.12 of 0.44: 27 %).
TEST(CmaesOverlap, ConvergesLinearlyOnTheSphereAtMostAtHalfTheOptimalRate) {
  const double bound = test::sphere_log_f_rate_bound(CmaesParameters::make(8, 10), 8);
  double mean_slope = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    GaOptions o = overlap_options(10 * 400, 10);
    o.restarts = 0;
    o.tol_x = 0;
    o.tol_fun = 0;
    Cmaes cmaes = make_overlap(o, seed);
    std::vector<double> log_f;
    while (cmaes.history().size() < 380) {
      for (const Individual& ind : cmaes.ask(kAll)) {
        const std::size_t before = cmaes.history().size();
        cmaes.tell(ind.id, sphere(ind.genes));
        if (cmaes.history().size() > before && before >= 60 && log_f.size() < 300)
          log_f.push_back(std::log(sphere(cmaes.mean())));
      }
    }
    const auto [slope, r2] = test::fit_line(log_f);
    EXPECT_GT(r2, 0.98) << "seed " << seed;
    mean_slope += -slope / 5;
  }
  EXPECT_GT(mean_slope, bound / 6);
  EXPECT_LT(mean_slope, bound / 2);
}

// Evaluations until the best is below 1e-10, summed over seeds 1-5, lambda 10.
long long evaluations_to_reach(const std::string& algorithm, double (*f)(std::span<const double>)) {
  long long total = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    GaOptions o = overlap_options(200000, 10);
    o.algorithm = algorithm;
    const auto optimizer = make_optimizer(o, kCube, seed);
    while (optimizer->best_fitness() > 1e-10 && !optimizer->done()) {
      for (const Individual& ind : optimizer->ask(kAll)) {
        optimizer->tell(ind.id, f(ind.genes));
        ++total;
      }
    }
    EXPECT_FALSE(optimizer->done()) << algorithm << " seed " << seed;
  }
  return total;
}

// The sphere and Rosenbrock's valley (optimum at (1, ..., 1)) are reached. The lag costs at most
// the two chains' factor 2 over the plain cmaes where progress is steady, and the same results
// told one update later cannot be cheaper: asked, more than the plain cmaes's evaluations and
// less than 2.5 times them (measured: 1.39 on the sphere, 2.11 on Rosenbrock, whose valley needs
// the covariance learnt, which the lag slows too).
TEST(CmaesOverlap, ReachesTheSphereAndRosenbrockOptimaInAtMostAboutTwiceThePlainEvaluations) {
  for (const auto& [name, f] : {std::pair{"sphere", &sphere}, std::pair{"rosenbrock", &rosenbrock}}) {
    const long long plain = evaluations_to_reach("cmaes", f);
    const long long overlap = evaluations_to_reach("cmaes_overlap", f);
    std::printf("%s: plain %lld, overlap %lld evaluations (%.2f)\n", name, plain, overlap,
                static_cast<double>(overlap) / static_cast<double>(plain));
    EXPECT_GT(overlap, plain) << name;
    EXPECT_LT(overlap, 2.5 * static_cast<double>(plain)) << name;
  }
}

}  // namespace
}  // namespace gripfarm
