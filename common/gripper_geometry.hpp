#pragma once
// The gripper's rest shape from its genes: the chain of elements of one half, from the middle
// (attachment) element outwards, as centre-line segments. 2D, x right, y up, mm.

#include <vector>

#include "common/genes.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

enum class BeamKind { kTop, kVertical, kTip };

struct ElementLayout {
  BeamKind beam{BeamKind::kTop};
  int index{0};  ///< along the chain of the half, 0 next to the middle element
  Vec2 start;    ///< end nearer the middle element (where its joint sits)
  Vec2 end;
  double width_mm{0};
  double length_mm() const { return (end - start).norm(); }
};

/// The right half (x >= 0) in its rest pose with E at (0, e_height_mm). The middle element spans
/// x in [-l1/2, l1/2]; its right half belongs to neither side's chain.
struct HalfLayout {
  ElementLayout middle;                 ///< the whole middle element, held by the robot
  std::vector<ElementLayout> elements;  ///< top (upper/2), vertical, tip elements
  int tip_begin{0};                     ///< index of the first tip element
  int vertical_begin{0};                ///< index of the first vertical element
};

HalfLayout right_half_layout(const Genes& genes, const ElementCounts& counts, double e_height_mm);

/// Mirror image about x = 0.
inline Vec2 mirrored(const Vec2& p) { return Vec2(-p.x(), p.y()); }

}  // namespace gripfarm
