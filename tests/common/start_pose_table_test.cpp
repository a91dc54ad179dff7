// The start pose's clearance from the table counts the elements' widths (docs/model.md, solid
// model: every element a capsule of its width): a design whose lowest centre line is above the
// table by less than that element's half width starts inside the table and is refused
// (starts_inside, graded v / (v + object half width)); 0.01 mm more and it is not. The object is
// a small cylinder between the beams, so the table decides.

#include <gtest/gtest.h>

#include <algorithm>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>

#include "common/buildability.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

/// Top beam 5 x 12 mm wide, vertical beams straight down at x = 30 mm, tips 80 deg below level:
/// every element far from a cylinder of radius 8 mm (height 16 mm) standing at x = 0.
const Genes kWideOpen = Genes::parse_csv("12,3,3,3,3,3,0,80");

Scenario small_cylinder(double pos_ground_mm) {
  std::ostringstream height;  // every digit: the heights below differ by 0.01 mm from the touch
  height << std::setprecision(17) << pos_ground_mm;
  return load_scenario(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json",
                       {"object.radius_mm=8", "environment.descent_mm=5",
                        "environment.pos_ground_mm=" + height.str()});
}

/// The lowest point of any element's centre line at the start pose, and that element's width.
std::pair<double, double> lowest_centre_line(const Scenario& s) {
  const HalfLayout pose = right_half_layout(kWideOpen, s.elements, s.environment.pos_ground_mm);
  std::pair<double, double> low{std::numeric_limits<double>::infinity(), 0};
  for (const ElementLayout& e : pose.elements) {
    const double y = std::min(e.start.y(), e.end.y());
    if (y < low.first) low = {y, e.width_mm};
  }
  return low;
}

TEST(StartPoseTable, AnElementWithinItsHalfWidthOfTheTableStartsInside) {
  // E's height at which the lowest centre line lies exactly half its element's width above y = 0
  // (the pose is E's pose shifted, so the lowest point moves with E).
  const Scenario probe = small_cylinder(90);
  const auto [low, width] = lowest_centre_line(probe);
  const double touching = 90 - (low - width / 2);
  ASSERT_GT(touching - width / 2, 2 * 8.0 + 3) << "the top beam must clear the cylinder";

  const Scenario above = small_cylinder(touching + 0.01);
  const ObjectShape object = ObjectShape::from_spec(above.object, 1.0);
  const HalfLayout above_pose =
      right_half_layout(kWideOpen, above.elements, above.environment.pos_ground_mm);
  EXPECT_NEAR(pose_clearance_mm(above_pose, object, true), 0.01, 1e-9);
  const auto clear = precheck(above, kWideOpen);
  EXPECT_FALSE(clear && clear->reason == Reason::kStartsInside);

  const Scenario below = small_cylinder(touching - 0.01);
  const HalfLayout below_pose =
      right_half_layout(kWideOpen, below.elements, below.environment.pos_ground_mm);
  EXPECT_GT(lowest_centre_line(below).first, 0) << "the centre line itself is above the table";
  EXPECT_NEAR(pose_clearance_mm(below_pose, object, true), -0.01, 1e-9);
  const auto inside = precheck(below, kWideOpen);
  ASSERT_TRUE(inside.has_value());
  EXPECT_EQ(inside->reason, Reason::kStartsInside);
  EXPECT_NEAR(inside->grade, 0.01 / (0.01 + object.half_width()), 1e-9);
}

}  // namespace
}  // namespace gripfarm
