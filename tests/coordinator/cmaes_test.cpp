// "cmaes": the first generation against the tutorial's formulas by hand, the sphere's linear
// convergence against the (mu/mu_w, lambda)-ES progress rate, the covariance learnt on an
// ellipsoid of condition 1e6, bounds, and IPOP's doubling population.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "common/objectives.hpp"
#include "coordinator/optimizers/cmaes.hpp"
#include "coordinator/optimizers/drive.hpp"
#include "coordinator/optimizers/random_draws.hpp"
#include "tests/coordinator/cmaes_theory.hpp"
#include "tests/coordinator/optimizer_test_support.hpp"

namespace gripfarm {
namespace {

using test::kCube;
using test::kNoLimit;

GaOptions cmaes_options(long long budget) {
  GaOptions o;
  o.algorithm = "cmaes";
  o.fitness_limit = kNoLimit;
  o.max_evaluations = budget;
  return o;
}

// Asks one generation and tells it with `f`; returns the individuals asked.
std::vector<Individual> one_generation(Cmaes& cmaes, double (*f)(std::span<const double>)) {
  std::vector<Individual> asked = cmaes.ask(std::numeric_limits<std::size_t>::max());
  for (const Individual& ind : asked) cmaes.tell(ind.id, f(ind.genes));
  return asked;
}

TEST(Cmaes, TutorialDefaultsForEightGenes) {
  const CmaesParameters p = CmaesParameters::make(8, 0);
  EXPECT_EQ(p.lambda, 10);  // 4 + floor(3 ln 8) = 4 + floor(6.24)
  EXPECT_EQ(p.mu, 5);
  // w'_i = ln(5.5) - ln(i): 1.7047, 1.0116, 0.6061, 0.3185, 0.0953; sum 3.7362.
  EXPECT_NEAR(p.weights[0], 1.70475 / 3.73618, 1e-5);
  EXPECT_NEAR(p.weights[4], 0.09531 / 3.73618, 1e-5);
  EXPECT_NEAR(p.mu_eff, 3.1672, 1e-4);
  EXPECT_NEAR(p.c_sigma, (3.1672 + 2) / (8 + 3.1672 + 5), 1e-5);
  EXPECT_NEAR(p.d_sigma, 1 + p.c_sigma, 1e-12);  // sqrt((mu_eff - 1) / 9) < 1
  EXPECT_NEAR(p.c_c, (4 + 3.1672 / 8) / (8 + 4 + 2 * 3.1672 / 8), 1e-5);
  EXPECT_NEAR(p.c_1, 2 / (9.3 * 9.3 + 3.1672), 1e-6);
  EXPECT_NEAR(p.c_mu, 2 * (3.1672 - 2 + 1 / 3.1672) / (100 + 3.1672), 1e-5);
  EXPECT_NEAR(p.chi_n, std::sqrt(8.0) * (1 - 1 / 32.0 + 1 / (21 * 64.0)), 1e-12);
  // The exact E||N(0, I_8)|| = sqrt(2) Gamma(4.5) / Gamma(4) = 2.7416.
  EXPECT_NEAR(p.chi_n, std::sqrt(2.0) * std::tgamma(4.5) / std::tgamma(4.0), 1e-3);
}

// The first generation's mean, step size and covariance from the formulas, with the draws
// replayed from the same engine: n uniforms for the mean, then n normals per sample.
// With ga.active the worse half's directions enter C with negative weights (tutorial eq. 53), each
// rescaled by n / ||C^(-1/2) y||^2 (= n / ||z||^2 while C = I).
void check_first_generation_by_hand(bool active) {
  SCOPED_TRACE(active ? "active" : "positive weights only");
  constexpr std::uint64_t kSeed = 42;
  GaOptions o = cmaes_options(1000);
  o.active = active;
  o.init_lower = GeneVector(8, 1.0);  // the mean starts at 1.0 on every gene
  o.init_upper = GeneVector(8, 1.0);
  o.sigma0 = 0.01;  // 0.1024 in genes: no sample leaves the cube, none is redrawn
  Cmaes cmaes(o, kCube, kSeed);
  const std::vector<Individual> asked = one_generation(cmaes, &sphere);
  ASSERT_EQ(asked.size(), 10u);

  const int n = 8, lambda = 10, mu = 5;
  const double width = 10.24, m0 = 1.0 / width, sigma = 0.01;
  Engine engine(kSeed);
  for (int i = 0; i < n; ++i) uniform01(engine);
  std::vector<Eigen::VectorXd> z(lambda, Eigen::VectorXd(n));
  std::vector<double> f(lambda);
  for (int k = 0; k < lambda; ++k) {
    for (int i = 0; i < n; ++i) {
      z[k][i] = standard_normal(engine);
      EXPECT_NEAR(asked[k].genes[i], width * (m0 + sigma * z[k][i]), 1e-12);
    }
    f[k] = sphere(asked[k].genes);
  }
  std::vector<int> order(lambda);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });

