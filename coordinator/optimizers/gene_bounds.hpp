#pragma once
// Keeping genes inside the search bounds, and drawing genes inside a range.

#include "common/bounds.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// Throws std::invalid_argument unless the bounds are non-empty, of equal length, finite and
/// lower <= upper for every gene.
void check_bounds(const Bounds& bounds);

/// The range the first population is drawn from: ga.init_lower/init_upper intersected with the
/// bounds (a range reaching outside the bounds is clipped to them), or the bounds when no init
/// range is given. Throws std::invalid_argument for a wrong length or a range lying entirely
/// outside the bounds for some gene.
Bounds initial_range(const GaOptions& options, const Bounds& bounds);

/// upper - lower for every gene.
GeneVector widths(const Bounds& bounds);

/// A point drawn uniformly inside `range`.
GeneVector random_point(const Bounds& range, Engine& engine);

/// Moves every gene onto the nearest bound if it lies outside.
void clip_into(GeneVector& genes, const Bounds& bounds);

/// Mirrors every gene at the bound it crossed (repeatedly, so any finite value lands inside);
/// used after Gaussian steps so mutants do not pile up on the bounds.
void reflect_into(GeneVector& genes, const Bounds& bounds);

}  // namespace gripfarm
