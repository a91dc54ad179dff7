#include "coordinator/optimizers/drive.hpp"

#include <stdexcept>

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

// An optimiser that hands out `total` individuals in batches and then waits forever.
class StuckOptimizer final : public Optimizer {
 public:
  explicit StuckOptimizer(int total) : total_(total) {}
  std::vector<Individual> ask(std::size_t max_count) override {
    std::vector<Individual> out;
    while (out.size() < max_count && next_ < total_) out.push_back({std::uint64_t(next_++), {0.0}});
    return out;
  }
  void tell(std::uint64_t, double) override { ++told_; }
  bool done() const override { return false; }
  std::string stop_reason() const override { return ""; }
  double best_fitness() const override { return 0; }
  GeneVector best_genes() const override { return {}; }
  const std::vector<GenerationRecord>& history() const override { return history_; }
  std::vector<Individual> outstanding() const override { return {}; }
  void checkpoint(StateWriter&) const override {}
  void restore(StateReader&) override {}
  int told() const { return told_; }

 private:
  int total_;
  int next_{0};
  int told_{0};
  std::vector<GenerationRecord> history_;
};

TEST(Drive, TellsEverythingAskedInBatchesAndThrowsWhenTheOptimiserWaitsForever) {
  StuckOptimizer stuck(7);
  EXPECT_THROW(drive(
                   stuck, [](std::span<const double>) { return 1.0; }, 3),
               std::logic_error);
  EXPECT_EQ(stuck.told(), 7);
}

TEST(Drive, RunsARealOptimiserToCompletionAndCountsItsEvaluations) {
  GaOptions o;
  o.algorithm = "random";
  o.population_size = 10;
  o.max_evaluations = 35;
  o.fitness_limit = -1;
  auto optimizer = make_optimizer(o, Bounds{{0.0}, {1.0}}, 1);
  EXPECT_EQ(drive(
                *optimizer, [](std::span<const double> x) { return x[0]; }, 4),
            35);
  EXPECT_TRUE(optimizer->done());
}

}  // namespace
}  // namespace gripfarm