  double w[mu], sum = 0, sum_sq = 0;
  for (int i = 0; i < mu; ++i) sum += w[i] = std::log(5.5) - std::log(i + 1.0);
  for (double& wi : w) {
    wi /= sum;
    sum_sq += wi * wi;
  }
  const double mu_eff = 1 / sum_sq;
  const double cs = (mu_eff + 2) / (n + mu_eff + 5), ds = 1 + cs;
  const double cc = (4 + mu_eff / n) / (n + 4 + 2 * mu_eff / n);
  const double c1 = 2 / ((n + 1.3) * (n + 1.3) + mu_eff);
  const double cmu = 2 * (mu_eff - 2 + 1 / mu_eff) / ((n + 2) * (n + 2) + mu_eff);
  const double chi = std::sqrt(8.0) * (1 - 1 / 32.0 + 1 / (21 * 64.0));

  Eigen::VectorXd zw = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < mu; ++i) zw += w[i] * z[order[i]];
  // C = I at first: y = z, C^(-1/2) y = z; p_sigma and p_c start at 0.
  const Eigen::VectorXd ps = std::sqrt(cs * (2 - cs) * mu_eff) * zw;
  const bool h = ps.norm() / std::sqrt(1 - (1 - cs) * (1 - cs)) < (1.4 + 2.0 / 9) * chi;
  const Eigen::VectorXd pc = (h ? 1.0 : 0.0) * std::sqrt(cc * (2 - cc) * mu_eff) * zw;
  Eigen::MatrixXd c =
      (1 - c1 - cmu + (h ? 0 : c1 * cc * (2 - cc))) * Eigen::MatrixXd::Identity(n, n) +
      c1 * pc * pc.transpose();
  for (int i = 0; i < mu; ++i) c += cmu * w[i] * z[order[i]] * z[order[i]].transpose();
  if (active) {
    double neg[lambda - mu], neg_sum = 0, neg_sq = 0;
    for (int i = 0; i < lambda - mu; ++i) {
      neg[i] = std::log(5.5) - std::log(mu + i + 1.0);
      neg_sum -= neg[i];
      neg_sq += neg[i] * neg[i];
    }
    const double mu_eff_neg = neg_sum * neg_sum / neg_sq;
    const double alpha =
        std::min({1 + c1 / cmu, 1 + 2 * mu_eff_neg / (mu_eff + 2), (1 - c1 - cmu) / (n * cmu)});
    EXPECT_NEAR(alpha, 1 + c1 / cmu, 1e-12);  // the binding bound for n = 8, lambda = 10
    // Sum of all weights: 1 - alpha; the decay (1 - c1 - cmu * sum w) replaces 1 - c1 - cmu.
    c += cmu * alpha * Eigen::MatrixXd::Identity(n, n);
    for (int i = 0; i < lambda - mu; ++i) {
      const Eigen::VectorXd& zi = z[order[mu + i]];
      c += cmu * (neg[i] * alpha / neg_sum) * (n / zi.squaredNorm()) * zi * zi.transpose();
    }
  }
  const double sigma1 = sigma * std::exp(cs / ds * (ps.norm() / chi - 1));

  const GeneVector mean = cmaes.mean();
  for (int i = 0; i < n; ++i) EXPECT_NEAR(mean[i], width * (m0 + sigma * zw[i]), 1e-12);
  EXPECT_NEAR(cmaes.sigma(), sigma1, 1e-15);
  EXPECT_LT((cmaes.covariance() - c).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NE(sigma1, sigma);
}

