#include "coordinator/optimizers/cmaes.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/gene_bounds.hpp"
#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

CmaesParameters CmaesParameters::make(int n, int lambda, bool active) {
  CmaesParameters p;
  const double dn = n;
  p.lambda = lambda > 0 ? lambda : 4 + static_cast<int>(std::floor(3 * std::log(dn)));
  p.mu = p.lambda / 2;
  double sum = 0;
  for (int i = 1; i <= p.mu; ++i) {
    p.weights.push_back(std::log((p.lambda + 1) / 2.0) - std::log(static_cast<double>(i)));
    sum += p.weights.back();
  }
  double sum_sq = 0;
  for (double& w : p.weights) {
    w /= sum;
    sum_sq += w * w;
  }
  p.mu_eff = 1 / sum_sq;
  p.c_sigma = (p.mu_eff + 2) / (dn + p.mu_eff + 5);
  p.d_sigma = 1 + 2 * std::max(0.0, std::sqrt((p.mu_eff - 1) / (dn + 1)) - 1) + p.c_sigma;
  p.c_c = (4 + p.mu_eff / dn) / (dn + 4 + 2 * p.mu_eff / dn);
  p.c_1 = 2 / ((dn + 1.3) * (dn + 1.3) + p.mu_eff);
  p.c_mu =
      std::min(1 - p.c_1, 2 * (p.mu_eff - 2 + 1 / p.mu_eff) / ((dn + 2) * (dn + 2) + p.mu_eff));
  p.chi_n = std::sqrt(dn) * (1 - 1 / (4 * dn) + 1 / (21 * dn * dn));
  if (!active) return p;
  // Ranks mu+1..lambda: w'_i = ln((lambda + 1) / 2) - ln i <= 0, scaled so that they sum to
  // -min(1 + c_1 / c_mu, 1 + 2 mu_eff- / (mu_eff + 2), (1 - c_1 - c_mu) / (n c_mu)).
  double neg_sum = 0, neg_sq = 0;
  for (int i = p.mu + 1; i <= p.lambda; ++i) {
    p.negative_weights.push_back(std::log((p.lambda + 1) / 2.0) - std::log(static_cast<double>(i)));
    neg_sum -= p.negative_weights.back();
    neg_sq += p.negative_weights.back() * p.negative_weights.back();
  }
  if (neg_sum <= 0) {
    p.negative_weights.clear();
    return p;
  }
  const double mu_eff_neg = neg_sum * neg_sum / neg_sq;
  const double alpha = std::min({1 + p.c_1 / p.c_mu, 1 + 2 * mu_eff_neg / (p.mu_eff + 2),
                                 (1 - p.c_1 - p.c_mu) / (dn * p.c_mu)});
  for (double& w : p.negative_weights) w *= alpha / neg_sum;
  return p;
}

double CmaesParameters::weight_sum() const {
  double s = 0;
  for (double w : weights) s += w;
  for (double w : negative_weights) s += w;
  return s;
}

int default_cmaes_lambda(int n, long long budget) {
  const int tutorial = CmaesParameters::make(n, 0).lambda;
  constexpr long long kLargest = 1000000;  // the ga.lambda key's own upper bound
  return static_cast<int>(std::clamp<long long>(budget / kBudgetGenerations, tutorial, kLargest));
}

Cmaes::Cmaes(const GaOptions& options, const Bounds& bounds, std::uint64_t seed,
             Overlap overlap)
    : options_(options),
      bounds_(bounds),
      budget_(options.max_evaluations > 0
                  ? options.max_evaluations
                  : static_cast<long long>(options.population_size) * options.generations),
      engine_(seed),
      n_(static_cast<int>(bounds.lower.size())),
      overlap_(overlap) {
  check_ga_options(options);
  check_bounds(bounds);
  const Bounds range = initial_range(options_, bounds);
  scale_.resize(n_);
  lower_.resize(n_);
  upper_.resize(n_);
  init_lower_.resize(n_);
  init_upper_.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const double width = bounds.upper[i] - bounds.lower[i];
    scale_[i] = width > 0 ? width : 1;
    lower_[i] = bounds.lower[i] / scale_[i];
    upper_[i] = bounds.upper[i] / scale_[i];
    init_lower_[i] = range.lower[i] / scale_[i];
    init_upper_[i] = range.upper[i] / scale_[i];
  }
  start_run(options_.lambda > 0 ? options_.lambda : default_cmaes_lambda(n_, budget_));
}

