#pragma once
// The torsional stiffness of every joint of one half of the gripper, from the elements' lengths,
// widths and the material (docs/model.md, "Joint stiffness").

#include <vector>

#include "common/gripper_geometry.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// One stiffness (N·m/rad) per element of `layout.elements`, for the joint at that element's
/// start. Each joint carries half of each neighbouring element's compliance l/(E·I); the middle
/// element is held by the robot and rigid, so the first joint is a clamped end with only the
/// first free element's half. At the ends of each straight run of equal elements (the clamp and
/// the corners, not the free tip end) 1/12 of the end element's compliance moves from the end
/// joint to the next one into the run, Gregory's end correction of the trapezoid rule that the
/// half-element joints are: the clamp gets k = 12·E·I/(5·l).
std::vector<double> half_chain_stiffness(const HalfLayout& layout, const MaterialSpec& material);

}  // namespace gripfarm
