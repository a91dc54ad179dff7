#pragma once
// Analytic test objectives (minimised), for exercising the optimisers and the farm without the
// simulator. Known optima: sphere and rastrigin 0 at the origin, rosenbrock 0 at (1, ..., 1).

#include <span>
#include <string>

namespace gripfarm {

double sphere(std::span<const double> x);
double rastrigin(std::span<const double> x);
double rosenbrock(std::span<const double> x);
/// "sphere" | "rastrigin" | "rosenbrock"; throws std::invalid_argument otherwise.
double analytic_objective(const std::string& name, std::span<const double> x);

}  // namespace gripfarm
