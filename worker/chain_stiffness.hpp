#pragma once
// The torsional stiffness of every joint of one half of the gripper, from the elements' lengths,
// widths and the material (docs/model.md, "Joint stiffness").

#include <vector>

#include "common/gripper_geometry.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// One stiffness (N·m/rad) per element of `layout.elements`, for the joint at that element's
/// start. The middle element is held by the robot and rigid, so the first joint is a clamped end
/// carrying only half of the first free element.
std::vector<double> half_chain_stiffness(const HalfLayout& layout, const MaterialSpec& material);

}  // namespace gripfarm
