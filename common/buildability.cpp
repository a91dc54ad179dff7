#include "common/buildability.hpp"

#include <cmath>
#include <numbers>

namespace gripfarm {

std::optional<CheckFailure> precheck(const Scenario& s, const Genes& g) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double a = std::sin(g.alpha_deg * kDeg) * s.elements.vertical * g.l2_mm;
  const double c = std::cos((g.beta_deg - g.alpha_deg) * kDeg) * s.elements.tip * g.l3_mm;
  const double half_top = s.elements.upper * g.l1_mm / 2;
  if (c - a >= half_top) return CheckFailure{Reason::kTipCrossing, s.penalties.tip_crossing};
  const bool flat_sided = s.object.type == ObjectType::kBox || s.object.type == ObjectType::kPrism;
  if (flat_sided) {
    const double half_width = ObjectShape::from_spec(s.object, 1.0).half_width();
    if (half_top + a <= half_width)
      return CheckFailure{Reason::kUpperEdgeHit, s.penalties.upper_edge_hit};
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
