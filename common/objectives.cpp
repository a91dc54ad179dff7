#include "common/objectives.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <random>
#include <stdexcept>

namespace gripfarm {

double sphere(std::span<const double> x) {
  double s = 0;
  for (double v : x) s += v * v;
  return s;
}

double rastrigin(std::span<const double> x) {
  double s = 10.0 * static_cast<double>(x.size());
  for (double v : x) s += v * v - 10.0 * std::cos(2 * std::numbers::pi * v);
  return s;
}

double rosenbrock(std::span<const double> x) {
  double s = 0;
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    const double a = x[i + 1] - x[i] * x[i];
    const double b = 1 - x[i];
    s += 100 * a * a + b * b;
  }
  return s;
}

const std::vector<double>& rotation_of(std::size_t n) {
  static std::mutex mutex;
  static std::map<std::size_t, std::vector<double>> cache;
  const std::lock_guard lock(mutex);
  auto& r = cache[n];
  if (r.size() == n * n) return r;
  std::mt19937_64 engine(kRotationSeed);
  const auto u01 = [&] { return static_cast<double>(engine() >> 11) * 0x1.0p-53; };
  Eigen::MatrixXd a(n, n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double u1 = 1.0 - u01();
      const double u2 = u01();
      a(i, j) = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
    }
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ();
  const Eigen::MatrixXd upper = qr.matrixQR().triangularView<Eigen::Upper>();
  for (std::size_t j = 0; j < n; ++j) {
    if (upper(j, j) < 0) q.col(j) *= -1;
  }
  r.resize(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) r[i * n + j] = q(i, j);
  }
  return r;
}

double rotated_ellipsoid(std::span<const double> x) {
  const std::size_t n = x.size();
  const std::vector<double>& r = rotation_of(n);
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double y = 0;
    for (std::size_t j = 0; j < n; ++j) y += r[i * n + j] * x[j];
    const double scale = n > 1 ? std::pow(10.0, 6.0 * static_cast<double>(i) / (n - 1.0)) : 1.0;
    s += scale * y * y;
  }
  return s;
}

double analytic_objective(const std::string& name, std::span<const double> x) {
  if (name == "sphere") return sphere(x);
  if (name == "rastrigin") return rastrigin(x);
  if (name == "rosenbrock") return rosenbrock(x);
  if (name == "rotated_ellipsoid") return rotated_ellipsoid(x);
  throw std::invalid_argument("unknown analytic objective '" + name + "'");
}

}  // namespace gripfarm
