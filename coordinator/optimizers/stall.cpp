#include "coordinator/optimizers/stall.hpp"

#include <algorithm>
#include <cmath>

namespace gripfarm {

bool stalled(const std::vector<GenerationRecord>& history, int window, double tolerance,
             double floor) {
  if (window < 1 || history.size() <= static_cast<std::size_t>(window)) return false;
  const double before = history[history.size() - 1 - static_cast<std::size_t>(window)].best_so_far;
  const double now = history.back().best_so_far;
  const double improvement = before - now;
  const double scale = std::max(floor, std::abs(before));
  if (scale == 0) return improvement <= 0;
  return improvement < tolerance * scale;
}

}  // namespace gripfarm
