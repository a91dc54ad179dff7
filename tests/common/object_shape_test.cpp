// Object contours: signed distance, outward normals, symmetry and vertical clearance.

#include <gtest/gtest.h>

#include <cmath>

#include "common/object_shape.hpp"

namespace gripfarm {
namespace {

ObjectSpec spec(ObjectType type) {
  ObjectSpec s;
  s.type = type;
  return s;
}

TEST(ObjectShape, CylinderDistanceAndNormalAreExact) {
  ObjectSpec c = spec(ObjectType::kCylinder);
  c.radius_mm = 10;
  const ObjectShape shape = ObjectShape::from_spec(c, 1.0);
  const SurfacePoint q = shape.query(Vec2(0, 25));
  EXPECT_DOUBLE_EQ(q.distance, 5);
  EXPECT_NEAR(q.normal.y(), 1, 1e-15);
  EXPECT_DOUBLE_EQ(shape.signed_distance(Vec2(0, 10)), -10);
  EXPECT_DOUBLE_EQ(shape.top_y(), 20);
}

TEST(ObjectShape, RoundedBoxCornerIsAnArc) {
  ObjectSpec b = spec(ObjectType::kBox);
  b.width_mm = 28;
  b.height_mm = 28;
  b.edge_radius_mm = 3;
  const ObjectShape shape = ObjectShape::from_spec(b, 1.0);
  // The corner arc's centre is at (11, 25); a point 1 mm beyond it diagonally.
  const Vec2 p = Vec2(11, 25) + Vec2(1, 1).normalized() * 4;
  EXPECT_NEAR(shape.signed_distance(p), 1, 1e-12);
  EXPECT_NEAR(shape.query(p).normal.x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(shape.signed_distance(Vec2(0, 27)), -1, 1e-12);  // 1 mm under the lid
  EXPECT_NEAR(shape.signed_distance(Vec2(16, 14)), 2, 1e-12);  // 2 mm right of the side
}

TEST(ObjectShape, PrismIsAnApexUpTriangle) {
  ObjectSpec p = spec(ObjectType::kPrism);
  p.height_mm = 31;
  p.half_angle_deg = 45;
  const ObjectShape shape = ObjectShape::from_spec(p, 1.0);
  EXPECT_NEAR(shape.half_width(), 31, 1e-12);
  EXPECT_LT(shape.signed_distance(Vec2(0, 30)), 0);
  EXPECT_GT(shape.signed_distance(Vec2(0, 32)), 0);
  // The right face's outward normal points up and right at 45 degrees.
  const SurfacePoint q = shape.query(Vec2(20, 20));
  EXPECT_NEAR(q.normal.x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q.normal.y(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q.distance, (20 + 20 - 31) / std::sqrt(2.0), 1e-12);
}

TEST(ObjectShape, ConcavePolygonInsideTestFollowsItsNotch) {
  ObjectSpec u = spec(ObjectType::kPolygon);
  u.points_mm = {{-10, 0}, {10, 0}, {10, 20}, {4, 20},
                 {4, 6},   {-4, 6}, {-4, 20}, {-10, 20}};  // a U
  const ObjectShape shape = ObjectShape::from_spec(u, 1.0);
  EXPECT_GT(shape.signed_distance(Vec2(0, 15)), 0);  // inside the notch is outside the object
  EXPECT_LT(shape.signed_distance(Vec2(7, 15)), 0);
  EXPECT_TRUE(shape.mirror_symmetric());
  u.points_mm[2] = {12, 20};
  EXPECT_FALSE(ObjectShape::from_spec(u, 1.0).mirror_symmetric());
}

TEST(ObjectShape, VerticalClearanceIsTheFreeFallDistance) {
  ObjectSpec c = spec(ObjectType::kCylinder);
  c.radius_mm = 10;
  const ObjectShape shape = ObjectShape::from_spec(c, 1.0);
  EXPECT_NEAR(shape.vertical_clearance(Vec2(0, 30), 1, 100), 9, 1e-4);
  EXPECT_NEAR(shape.vertical_clearance(Vec2(6, 30), 0, 100), 30 - (10 + 8), 1e-4);
  EXPECT_EQ(shape.vertical_clearance(Vec2(20, 30), 1, 100), 100);  // misses the object
}

}  // namespace
}  // namespace gripfarm
