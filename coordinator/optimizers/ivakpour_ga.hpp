#pragma once
// "ivakpour": the thesis' real-coded GA after J. Ivakpour (MODEL.md §7).

#include <vector>

#include "coordinator/optimizers/generational_optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// Each generation after the first (population_size random genes in the initial range) holds:
/// the 2 best unchanged (not re-evaluated); 2 Gaussian mutants of roulette-selected parents with
/// sigma = width/10 shrunk by /1.05 per generation; 2 uniform-random newcomers, one fewer every
/// 10 generations; the rest blend-crossover children t·p1 + (1 − t)·p2, t ~ U(−0.25, 1.25), of
/// roulette-selected parents. Roulette weights are inverse fitness (maximised). Everything is
/// clipped to the bounds. Stops when the best improved by less than 1e-3 (relative) over 5
/// generations once at least 20 generations ran ("stall"), at `generations` ("generations"), or
/// when best ≤ fitness_limit ("fitness_limit"). Of the ga.* keys it reads population_size,
/// generations, fitness_limit and the initial range; the rest are fixed by the method.
class IvakpourGa final : public GenerationalOptimizer {
 public:
  /// How generation `generation` (0 = the random first one) of `population_size` is made up.
  struct Roles {
    int elites{0};
    int gaussian_mutants{0};
    int random_newcomers{0};
    int crossover_children{0};
  };
  /// The thesis' composition, cut from the back (children, newcomers, mutants) for populations
  /// too small to hold it all; at least one member is always new.
  static Roles roles(int generation, int population_size);

  /// Throws std::invalid_argument for invalid options or bounds.
  IvakpourGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed);

  static constexpr int kElites = 2;
  static constexpr int kGaussianMutants = 2;
  static constexpr int kRandomNewcomers = 2;     ///< in generations 1-9; one fewer every 10
  static constexpr double kInitialSigma = 0.1;   ///< fraction of each gene's width
  static constexpr double kSigmaDivisor = 1.05;  ///< per generation
  static constexpr int kStallWindow = 5;
  static constexpr double kStallTolerance = 1e-3;
  static constexpr int kMinGenerations = 20;

 private:
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;

  GaOptions options_;
  Bounds bounds_;
  Bounds init_;
  Engine engine_;
};

}  // namespace gripfarm
