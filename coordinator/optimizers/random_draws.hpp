#pragma once
// Draws from an optimiser's own engine. Written out here instead of using <random>'s
// distributions, whose algorithms the standard leaves open, so a seed gives the same run with
// every standard library.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace gripfarm {

/// Every optimiser owns one of these, seeded from make_optimizer's seed; there is no global RNG.
using Engine = std::mt19937_64;

/// Uniform in [0, 1), 53 random bits.
inline double uniform01(Engine& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

/// Uniform in [a, b) (a when a == b).
inline double uniform(Engine& engine, double a, double b) { return a + (b - a) * uniform01(engine); }

/// Uniform index in [0, n); n must be > 0.
inline std::size_t uniform_index(Engine& engine, std::size_t n) {
  const auto i = static_cast<std::size_t>(uniform01(engine) * static_cast<double>(n));
  return i < n ? i : n - 1;
}

/// Standard normal by Box-Muller (no cached second value, so draws never depend on history).
inline double standard_normal(Engine& engine) {
  const double u1 = 1.0 - uniform01(engine);  // (0, 1]: log is finite
  const double u2 = uniform01(engine);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace gripfarm
