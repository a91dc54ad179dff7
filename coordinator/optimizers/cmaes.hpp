#pragma once
// "cmaes": the (mu/mu_w, lambda)-CMA-ES with Hansen's tutorial defaults (N. Hansen, "The CMA
// Evolution Strategy: A Tutorial", arXiv:1604.00772) and IPOP restarts (Auger & Hansen 2005:
// each restart doubles lambda). Works in coordinates scaled by the bounds' widths (u = x / width,
// so every gene spans 1; not shifted, so that points near x = 0 keep their full floating-point
// precision); docs/optimizers.md describes every choice.
//
// "cmaes_overlap" is the same strategy with two generations out at a time, so that no slot idles
// while a generation's last results come in: generation g + 1 is sampled from the distribution
// updated with generations up to g - 1 ("lag 1"). Updates still happen in generation order, one
// per generation, so its run is the same for any number of workers and any arrival order.

#include <Eigen/Dense>
#include <deque>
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
///
/// With Overlap::kLagOne two generations are out at once: each completed generation is used for
/// one update (in generation order) and the next generation is sampled from the result, behind
/// the one still out. Its samples, drawn from the distribution before the latest update, enter
/// it as injected solutions (N. Hansen, "Injecting External Solutions Into CMA-ES", 2011): each
/// y = (x - m) / sigma is shortened to at most sqrt(n) + 2n / (n + 2) in C's metric. A generation
/// out when a restart begins (sampled by the ended run) is evaluated and recorded but updates
/// nothing; the restarted run samples its second generation when it completes.
class Cmaes final : public GenerationalOptimizer {
 public:
  static constexpr int kResamples = 10;
  enum class Overlap {
    kNone,    ///< "cmaes": one generation out at a time
    kLagOne,  ///< "cmaes_overlap": two out, sampled one update behind
  };

  /// Throws std::invalid_argument for invalid options or bounds.
  Cmaes(const GaOptions& options, const Bounds& bounds, std::uint64_t seed,
        Overlap overlap = Overlap::kNone);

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
  /// One generation's points as sampled, normalised, in id order.
  struct Sampled {
    std::vector<Eigen::VectorXd> points;
    std::vector<bool> clipped;  ///< points[k] was clipped onto the bounds
    bool stale{false};          ///< sampled by a run a restart has ended since
  };

  bool asks_ahead() const override { return overlap_ == Overlap::kLagOne; }
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;
  void start_run(int lambda);
  /// Samples generations until as many are out as the overlap keeps (at least one).
  void sample_ahead();
  /// Samples one generation behind those out, cut to the budget left; false if none is left.
  bool sample_generation();
  void update(const std::vector<Scored>& population, const Sampled& sampled);
  void put_sampled(StateWriter& out, const Sampled& sampled) const;
  Sampled get_sampled(StateReader& in) const;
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
  Overlap overlap_;

  CmaesParameters p_;
  Eigen::VectorXd mean_, p_sigma_, p_c_;
  double sigma_{0};
  Eigen::MatrixXd c_, b_;  ///< covariance and its eigenvectors (columns)
  Eigen::VectorXd d_;      ///< square roots of C's eigenvalues
  int generation_{0};
  std::deque<Sampled> sampled_;  ///< the generations out, oldest first
  std::vector<double> recent_best_;       ///< best fitness per generation of this run
  double run_best_{0};
  int run_best_generation_{0};
  int restarts_done_{0};
  std::string last_restart_reason_;
};

}  // namespace gripfarm
