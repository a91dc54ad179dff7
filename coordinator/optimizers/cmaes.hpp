#pragma once
// "cmaes": the (mu/mu_w, lambda)-CMA-ES with Hansen's tutorial defaults (N. Hansen, "The CMA
// Evolution Strategy: A Tutorial", arXiv:1604.00772) and IPOP restarts (Auger & Hansen 2005:
// each restart doubles lambda). Works in coordinates scaled by the bounds' widths (u = x / width,
// so every gene spans 1; not shifted, so that points near x = 0 keep their full floating-point
// precision); docs/optimizers.md describes every choice.

#include <Eigen/Dense>
#include <vector>

#include "coordinator/optimizers/generational_optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// The strategy parameters of one (re)start for dimension n and population lambda.
struct CmaesParameters {
  int lambda{0};
  int mu{0};
  std::vector<double> weights;  ///< mu positive weights, summing to 1
  /// Active CMA-ES: lambda - mu weights <= 0 for ranks mu+1..lambda (tutorial eq. 53), summing
  /// to -min(alpha_mu-, alpha_mu_eff-, alpha_posdef-); empty when not active.
  std::vector<double> negative_weights;
  double mu_eff{0};
  double c_sigma{0}, d_sigma{0}, c_c{0}, c_1{0}, c_mu{0};
  double chi_n{0};  ///< E||N(0, I)||, approximated as sqrt(n) (1 - 1/(4n) + 1/(21 n^2))

  /// lambda = 0 takes the tutorial's default 4 + floor(3 ln n).
  static CmaesParameters make(int n, int lambda, bool active = false);
  /// Sum of all weights, positive and negative (the covariance's decay uses it).
  double weight_sum() const;
};

/// The first run's population when ga.lambda = 0: the tutorial's 4 + floor(3 ln n), or more when
/// the budget allows a run of kBudgetGenerations at a larger population (docs/optimizers.md:
/// starting IPOP at 10 spends a 20,000-evaluation budget on small runs that multimodal problems
/// trap; a unimodal one converges either way).
int default_cmaes_lambda(int n, long long budget);
inline constexpr long long kBudgetGenerations = 125;

/// One generation = lambda samples m + sigma B D z (z ~ N(0, I) by random_draws.hpp, n draws per
/// sample); a sample leaving the (scaled) bounds is redrawn up to kResamples times, then clipped
/// onto the bounds (the clipped point is what is evaluated and what enters the update). Budget:
/// max_evaluations, or population_size * generations when 0 (the last generation cut to it).
class Cmaes final : public GenerationalOptimizer {
 public:
  static constexpr int kResamples = 10;

  /// Throws std::invalid_argument for invalid options or bounds.
  Cmaes(const GaOptions& options, const Bounds& bounds, std::uint64_t seed);

  // The state, for tests: mean in genes; sigma, covariance and paths in scaled coordinates.
  GeneVector mean() const;
  double sigma() const { return sigma_; }
  const Eigen::MatrixXd& covariance() const { return c_; }
  const CmaesParameters& parameters() const { return p_; }
  int restarts_done() const { return restarts_done_; }
  /// Generations completed since the current (re)start.
  int generation_in_run() const { return generation_; }
  /// Why the last (re)start ended: "tol_x", "tol_fun", "condition", "stagnation" ("" if none).
  const std::string& last_restart_reason() const { return last_restart_reason_; }

 private:
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;
  void start_run(int lambda);
  void sample_generation();
  void update(const std::vector<Scored>& population);
  std::string restart_criterion(const std::vector<Scored>& population) const;
  GeneVector to_genes(const Eigen::VectorXd& u) const;

  GaOptions options_;
  Bounds bounds_;
  Eigen::VectorXd scale_;                    ///< bound widths (1 for a zero width)
  Eigen::VectorXd lower_, upper_;            ///< bounds, scaled
  Eigen::VectorXd init_lower_, init_upper_;  ///< initial range, scaled
  long long budget_;
  Engine engine_;
  int n_;

  CmaesParameters p_;
  Eigen::VectorXd mean_, p_sigma_, p_c_;
  double sigma_{0};
  Eigen::MatrixXd c_, b_;  ///< covariance and its eigenvectors (columns)
  Eigen::VectorXd d_;      ///< square roots of C's eigenvalues
  int generation_{0};
  std::vector<Eigen::VectorXd> samples_;  ///< this generation's points, normalised, in id order
  std::vector<bool> clipped_;             ///< samples_[k] was clipped onto the bounds
  std::vector<double> recent_best_;       ///< best fitness per generation of this run
  double run_best_{0};
  int run_best_generation_{0};
  int restarts_done_{0};
  std::string last_restart_reason_;
};

}  // namespace gripfarm
