// The solid model's fold rule (build.max_fold_share, docs/model.md): at an acute corner the
// beams' glue overlaps; beyond the allowed share of a beam the robot would lay one fused beam.
// The fused length is checked against a brute-force walk along the beam's edge, and the rule at
// its boundary, 1 % either side, at the knee and at the shoulder.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <nlohmann/json.hpp>

#include "common/buildability.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// Distance from (px, py) to the segment from (0, 0) to (0, length): beam A's centre line.
double distance_to_a(double px, double py, double length) {
  const double y = std::clamp(py, 0.0, length);
  return std::hypot(px, py - y);
}

/// Walks along beam B (leaving the joint at `corner_deg` from beam A, which runs 1 m along +y
/// from the joint) until B's whole cross-section, sampled across its width, lies farther than
/// w_a / 2 from A's centre line: where B leaves A's glue. Geometry only, no formula.
double fused_by_walking(double corner_deg, double w_b, double w_a) {
  const double c = corner_deg * kDeg;
  const double tx = std::sin(c), ty = std::cos(c);  // B's direction
  const double nx = ty, ny = -tx;                   // across B
  for (double d = 0; d < 1000; d += 1e-4) {
    bool clear = true;
    for (int k = -50; k <= 50 && clear; ++k) {
      const double across = w_b / 2 * k / 50.0;
      clear = distance_to_a(d * tx + across * nx, d * ty + across * ny, 1000) >= w_a / 2;
    }
    if (clear) return d;
  }
  return std::numeric_limits<double>::infinity();
}

TEST(Fold, TheFusedLengthIsWhereTheBeamsEdgeLeavesTheOtherBeamsGlue) {
  EXPECT_EQ(fused_length_mm(90, 4, 4), 0);
  EXPECT_EQ(fused_length_mm(120, 4, 4), 0);
  EXPECT_EQ(fused_length_mm(0, 4, 4), std::numeric_limits<double>::infinity());
  // 60°, both 4 mm wide: (2 + 2·cos 60°) / sin 60° = 3.4641 mm.
  EXPECT_NEAR(fused_length_mm(60, 4, 4), 3 / std::sin(60 * kDeg), 1e-12);
  for (const double corner : {10.0, 30.0, 45.0, 75.0, 89.0}) {
    for (const auto& [w, other] : {std::pair{5.0, 5.0}, {2.0, 5.0}, {5.0, 2.0}}) {
      EXPECT_NEAR(fused_length_mm(corner, w, other), fused_by_walking(corner, w, other), 2e-4)
          << corner << " " << w << " " << other;
    }
  }
}

/// The solid cylinder with designs whose knee is 30°: 2·alpha − beta = 60.
Scenario solid_cylinder() {
  return parse_scenario({{"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.72},
                                     {"radius_mm", 23.6}}}});
}

TEST(Fold, ATipFoldedBackOntoItsBeamFailsBeyondHalfItsLength) {
  const Scenario s = solid_cylinder();
  ASSERT_EQ(s.build.max_fold_share, 0.5);
  Genes g{4, 4, 9, 4, 5, 4, 35, 10};  // knee 90 − (70 − 10) = 30°
  // The tip's fused length (2 + 2·cos 30°) / sin 30° = 7.464 mm is half of 3·l3 at
  // l3 = 4.976 mm.
  const double fused = (2 + 2 * std::cos(30 * kDeg)) / std::sin(30 * kDeg);
  const double l3_at_boundary = fused / (0.5 * s.elements.tip);
  g.l3_mm = l3_at_boundary * 1.01;
  EXPECT_LT(fold_violation_mm(s, g), 0);
  auto failed = precheck(s, g);
  EXPECT_TRUE(!failed || failed->reason != Reason::kFolded);
  g.l3_mm = l3_at_boundary * 0.99;
  const double violation = fused - 0.5 * s.elements.tip * g.l3_mm;
  EXPECT_NEAR(fold_violation_mm(s, g), violation, 1e-12);
  failed = precheck(s, g);
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->reason, Reason::kFolded);
  EXPECT_EQ(failed->penalty, s.penalties.folded);
  EXPECT_NEAR(failed->grade, violation / (violation + 23.6), 1e-12);  // the cylinder's half-width
  // A larger share allows it; the thesis model has no such rule.
  EXPECT_LT(fold_violation_mm(parse_scenario({{"object", s.source_json().at("object")},
                                              {"build", {{"max_fold_share", 0.6}}}}),
                              g),
            0);
  const Scenario thesis = parse_scenario(
      {{"object", s.source_json().at("object")}, {"contact", {{"model", "thesis"}}}});
  failed = precheck(thesis, g);
  EXPECT_TRUE(!failed || failed->reason != Reason::kFolded);
}

TEST(Fold, ATipFoldedFlatOntoItsBeamScoresAFiniteWorstGrade) {
  const Scenario s = solid_cylinder();
  const Genes g{4, 4, 9, 4, 5, 4, 45, 0};  // knee 90 − (90 − 0) = 0°: the tip lies on its beam
  EXPECT_EQ(fold_violation_mm(s, g), std::numeric_limits<double>::infinity());
  const auto failed = precheck(s, g);
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->reason, Reason::kFolded);
  EXPECT_EQ(failed->grade, std::nextafter(1.0, 0.0));
}

TEST(Fold, ABeamSplayedInwardUnderTheTopBeamFailsAtTheShoulder) {
  const Scenario s = solid_cylinder();
  // alpha = −60°: the shoulder is 30°. Along the top beam's half (5·l1/2) the fused length is
  // (2 + 2·cos 30°) / sin 30° with 4 mm widths; the knee is open (210° + beta).
  Genes g{6, 4, 9, 4, 5, 4, -60, 0};
  const double fused = (2 + 2 * std::cos(30 * kDeg)) / std::sin(30 * kDeg);
  const double l1_at_boundary = fused / (0.5 * s.elements.upper / 2);
  g.l1_mm = l1_at_boundary * 1.01;
  EXPECT_LT(fold_violation_mm(s, g), 0);
  g.l1_mm = l1_at_boundary * 0.99;
  EXPECT_NEAR(fold_violation_mm(s, g), fused - 0.5 * s.elements.upper * g.l1_mm / 2, 1e-12);
}

}  // namespace
}  // namespace gripfarm
