#pragma once
// Analytic test objectives (minimised), for exercising the optimisers and the farm without the
// simulator. Known optima: sphere, rastrigin and rotated_ellipsoid 0 at the origin, rosenbrock 0
// at (1, ..., 1).

#include <span>
#include <string>
#include <vector>

namespace gripfarm {

double sphere(std::span<const double> x);
double rastrigin(std::span<const double> x);
double rosenbrock(std::span<const double> x);
/// Non-separable, condition 1e6: sum_i 10^(6 i / (n - 1)) (R x)_i^2 (i from 0), R the orthogonal
/// matrix rotation_of(n).
double rotated_ellipsoid(std::span<const double> x);
/// R for dimension n, fixed: Q of the QR decomposition of an n x n matrix of standard normals
/// drawn (row by row, Box-Muller on std::mt19937_64 seeded with kRotationSeed), with Q's columns
/// signed so that R's diagonal is positive. Row-major, n * n entries.
inline constexpr unsigned long long kRotationSeed = 20261214;
const std::vector<double>& rotation_of(std::size_t n);
/// "sphere" | "rastrigin" | "rosenbrock" | "rotated_ellipsoid"; throws std::invalid_argument
/// otherwise.
double analytic_objective(const std::string& name, std::span<const double> x);

}  // namespace gripfarm