TEST(Cmaes, FirstGenerationUpdateMatchesTheFormulasByHand) {
  check_first_generation_by_hand(false);
}

TEST(Cmaes, FirstActiveGenerationUpdateMatchesTheFormulasByHand) {
  check_first_generation_by_hand(true);
}

// On the sphere ln f(mean) falls linearly in generations, at most by the progress-rate bound
// (cmaes_theory.hpp). At the best s that is 0.44 for n = 8, lambda = 10: an upper bound.
// Cumulative step-size adaptation keeps s below the optimum (we measure 0.18-0.19, 40 %), so
// the slope is asked to lie within a factor 3 below the bound, on a line (R^2 > 0.98).
TEST(Cmaes, ConvergesLinearlyOnTheSphereWithinAFactor3OfTheOptimalRate) {
  const double bound = test::sphere_log_f_rate_bound(CmaesParameters::make(8, 0), 8);
  EXPECT_NEAR(bound, 0.44, 0.01);

  double mean_slope = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    GaOptions o = cmaes_options(10 * 200);
    o.lambda = 10;  // the population the bound above is computed for
    o.restarts = 0;
    o.tol_x = 0;
    o.tol_fun = 0;
    Cmaes cmaes(o, kCube, seed);
    std::vector<double> log_f;
    for (int g = 0; g < 190; ++g) {
      one_generation(cmaes, &sphere);
      if (g >= 30) log_f.push_back(std::log(sphere(cmaes.mean())));  // past the adaptation
    }
    const auto [slope, r2] = test::fit_line(log_f);
    EXPECT_GT(r2, 0.98) << "seed " << seed;
    mean_slope += -slope / 5;
  }
  EXPECT_GT(mean_slope, bound / 3);
  EXPECT_LT(mean_slope, bound);
}

// On the rotated ellipsoid (condition 1e6) C becomes proportional to the inverse Hessian: along
// each of the ellipsoid's axes r_i the standard deviation sqrt(r_i' C r_i) is proportional to
// 10^(-3 i / 7). Checked within a factor 2 for every axis.
TEST(Cmaes, LearnsTheCovarianceOfAnIllConditionedEllipsoid) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    GaOptions o = cmaes_options(100000);
    o.lambda = 10;
    o.restarts = 0;
    Cmaes cmaes(o, kCube, seed);
    while (rotated_ellipsoid(cmaes.mean()) > 1e-14 && !cmaes.done()) {
      one_generation(cmaes, &rotated_ellipsoid);
    }
    ASSERT_FALSE(cmaes.done());
    const std::vector<double>& r = rotation_of(8);
    std::vector<double> sd(8);
    for (int i = 0; i < 8; ++i) {
      const Eigen::Map<const Eigen::VectorXd> axis(&r[i * 8], 8);
      sd[i] = std::sqrt(axis.dot(cmaes.covariance() * axis));
    }
    for (int i = 1; i < 8; ++i) {
      const double ratio = (sd[i] / sd[0]) / std::pow(10.0, -3.0 * i / 7);
      EXPECT_GT(ratio, 0.5) << "axis " << i << " seed " << seed;
      EXPECT_LT(ratio, 2.0) << "axis " << i << " seed " << seed;
    }
  }
}

