#pragma once
// The box an optimiser searches: one lower and one upper value per gene (mm, deg, or whatever
// the objective's genes are), lower[i] < upper[i].

#include <vector>

namespace gripfarm {

struct Bounds {
  std::vector<double> lower;
  std::vector<double> upper;
};

}  // namespace gripfarm
