#include "common/objectives.hpp"

#include <cmath>
#include <numbers>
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

double analytic_objective(const std::string& name, std::span<const double> x) {
  if (name == "sphere") return sphere(x);
  if (name == "rastrigin") return rastrigin(x);
  if (name == "rosenbrock") return rosenbrock(x);
  throw std::invalid_argument("unknown analytic objective '" + name + "'");
}

}  // namespace gripfarm
