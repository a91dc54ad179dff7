#include "common/gripper_geometry.hpp"

#include <cmath>
#include <numbers>

namespace gripfarm {

HalfLayout right_half_layout(const Genes& g, const ElementCounts& n, double e_height_mm) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  HalfLayout h;
  const double y = e_height_mm;
  h.middle =
      ElementLayout{BeamKind::kTop, -1, Vec2(-g.l1_mm / 2, y), Vec2(g.l1_mm / 2, y), g.w1_mm};

  Vec2 at(g.l1_mm / 2, y);
  int index = 0;
  auto add = [&](BeamKind beam, int count, double length, double width, const Vec2& direction) {
    for (int i = 0; i < count; ++i) {
      const Vec2 next = at + length * direction;
      h.elements.push_back(ElementLayout{beam, index++, at, next, width});
      at = next;
    }
  };
  add(BeamKind::kTop, (n.upper - 1) / 2, g.l1_mm, g.w1_mm, Vec2(1, 0));
  h.vertical_begin = index;
  const double alpha = g.alpha_deg * kDeg;
  add(BeamKind::kVertical, n.vertical, g.l2_mm, g.w2_mm, Vec2(std::sin(alpha), -std::cos(alpha)));
  h.tip_begin = index;
  const double tip_down = (g.beta_deg - g.alpha_deg) * kDeg;
  add(BeamKind::kTip, n.tip, g.l3_mm, g.w3_mm, Vec2(-std::cos(tip_down), -std::sin(tip_down)));
  return h;
}

}  // namespace gripfarm
