#pragma once
// The (mu/mu_w, lambda)-ES theory the CMA-ES tests compare with: order statistics of normals,
// the sphere's progress-rate bound, and a straight-line fit.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "coordinator/optimizers/cmaes.hpp"

namespace gripfarm::test {

// E[z_(i:lambda)], the i-th largest of lambda standard normals, by quadrature.
inline double order_statistic_mean(int i, int lambda) {
  const double coef = std::tgamma(lambda + 1.0) / (std::tgamma(i) * std::tgamma(lambda - i + 1.0));
  double s = 0;
  const double dz = 1e-3;
  for (double z = -10; z <= 10; z += dz) {
    const double phi = std::exp(-z * z / 2) / std::sqrt(2 * std::numbers::pi);
    const double cdf = 0.5 * std::erfc(-z / std::sqrt(2.0));
    s += z * coef * std::pow(cdf, lambda - i) * std::pow(1 - cdf, i - 1) * phi * dz;
  }
  return s;
}

// Least-squares slope and R^2 of y against 0, 1, 2, ...
inline std::pair<double, double> fit_line(const std::vector<double>& y) {
  const double n = static_cast<double>(y.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double x = static_cast<double>(i);
    sx += x, sy += y[i], sxx += x * x, sxy += x * y[i], syy += y[i] * y[i];
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double r = (n * sxy - sx * sy) / std::sqrt((n * sxx - sx * sx) * (n * syy - sy * sy));
  return {slope, r * r};
}

// Theory of the (mu/mu_w, lambda)-ES on the sphere in n dimensions (Beyer's progress rate with
// mu_eff for mu): normalised progress
//   phi*(s) = c s / sqrt(1 + s^2 / (2 mu_eff n)) - n (sqrt(1 + s^2 / (mu_eff n)) - 1),
// c = sum w_i E[z_(i:lambda)], s the normalised step size; ln ||m|| falls by phi*/n and ln f by
// 2 phi*/n per generation. Returns that fall at the best s: no step-size rule does better.
inline double sphere_log_f_rate_bound(const CmaesParameters& p, int dimension) {
  double c = 0;
  for (int i = 0; i < p.mu; ++i) c += p.weights[i] * order_statistic_mean(i + 1, p.lambda);
  const double n = dimension;
  double phi_max = 0;
  for (double s = 0.01; s < 20; s += 0.01) {
    phi_max = std::max(phi_max, c * s / std::sqrt(1 + s * s / (2 * p.mu_eff * n)) -
                                    n * (std::sqrt(1 + s * s / (p.mu_eff * n)) - 1));
  }
  return 2 * phi_max / n;
}

}  // namespace gripfarm::test
