// Every optimiser's checkpoint() / restore(): a state written mid-run (individuals outstanding,
// generations half told) and restored into a fresh instance continues bit for bit as the
// uninterrupted run does.

#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::rastrigin_of;

/// An algorithm name, or "cmaes_active" (cmaes with ga.active: its clipped-sample flags are state).
GaOptions options_for(const std::string& algorithm) {
  GaOptions o;
  o.algorithm = algorithm == "cmaes_active" ? "cmaes" : algorithm;
  o.active = algorithm == "cmaes_active";
  o.population_size = 10;
  o.elite_count = 2;
  o.generations = 30;
  o.lambda = 10;
  o.fitness_limit = -std::numeric_limits<double>::infinity();
  o.stall_generations = 1000;
  return o;
}

/// What a run handed out and learnt, as exact bit patterns.
struct Trace {
  std::vector<std::uint64_t> ids;
  std::vector<std::string> genes_bits;
  std::vector<std::string> history_bits;
  std::string best_bits;
};

std::string bits(const GeneVector& v) {
  std::string s(v.size() * sizeof(double), '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

std::string bits(double v) { return bits(GeneVector{v}); }

/// Asks 7 at a time and tells them in reverse ask order (so state holds half-told generations);
/// stops after `stop_after` asks (optimiser then still waits for the last batch) or at the end.
void drive(Optimizer& o, Trace& trace, int stop_after, std::vector<Individual>* pending) {
  for (int step = 0; !o.done(); ++step) {
    std::vector<Individual> asked = o.ask(7);
    if (asked.empty()) throw std::logic_error("nothing to ask although nothing is outstanding");
    for (const Individual& ind : asked) {
      trace.ids.push_back(ind.id);
      trace.genes_bits.push_back(bits(ind.genes));
    }
    if (step + 1 == stop_after) {
      *pending = asked;
      return;
    }
    for (auto it = asked.rbegin(); it != asked.rend(); ++it)
      o.tell(it->id, rastrigin_of(it->genes));
  }
}

void finish(Optimizer& o, Trace& trace) {
  for (const GenerationRecord& r : o.history()) {
    trace.history_bits.push_back(bits(r.best_fitness) + bits(r.mean_fitness) + bits(r.best_so_far) +
                                 bits(r.best_genes) + std::to_string(r.evaluations));
  }
  trace.best_bits = bits(o.best_fitness()) + bits(o.best_genes()) + o.stop_reason();
}

class Checkpoint : public ::testing::TestWithParam<std::string> {};

TEST_P(Checkpoint, ARestoredFreshInstanceContinuesBitForBitLikeTheUninterruptedRun) {
  const GaOptions options = options_for(GetParam());
  Trace reference;
  {
    auto o = make_optimizer(options, kCube, 42);
    drive(*o, reference, -1, nullptr);
    finish(*o, reference);
  }
  ASSERT_GT(reference.ids.size(), 100u);

  for (int stop_after : {1, 5, 12}) {
    Trace resumed;
    std::vector<Individual> pending;
    std::string state;
    {
      auto before = make_optimizer(options, kCube, 42);
      drive(*before, resumed, stop_after, &pending);
      StateWriter out;
      before->checkpoint(out);
      state = out.text();
    }  // the original is gone: only the text carries the state
    auto after = make_optimizer(options, kCube, 7);  // another seed: restore() must replace it all
    StateReader in(state);
    after->restore(in);
    in.finish();
    const std::vector<Individual> outstanding = after->outstanding();
    ASSERT_EQ(outstanding.size(), pending.size()) << "stop after " << stop_after;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      EXPECT_EQ(outstanding[i].id, pending[i].id);
      EXPECT_EQ(bits(outstanding[i].genes), bits(pending[i].genes));
    }
    for (auto it = pending.rbegin(); it != pending.rend(); ++it)
      after->tell(it->id, rastrigin_of(it->genes));
    drive(*after, resumed, -1, nullptr);
    finish(*after, resumed);
    EXPECT_EQ(resumed.ids, reference.ids) << "stop after " << stop_after;
    EXPECT_TRUE(resumed.genes_bits == reference.genes_bits) << "stop after " << stop_after;
    EXPECT_TRUE(resumed.history_bits == reference.history_bits) << "stop after " << stop_after;
    EXPECT_TRUE(resumed.best_bits == reference.best_bits) << "stop after " << stop_after;
  }
}

TEST_P(Checkpoint, AFinishedRunRestoresAsFinishedWithNothingOutstanding) {
  const GaOptions options = options_for(GetParam());
  auto done = make_optimizer(options, kCube, 42);
  Trace t;
  drive(*done, t, -1, nullptr);
  ASSERT_TRUE(done->done());
  StateWriter out;
  done->checkpoint(out);
  auto fresh = make_optimizer(options, kCube, 7);
  StateReader in(out.text());
  fresh->restore(in);
  in.finish();
  EXPECT_TRUE(fresh->done());
  EXPECT_EQ(fresh->stop_reason(), done->stop_reason());
  EXPECT_TRUE(fresh->outstanding().empty());
  EXPECT_TRUE(fresh->ask(5).empty());
  EXPECT_EQ(bits(fresh->best_fitness()), bits(done->best_fitness()));
  EXPECT_EQ(fresh->history().size(), done->history().size());
}

TEST_P(Checkpoint, ATruncatedOrAnotherAlgorithmsStateIsRefused) {
  const GaOptions options = options_for(GetParam());
  auto o = make_optimizer(options, kCube, 42);
  Trace t;
  std::vector<Individual> pending;
  drive(*o, t, 3, &pending);
  StateWriter out;
  o->checkpoint(out);
  const std::string state = out.text();
  {
    auto fresh = make_optimizer(options, kCube, 42);
    StateReader in(state.substr(0, state.size() / 2));
    EXPECT_THROW(
        {
          fresh->restore(in);
          in.finish();
        },
        std::runtime_error);
  }
  const std::string other = GetParam() == "steady_state" ? "ga" : "steady_state";
  auto wrong = make_optimizer(options_for(other), kCube, 42);
  StateReader in(state);
  EXPECT_THROW(wrong->restore(in), std::runtime_error);
}

INSTANTIATE_TEST_SUITE_P(EveryAlgorithm, Checkpoint,
                         ::testing::Values("ga", "ivakpour", "random", "steady_state", "cmaes",
                                           "cmaes_active", "cmaes_overlap"));

TEST(StateIo, DoublesRoundTripExactlyIncludingSignedZeroAndInfinities) {
  const GeneVector values{0.1,
                          -0.0,
                          0.0,
                          1e-310,
                          std::numeric_limits<double>::infinity(),
                          -std::numeric_limits<double>::max(),
                          5.12};
  StateWriter out;
  out.put(values);
  StateReader in(out.text());
  EXPECT_EQ(bits(in.get_vector()), bits(values));
  in.finish();
}

}  // namespace
}  // namespace gripfarm