// The optimum (10, ..., 10) lies outside the cube: every sample stays inside and the search ends
// in the corner. Active: clipped samples get no negative weight, else C collapses onto the
// bound's faces and sigma explodes (seen: sigma 340 and the corner missed by 0.2).
void check_bounds_and_corner(bool active, double tolerance) {
  SCOPED_TRACE(active ? "active" : "positive weights only");
  GaOptions o = cmaes_options(3000);
  o.lambda = 10;  // 300 generations: time to settle into the corner
  o.active = active;
  Cmaes cmaes(o, kCube, 3);
  const auto shifted = [](std::span<const double> x) {
    double s = 0;
    for (double v : x) s += (v - 10) * (v - 10);
    return s;
  };
  while (!cmaes.done()) {
    for (const Individual& ind : cmaes.ask(std::numeric_limits<std::size_t>::max())) {
      for (int i = 0; i < 8; ++i) {
        ASSERT_GE(ind.genes[i], -5.12);
        ASSERT_LE(ind.genes[i], 5.12);
      }
      cmaes.tell(ind.id, shifted(ind.genes));
    }
  }
  for (double g : cmaes.best_genes()) EXPECT_NEAR(g, 5.12, tolerance);
}

TEST(Cmaes, NeverLeavesTheBoundsAndFindsAnOptimumOnThem) {
  check_bounds_and_corner(false, 1e-6);
  check_bounds_and_corner(true, 2e-4);  // measured 6e-5: the clipped half learns nothing
}

// The repair of a sample that stays outside the bounds after its redraws clips it onto both
// faces, and the mean is recombined from the repaired samples, the designs actually evaluated
// (tutorial eq. 9 with c_m = 1: m' = sum w_i x_(i:lambda)). Started on the upper corner with
// sigma 0.05 (0.51 per gene), about half of each gene's draws land above the bound and almost
// every 8-gene sample is still outside after its redraws. The samples are ranked towards (10,
// ..., 10), beyond the bound, so clipped ones are among the selected. The genes are clipped once
// more when handed out (rounding), so only the mean shows a repair that skipped a face.
TEST(Cmaes, RepairClipsSamplesOntoTheUpperBoundAndTheMeanIsRecombinedFromThem) {
  GaOptions o = cmaes_options(1000);
  o.lambda = 10;
  o.init_lower = GeneVector(8, 5.12);  // the mean starts on the upper corner
  o.init_upper = GeneVector(8, 5.12);
  o.sigma0 = 0.05;
  Cmaes cmaes(o, kCube, 7);
  const std::vector<Individual> asked = cmaes.ask(std::numeric_limits<std::size_t>::max());
  ASSERT_EQ(asked.size(), 10u);
  int on_upper = 0, inside = 0;
  std::vector<double> f;
  for (const Individual& ind : asked) {
    double s = 0;
    for (int i = 0; i < 8; ++i) {
      ASSERT_GE(ind.genes[i], -5.12);
      ASSERT_LE(ind.genes[i], 5.12);
      (ind.genes[i] == 5.12 ? on_upper : inside) += 1;
      s += (ind.genes[i] - 10) * (ind.genes[i] - 10);
    }
    f.push_back(s);
  }
  ASSERT_GT(on_upper, 0) << "no sample was repaired: the test would show nothing";
  ASSERT_GT(inside, 0);
  for (std::size_t k = 0; k < asked.size(); ++k) cmaes.tell(asked[k].id, f[k]);

  std::vector<int> order(asked.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
  const CmaesParameters p = CmaesParameters::make(8, 10);
  const GeneVector mean = cmaes.mean();
  int strictly_inside = 0;
  for (int i = 0; i < 8; ++i) {
    double expected = 0;
    for (int r = 0; r < p.mu; ++r) expected += p.weights[r] * asked[order[r]].genes[i];
    EXPECT_NEAR(mean[i], expected, 1e-12) << "gene " << i;
    strictly_inside += expected < 5.12 - 1e-9 ? 1 : 0;
  }
  EXPECT_GT(strictly_inside, 0) << "every recombined gene on the face: a mean beyond it would "
                                   "be clipped back and look the same";
  // The next generation is drawn around that mean: inside the cube again.
  for (const Individual& ind : cmaes.ask(std::numeric_limits<std::size_t>::max())) {
    for (int i = 0; i < 8; ++i) {
      EXPECT_GE(ind.genes[i], -5.12);
      EXPECT_LE(ind.genes[i], 5.12);
    }
  }
}

// Active CMA-ES learns an ill-conditioned covariance faster: evaluations until the rotated
// ellipsoid (condition 1e6) reaches 1e-10, summed over seeds 1-5.
TEST(Cmaes, ActiveUpdateSolvesTheRotatedEllipsoidInFewerEvaluations) {
  long long evaluations[2] = {0, 0};
  for (const bool active : {false, true}) {
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      GaOptions o = cmaes_options(100000);
      o.lambda = 10;
      o.active = active;
      Cmaes cmaes(o, kCube, seed);
      while (cmaes.best_fitness() > 1e-10 && !cmaes.done()) {
        evaluations[active] +=
            static_cast<long long>(one_generation(cmaes, &rotated_ellipsoid).size());
      }
      ASSERT_FALSE(cmaes.done());
    }
  }
  std::printf("positive only %lld, active %lld evaluations\n", evaluations[0], evaluations[1]);
  EXPECT_LT(evaluations[1], 0.85 * evaluations[0]);
}

