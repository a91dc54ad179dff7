#include "coordinator/optimizers/crossover.hpp"

#include <stdexcept>

#include "coordinator/optimizers/gene_bounds.hpp"

namespace gripfarm {

CrossoverKind crossover_kind(const std::string& name) {
  if (name == "scattered") return CrossoverKind::kScattered;
  if (name == "intermediate") return CrossoverKind::kIntermediate;
  if (name == "blend") return CrossoverKind::kBlend;
  throw std::invalid_argument("ga.crossover = " + name +
                              ": must be one of scattered, intermediate, blend");
}

GeneVector scattered_crossover(const GeneVector& p1, const GeneVector& p2, Engine& engine) {
  GeneVector child(p1.size());
  for (std::size_t i = 0; i < child.size(); ++i) child[i] = uniform01(engine) < 0.5 ? p1[i] : p2[i];
  return child;
}

GeneVector intermediate_crossover(const GeneVector& p1, const GeneVector& p2, Engine& engine) {
  GeneVector child(p1.size());
  for (std::size_t i = 0; i < child.size(); ++i) {
    child[i] = p1[i] + uniform01(engine) * (p2[i] - p1[i]);
  }
  return child;
}

GeneVector blend_crossover(const GeneVector& p1, const GeneVector& p2, const Bounds& bounds,
                           Engine& engine) {
  GeneVector child(p1.size());
  for (std::size_t i = 0; i < child.size(); ++i) {
    const double t = uniform(engine, -0.25, 1.25);
    child[i] = t * p1[i] + (1 - t) * p2[i];
  }
  clip_into(child, bounds);
  return child;
}

GeneVector crossover(CrossoverKind kind, const GeneVector& p1, const GeneVector& p2,
                     const Bounds& bounds, Engine& engine) {
  GeneVector child;
  switch (kind) {
    case CrossoverKind::kScattered: child = scattered_crossover(p1, p2, engine); break;
    case CrossoverKind::kIntermediate: child = intermediate_crossover(p1, p2, engine); break;
    case CrossoverKind::kBlend: return blend_crossover(p1, p2, bounds, engine);
  }
  clip_into(child, bounds);  // only rounding can leave a convex combination of feasible parents
  return child;
}

}  // namespace gripfarm
