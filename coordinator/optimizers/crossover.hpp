#pragma once
// Crossover operators: one child from two parents, always inside the bounds.

#include <string>

#include "common/bounds.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

enum class CrossoverKind { kScattered, kIntermediate, kBlend };

/// "scattered" | "intermediate" | "blend" (ga.crossover); throws std::invalid_argument otherwise.
CrossoverKind crossover_kind(const std::string& name);

/// MATLAB's scattered crossover: each gene from parent 1 or parent 2 by a fair coin.
GeneVector scattered_crossover(const GeneVector& p1, const GeneVector& p2, Engine& engine);

/// MATLAB's intermediate crossover (ratio 1): child = p1 + r·(p2 − p1), r ~ U(0, 1) per gene.
GeneVector intermediate_crossover(const GeneVector& p1, const GeneVector& p2, Engine& engine);

/// Blend crossover after Ivakpour (BLX-0.25): child = t·p1 + (1 − t)·p2 with t ~ U(−0.25, 1.25)
/// per gene, clipped to the bounds since t reaches beyond both parents.
GeneVector blend_crossover(const GeneVector& p1, const GeneVector& p2, const Bounds& bounds,
                           Engine& engine);

/// Dispatches on `kind`; the child is always inside `bounds` if the parents are.
GeneVector crossover(CrossoverKind kind, const GeneVector& p1, const GeneVector& p2,
                     const Bounds& bounds, Engine& engine);

}  // namespace gripfarm
