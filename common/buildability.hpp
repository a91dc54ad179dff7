#pragma once
// The thesis' buildability checks (MODEL.md §5): the pre-check decided from the genes alone, and
// the post-checks on the final state. Each failed check names its Reason and penalty.

#include <optional>
#include <utility>

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

struct CheckFailure {
  Reason reason{Reason::kNone};
  double penalty{0};
};

/// Tip crossing (all objects) and upper-edge hit (box and prism, as in the thesis), from
/// a = sin(alpha)·n_vert·l2 and c = cos(beta − alpha)·n_tip·l3.
std::optional<CheckFailure> precheck(const Scenario& scenario, const Genes& genes);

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
