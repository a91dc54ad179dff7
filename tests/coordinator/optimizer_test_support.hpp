#pragma once
// What the optimiser tests share: the ±5.12 search cube, "no fitness limit", and the analytic
// objectives as plain functions for drive().

#include <limits>
#include <span>

#include "common/objectives.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"

namespace gripfarm::test {

inline const Bounds kCube{GeneVector(8, -5.12), GeneVector(8, 5.12)};
inline constexpr double kNoLimit = -std::numeric_limits<double>::infinity();

inline double sphere_of(std::span<const double> x) { return sphere(x); }
inline double rastrigin_of(std::span<const double> x) { return rastrigin(x); }

}  // namespace gripfarm::test
