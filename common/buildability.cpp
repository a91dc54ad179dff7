#include "common/buildability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace gripfarm {

namespace {

std::optional<CheckFailure> thesis_tip_crossing(const Scenario& s, const Genes& g) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double a = std::sin(g.alpha_deg * kDeg) * s.elements.vertical * g.l2_mm;
  const double c = std::cos((g.beta_deg - g.alpha_deg) * kDeg) * s.elements.tip * g.l3_mm;
  if (c - a >= s.elements.upper * g.l1_mm / 2)
    return CheckFailure{Reason::kTipCrossing, s.penalties.tip_crossing};
  return std::nullopt;
}

std::optional<CheckFailure> upper_edge_hit(const Scenario& s, const Genes& g,
                                           const ObjectShape& object_mm) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const bool flat_sided = s.object.type == ObjectType::kBox || s.object.type == ObjectType::kPrism;
  if (!flat_sided) return std::nullopt;
  const double a = std::sin(g.alpha_deg * kDeg) * s.elements.vertical * g.l2_mm;
  if (s.elements.upper * g.l1_mm / 2 + a <= object_mm.half_width())
    return CheckFailure{Reason::kUpperEdgeHit, s.penalties.upper_edge_hit};
  return std::nullopt;
}

}  // namespace

double fused_length_mm(double corner_deg, double width_mm, double other_width_mm) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  if (!(corner_deg < 90)) return 0;  // a right or open corner: the beams part at the joint
  const double sin_c = std::sin(corner_deg * kDeg), cos_c = std::cos(corner_deg * kDeg);
  if (!(sin_c > 0)) return std::numeric_limits<double>::infinity();  // folded flat
  // Along this beam at distance d from the joint, its near edge is d·sin(c) − (w/2)·cos(c)
  // from the other beam's centre line; it leaves the other's glue where that reaches w_other/2.
  return (other_width_mm / 2 + width_mm / 2 * cos_c) / sin_c;
}

double fold_violation_mm(const Scenario& s, const Genes& g) {
  const double top = s.elements.upper * g.l1_mm / 2;  // E to the shoulder
  const double vertical = s.elements.vertical * g.l2_mm;
  const double tip = s.elements.tip * g.l3_mm;
  // The corners between the beams at rest (MODEL.md §5): the shoulder between the top beam and
  // the vertical beam, 90° + alpha; the knee between the vertical beam and the tip,
  // 90° − (2·alpha − beta) (0: the tip lies back along its beam).
  const double shoulder = 90 + g.alpha_deg;
  const double knee = 90 - (2 * g.alpha_deg - g.beta_deg);
  const double share = s.build.max_fold_share;
  return std::max({fused_length_mm(shoulder, g.w1_mm, g.w2_mm) - share * top,
                   fused_length_mm(shoulder, g.w2_mm, g.w1_mm) - share * vertical,
                   fused_length_mm(knee, g.w2_mm, g.w3_mm) - share * vertical,
                   fused_length_mm(knee, g.w3_mm, g.w2_mm) - share * tip});
}

double rest_gap_mm(const HalfLayout& rest) {
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t i = static_cast<std::size_t>(rest.vertical_begin); i < rest.elements.size();
       ++i) {
    const ElementLayout& e = rest.elements[i];
    least = std::min(least, std::min(e.start.x(), e.end.x()) - e.width_mm / 2);
  }
  return 2 * least;
}

double pose_clearance_mm(const HalfLayout& pose, const ObjectShape& object_mm, bool both_sides) {
  double least = std::numeric_limits<double>::infinity();
  auto check = [&](const Vec2& a, const Vec2& b, double radius) {
    least = std::min(least, object_mm.segment_clearance(a, b) - radius);
    least = std::min(least, std::min(a.y(), b.y()) - radius);  // the table, y = 0
    if (both_sides)
      least = std::min(least, object_mm.segment_clearance(mirrored(a), mirrored(b)) - radius);
  };
  check(pose.middle.start, pose.middle.end, pose.middle.width_mm / 2);
  for (const ElementLayout& e : pose.elements) check(e.start, e.end, e.width_mm / 2);
  return least;
}

std::optional<CheckFailure> precheck(const Scenario& s, const Genes& g) {
  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  if (s.contact.model == ContactModel::kThesis) {
    if (auto failed = thesis_tip_crossing(s, g)) return failed;
    return upper_edge_hit(s, g, object_mm);
  }
  const PenaltySpec& p = s.penalties;
  const HalfLayout start = right_half_layout(g, s.elements, s.environment.pos_ground_mm);
  // The grades scale with the object, so they mean the same for any object size.
  const double scale = object_mm.half_width();
  const double gap = rest_gap_mm(start);
  if (gap < s.build.min_gap_mm) {
    return CheckFailure{Reason::kTipGap, p.tip_gap,
                        violation_grade(s.build.min_gap_mm - gap, scale)};
  }
  if (const double fold = fold_violation_mm(s, g); fold > 0)
    return CheckFailure{Reason::kFolded, p.folded, violation_grade(fold, scale)};
  if (auto failed = upper_edge_hit(s, g, object_mm)) return failed;
  const bool both_sides = !(s.simulation.use_symmetry && object_mm.mirror_symmetric());
  const double clearance = pose_clearance_mm(start, object_mm, both_sides);
  if (clearance < 0) {
    return CheckFailure{Reason::kStartsInside, p.starts_inside,
                        violation_grade(-clearance, scale)};
  }
  return std::nullopt;
}

std::optional<CheckFailure> postcheck(const Scenario& s, const ObjectShape& object,
                                      const FinalShape& f) {
  const PenaltySpec& p = s.penalties;
  if (f.beams_penetrate_object) return CheckFailure{Reason::kUpperEdgeHit, p.upper_edge_hit};
  if (f.beam_end_right.x() < 0 || f.beam_end_left.x() > 0) {
    return CheckFailure{Reason::kBeamCrossing, p.beam_crossing};
  }
  if (f.tip_right.x() < f.tip_left.x()) return CheckFailure{Reason::kTipsCrossing, p.tips_crossing};
  const double lowest_allowed = object.top_y() - p.low_enough_depth_mm;
  if (f.beam_end_right.y() >= lowest_allowed || f.beam_end_left.y() >= lowest_allowed) {
    return CheckFailure{Reason::kNotLowEnough, p.not_low_enough};
  }
  if (f.ground_force_n > p.ground_force_limit_n)
    return CheckFailure{Reason::kHitsGround, p.hits_ground};
  if (!(f.support_n > 0)) return CheckFailure{Reason::kNoContact, p.no_contact};
  return std::nullopt;
}

}  // namespace gripfarm