GeneVector Cmaes::to_genes(const Eigen::VectorXd& u) const {
  GeneVector genes(n_);
  for (int i = 0; i < n_; ++i) {
    genes[i] = scale_[i] * u[i];
  }
  clip_into(genes, bounds_);  // rounding only: u is inside the scaled bounds
  return genes;
}

GeneVector Cmaes::mean() const { return to_genes(mean_); }

void Cmaes::start_run(int lambda) {
  p_ = CmaesParameters::make(n_, lambda, options_.active);
  mean_.resize(n_);
  for (int i = 0; i < n_; ++i) mean_[i] = uniform(engine_, init_lower_[i], init_upper_[i]);
  sigma_ = options_.sigma0;
  c_ = Eigen::MatrixXd::Identity(n_, n_);
  b_ = Eigen::MatrixXd::Identity(n_, n_);
  d_ = Eigen::VectorXd::Ones(n_);
  p_sigma_ = Eigen::VectorXd::Zero(n_);
  p_c_ = Eigen::VectorXd::Zero(n_);
  generation_ = 0;
  recent_best_.clear();
  run_best_ = std::numeric_limits<double>::infinity();
  run_best_generation_ = 0;
  sample_ahead();
}

void Cmaes::sample_ahead() {
  const std::size_t depth = overlap_ == Overlap::kLagOne ? 2 : 1;
  do {
    if (!sample_generation()) return;
  } while (sampled_.size() < depth);
}

bool Cmaes::sample_generation() {
  const long long size = std::min<long long>(p_.lambda, budget_ - evaluations() - untold());
  if (size <= 0) return false;  // the budget is out with the generations still out
  Sampled sampled;
  std::vector<GeneVector> fresh;
  Eigen::VectorXd z(n_);
  for (long long k = 0; k < size; ++k) {
    Eigen::VectorXd u;
    for (int attempt = 0; attempt <= kResamples; ++attempt) {
      for (int i = 0; i < n_; ++i) z[i] = standard_normal(engine_);
      u = mean_ + sigma_ * (b_ * d_.cwiseProduct(z));
      if ((u.array() >= lower_.array()).all() && (u.array() <= upper_.array()).all()) break;
    }
    const Eigen::VectorXd drawn = u;
    u = u.cwiseMax(lower_).cwiseMin(upper_);  // repair after kResamples redraws: clip onto them
    sampled.clipped.push_back(u != drawn);
    fresh.push_back(to_genes(u));
    sampled.points.push_back(std::move(u));
  }
  sampled_.push_back(std::move(sampled));
  begin_generation({}, std::move(fresh));
  return true;
}

