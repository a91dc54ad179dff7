#pragma once
// Analytic test objectives (minimised), for exercising the optimisers and the farm without the
// simulator. Known optima: sphere, rastrigin and rotated_ellipsoid 0 at the origin, rosenbrock 0
// at (1, ..., 1).
// The order of operations is part of the wire protocol (docs/protocol.md, "Analytic objectives"):
// another worker must compute exactly these sums, left to right, for bit-identical runs. Keep the
// expressions as written (no reassociation, no fused multiply-add) or bump the protocol version.

#include <span>
#include <string>
#include <vector>

namespace gripfarm {

/// s = 0; for v in x: s = s + v*v.
double sphere(std::span<const double> x);
/// s = 10 n; for v in x: s = s + (v*v - 10 cos((2 pi) v)).
double rastrigin(std::span<const double> x);
/// s = 0; for i < n - 1: a = x[i+1] - x[i]*x[i], b = 1 - x[i], s = s + (((100 a) a) + b*b).
double rosenbrock(std::span<const double> x);
/// Non-separable, condition 1e6: sum_i 10^(6 i / (n - 1)) (R x)_i^2 (i from 0), R the orthogonal
/// matrix rotation_of(n); per row i: y = sum_j R[i][j] x[j] (j ascending), s = s + ((c y) y) with
/// c = pow(10, (6 i) / (n - 1)).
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
