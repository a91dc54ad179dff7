#pragma once
// The buildability checks (MODEL.md §5, docs/model.md "Buildability checks"): the pre-checks
// decided from the genes alone, and the post-checks on the final state. Each failed check names
// its Reason, its penalty and, for graded reasons, the grade added to it.

#include <optional>
#include <utility>

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

struct CheckFailure {
  Reason reason{Reason::kNone};
  double penalty{0};
  double grade{0};  ///< graded reasons: in [0, 1), larger for a larger violation
  double fitness() const { return penalty + grade; }
};

/// Solid contact model: tip gap (the tips' inner edges keep build.min_gap_mm at rest), folded
/// (fold_violation_mm), the thesis' upper-edge hit (box and prism), then starts-inside (every element clears the object
/// and the table by its half-width at the start pose). Thesis model: the thesis' tip crossing
/// and upper-edge hit, from a = sin(alpha)·n_vert·l2 and c = cos(beta − alpha)·n_tip·l3.
std::optional<CheckFailure> precheck(const Scenario& scenario, const Genes& genes);

/// How far (mm) a beam of `width_mm` lies inside the glue of the beam it joins at a corner of
/// `corner_deg` (their centre lines' angle at the joint), both straight: 0 for a right or open
/// corner, growing without bound as the corner closes.
double fused_length_mm(double corner_deg, double width_mm, double other_width_mm);
/// The solid model's fold rule (build.max_fold_share): the most by which a beam's fused length
/// at the shoulder or the knee exceeds that share of the beam's length (mm; <= 0: built as
/// planned).
double fold_violation_mm(const Scenario& scenario, const Genes& genes);

/// The smallest gap (mm) between the two halves' tips and vertical beams at rest, edge to edge
/// (their widths counted): twice the least x of the right half's inner edges.
double rest_gap_mm(const HalfLayout& rest);

/// The least clearance (mm) of any element of the gripper in `pose` from the object and the
/// table, edge to edge (negative: overlapping). `both_sides`: the left half (the mirror image)
/// is checked too, for an object that is not mirror-symmetric.
double pose_clearance_mm(const HalfLayout& pose, const ObjectShape& object_mm, bool both_sides);

/// What the post-checks read off the final state (mm, world frame).
struct FinalShape {
  Vec2 beam_end_left, beam_end_right;  ///< bottom ends of the vertical beams
  Vec2 tip_left, tip_right;            ///< tip ends
  bool beams_penetrate_object{false};  ///< a top or vertical beam element reaches into the object
  double support_n{0};
  double ground_force_n{0};  ///< the table's push on the tips
};

/// In the thesis' order: upper-edge hit, beam crossing, tips crossing, not low enough, then
/// GripFarm's hits-ground check, then no contact.
std::optional<CheckFailure> postcheck(const Scenario& scenario, const ObjectShape& object_mm,
                                      const FinalShape& final_shape);

}  // namespace gripfarm