void Cmaes::update(const std::vector<Scored>& population, const Sampled& sampled) {
  const int lambda = static_cast<int>(population.size());
  std::vector<int> order(lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return population[a].fitness < population[b].fitness; });

  const Eigen::MatrixXd c_inv_sqrt = b_ * d_.cwiseInverse().asDiagonal() * b_.transpose();
  // Injected solutions' longest step in C's metric (Hansen 2011, eq. 4).
  const double injection_limit = std::sqrt(double(n_)) + 2.0 * n_ / (n_ + 2);
  std::vector<Eigen::VectorXd> y(p_.mu);
  Eigen::VectorXd y_w = Eigen::VectorXd::Zero(n_);
  for (int i = 0; i < p_.mu; ++i) {
    y[i] = (sampled.points[order[i]] - mean_) / sigma_;
    if (overlap_ == Overlap::kLagOne) {
      const double length = (c_inv_sqrt * y[i]).norm();
      if (length > injection_limit) y[i] *= injection_limit / length;
    }
    y_w += p_.weights[i] * y[i];
  }
  const Eigen::VectorXd mean_old = mean_;
  mean_ += sigma_ * y_w;  // c_m = 1

  p_sigma_ = (1 - p_.c_sigma) * p_sigma_ +
             std::sqrt(p_.c_sigma * (2 - p_.c_sigma) * p_.mu_eff) * (c_inv_sqrt * y_w);
  const double ps_norm = p_sigma_.norm();
  const double n = n_;
  const double h_sigma =
      ps_norm / std::sqrt(1 - std::pow(1 - p_.c_sigma, 2.0 * (generation_ + 1))) <
              (1.4 + 2 / (n + 1)) * p_.chi_n
          ? 1.0
          : 0.0;
  p_c_ = (1 - p_.c_c) * p_c_ + h_sigma * std::sqrt(p_.c_c * (2 - p_.c_c) * p_.mu_eff) * y_w;
  const double delta_h = (1 - h_sigma) * p_.c_c * (2 - p_.c_c);

  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n_, n_);
  for (int i = 0; i < p_.mu; ++i) rank_mu += p_.weights[i] * y[i] * y[i].transpose();
  // Active update: the worse ranks' directions shrink C, each weight rescaled by
  // n / ||C^(-1/2) y||^2 (the old C) so that a long step cannot make C indefinite. A clipped
  // sample is not a draw from N(m, sigma^2 C): shrinking C along it would collapse C onto the
  // bound's face (and blow sigma up through C^(-1/2)), so clipped samples get no negative weight.
  for (std::size_t j = 0; j < p_.negative_weights.size(); ++j) {
    const int rank = p_.mu + static_cast<int>(j);
    if (rank >= lambda) break;
    if (sampled.clipped[order[rank]]) continue;
    const Eigen::VectorXd y_neg = (sampled.points[order[rank]] - mean_old) / sigma_;
    const double norm_sq = (c_inv_sqrt * y_neg).squaredNorm();
    if (norm_sq > 0) rank_mu += p_.negative_weights[j] * (n / norm_sq) * y_neg * y_neg.transpose();
  }
  c_ = (1 + p_.c_1 * delta_h - p_.c_1 - p_.c_mu * p_.weight_sum()) * c_ +
       p_.c_1 * p_c_ * p_c_.transpose() + p_.c_mu * rank_mu;
  sigma_ *= std::exp((p_.c_sigma / p_.d_sigma) * (ps_norm / p_.chi_n - 1));

  c_ = (c_ + c_.transpose()) / 2;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(c_);
  b_ = eigen.eigenvectors();
  d_ = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
}

std::string Cmaes::restart_criterion(const std::vector<Scored>& population) const {
  const double n = n_;
  if (!std::isfinite(sigma_) || !d_.allFinite() || d_.minCoeff() <= 0) return "condition";
  bool small = true;
  for (int i = 0; i < n_; ++i) {
    small = small && sigma_ * std::max(std::abs(p_c_[i]), std::sqrt(c_(i, i))) < options_.tol_x;
  }
  if (small) return "tol_x";
  const auto history = static_cast<std::size_t>(10 + std::ceil(30 * n / p_.lambda));
  if (recent_best_.size() >= history) {
    auto [lo, hi] =
        std::minmax_element(recent_best_.end() - static_cast<long>(history), recent_best_.end());
    double low = *lo, high = *hi;
    for (const Scored& s : population) {
      low = std::min(low, s.fitness);
      high = std::max(high, s.fitness);
    }
    if (high - low < options_.tol_fun) return "tol_fun";
  }
  const double ratio = d_.maxCoeff() / d_.minCoeff();
  if (ratio * ratio > options_.max_condition) return "condition";
  const int stagnation = options_.stagnation_generations > 0
                             ? options_.stagnation_generations
                             : 120 + static_cast<int>(std::ceil(30 * n / p_.lambda));
  if (generation_ - run_best_generation_ >= stagnation) return "stagnation";
  return "";
}

void Cmaes::complete_generation(std::vector<Scored> population) {
  if (history().back().best_so_far <= options_.fitness_limit) return stop("fitness_limit");
  if (evaluations() >= budget_) return stop("max_evaluations");

  const Sampled completed = std::move(sampled_.front());
  sampled_.pop_front();
  if (completed.stale) return sample_ahead();  // the ended run's: nothing to learn from
  update(population, completed);
  ++generation_;
  const double best = history().back().best_fitness;
  recent_best_.push_back(best);
  if (best < run_best_) {
    run_best_ = best;
    run_best_generation_ = generation_;
  }
  if (const std::string reason = restart_criterion(population); !reason.empty()) {
    last_restart_reason_ = reason;
    if (restarts_done_ >= options_.restarts) return stop("stall");
    ++restarts_done_;
    for (Sampled& out : sampled_) out.stale = true;
    return start_run(2 * p_.lambda);
  }
  sample_ahead();
}