// Rastrigin traps a single run; IPOP restarts it with 10, 20, 40, ... offspring per generation.
TEST(Cmaes, IpopRestartsDoubleThePopulation) {
  GaOptions o = cmaes_options(1000000);
  o.lambda = 10;
  o.restarts = 2;
  Cmaes cmaes(o, kCube, 1);
  std::vector<std::size_t> sizes;
  std::vector<int> restarts;
  while (!cmaes.done()) {
    sizes.push_back(one_generation(cmaes, &rastrigin).size());
    restarts.push_back(cmaes.restarts_done());
  }
  EXPECT_EQ(cmaes.restarts_done(), 2);
  EXPECT_EQ(cmaes.stop_reason(), "stall");  // the third run ended too, no restart left
  for (std::size_t g = 0; g < sizes.size(); ++g) {
    EXPECT_EQ(sizes[g], 10u << (g ? restarts[g - 1] : 0)) << "generation " << g;
  }
  EXPECT_EQ(sizes.back(), 40u);
  EXPECT_NE(cmaes.last_restart_reason(), "");
}

// Without ga.lambda the first run gets the tutorial's 10 offspring, or budget / 125 when that is
// more (so that the first run can last 125 generations of the budget).
TEST(Cmaes, DefaultPopulationGrowsWithTheBudget) {
  EXPECT_EQ(default_cmaes_lambda(8, 1000), 10);
  EXPECT_EQ(default_cmaes_lambda(8, 1374), 10);  // 1374 / 125 = 10.99
  EXPECT_EQ(default_cmaes_lambda(8, 1375), 11);
  EXPECT_EQ(default_cmaes_lambda(8, 20000), 160);
  EXPECT_EQ(default_cmaes_lambda(2, 100), 6);  // 4 + floor(3 ln 2)
  EXPECT_EQ(default_cmaes_lambda(8, 1LL << 50), 1000000);
  Cmaes cmaes(cmaes_options(20000), kCube, 1);
  EXPECT_EQ(cmaes.ask(std::numeric_limits<std::size_t>::max()).size(), 160u);
}

// With its defaults (sigma0 0.5, lambda 160 from the budget, IPOP) CMA-ES finds Rastrigin-8's
// global basin in most seeds at 20,000 evaluations; the next local minima lie at 0.995 and more.
// Measured: 8 of seeds 1-10 below 1e-10. With the tutorial's lambda 10 the median was 1.99.
TEST(Cmaes, DefaultsReachTheGlobalMinimumOfRastrigin8InMostSeeds) {
  int solved = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    Cmaes cmaes(cmaes_options(20000), kCube, seed);
    drive(cmaes, &rastrigin);
    if (cmaes.best_fitness() < 0.1) ++solved;
  }
  EXPECT_GE(solved, 7);
}

TEST(Cmaes, StopsAtTheEvaluationBudgetCuttingTheLastGeneration) {
  GaOptions o = cmaes_options(95);
  Cmaes cmaes(o, kCube, 1);
  EXPECT_EQ(drive(cmaes, &rastrigin), 95);
  EXPECT_EQ(cmaes.stop_reason(), "max_evaluations");
  EXPECT_EQ(cmaes.history().size(), 10u);
}

}  // namespace
}  // namespace gripfarm