namespace {

void put_matrix(StateWriter& out, const Eigen::MatrixXd& m) {
  out.put_int(m.rows());
  out.put_int(m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) out.put(m.data()[i]);
}

Eigen::MatrixXd get_matrix(StateReader& in, int n) {
  const long long rows = in.get_int(), cols = in.get_int();
  if (rows != n || cols != n)
    throw std::runtime_error("optimiser state: cmaes matrix of another dimension");
  Eigen::MatrixXd m(n, n);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = in.get_double();
  return m;
}

void put_vector(StateWriter& out, const Eigen::VectorXd& v) {
  out.put(std::vector<double>(v.data(), v.data() + v.size()));
}

Eigen::VectorXd get_vector(StateReader& in, int n) {
  const std::vector<double> v = in.get_vector();
  if (static_cast<int>(v.size()) != n)
    throw std::runtime_error("optimiser state: cmaes vector of another dimension");
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
}

}  // namespace

void Cmaes::put_sampled(StateWriter& out, const Sampled& sampled) const {
  out.put_uint(sampled.points.size());
  for (const auto& u : sampled.points) put_vector(out, u);
  for (const bool clipped : sampled.clipped) out.put_uint(clipped ? 1 : 0);
}

Cmaes::Sampled Cmaes::get_sampled(StateReader& in) const {
  Sampled sampled;
  sampled.points.resize(in.get_size());
  for (auto& u : sampled.points) u = get_vector(in, n_);
  sampled.clipped.assign(sampled.points.size(), false);
  for (std::size_t k = 0; k < sampled.clipped.size(); ++k) sampled.clipped[k] = in.get_uint() != 0;
  return sampled;
}

void Cmaes::checkpoint_state(StateWriter& out) const {
  out.tag("cmaes");
  out.put(engine_);
  out.put_int(p_.lambda);
  put_vector(out, mean_);
  put_vector(out, p_sigma_);
  put_vector(out, p_c_);
  out.put(sigma_);
  put_matrix(out, c_);
  put_matrix(out, b_);
  put_vector(out, d_);
  out.put_int(generation_);
  put_sampled(out, sampled_.empty() ? Sampled{} : sampled_.front());
  out.put(recent_best_);
  out.put(run_best_);
  out.put_int(run_best_generation_);
  out.put_int(restarts_done_);
  out.put_string(last_restart_reason_);
  if (overlap_ == Overlap::kNone) return;
  out.put_uint(sampled_.size());
  for (std::size_t k = 1; k < sampled_.size(); ++k) put_sampled(out, sampled_[k]);
  for (const Sampled& sampled : sampled_) out.put_bool(sampled.stale);
}

void Cmaes::restore_state(StateReader& in) {
  in.tag("cmaes");
  in.get(engine_);
  const long long lambda = in.get_int();
  if (lambda < 2 || lambda > (1LL << 30))
    throw std::runtime_error("optimiser state: cmaes lambda out of range");
  p_ = CmaesParameters::make(n_, static_cast<int>(lambda), options_.active);
  mean_ = get_vector(in, n_);
  p_sigma_ = get_vector(in, n_);
  p_c_ = get_vector(in, n_);
  sigma_ = in.get_double();
  c_ = get_matrix(in, n_);
  b_ = get_matrix(in, n_);
  d_ = get_vector(in, n_);
  generation_ = static_cast<int>(in.get_int());
  sampled_.clear();
  if (Sampled oldest = get_sampled(in); !oldest.points.empty()) sampled_.push_back(oldest);
  recent_best_ = in.get_vector();
  run_best_ = in.get_double();
  run_best_generation_ = static_cast<int>(in.get_int());
  restarts_done_ = static_cast<int>(in.get_int());
  last_restart_reason_ = in.get_string();
  if (overlap_ == Overlap::kNone) return;
  const std::size_t out = in.get_size();
  if (out > 2 || out != sampled_.size() + (out > 1 ? 1 : 0))
    throw std::runtime_error("optimiser state: cmaes_overlap generations out of range");
  if (out > 1) sampled_.push_back(get_sampled(in));
  for (Sampled& sampled : sampled_) sampled.stale = in.get_bool();
}

}  // namespace gripfarm
