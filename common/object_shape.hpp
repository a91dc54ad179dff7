#pragma once
// The object as a 2D contour standing on the ground (y = 0): inside test, signed distance and
// outward normal. Built from an ObjectSpec in any length unit (`scale` converts from mm).

#include <variant>
#include <vector>

#include <Eigen/Core>

#include "common/scenario.hpp"

namespace gripfarm {

using Vec2 = Eigen::Vector2d;

struct SurfacePoint {
  double distance{0};  ///< signed: negative inside the object
  Vec2 normal{0, 1};   ///< outward unit normal of the contour nearest the query point
};

class ObjectShape {
 public:
  /// `scale`: length units per mm (1 for mm, 1e-3 for metres).
  static ObjectShape from_spec(const ObjectSpec& spec, double scale);

  SurfacePoint query(const Vec2& p) const;
  double signed_distance(const Vec2& p) const { return query(p).distance; }

  double top_y() const { return top_y_; }
  /// Largest |x| of the contour.
  double half_width() const { return half_width_; }
  /// True when the contour is its own mirror image about x = 0.
  bool mirror_symmetric() const { return symmetric_; }

  /// The contour as a counter-clockwise polygon: a polygon's own points, arcs (circle, rounded
  /// corners) split into `arc_segments` per quarter turn.
  std::vector<Vec2> outline(int arc_segments = 16) const;

  /// Area moments of the enclosed region (from the outline), for the object's mass properties.
  struct AreaMoments {
    double area{0};
    Vec2 centroid{0, 0};
    double polar_per_area{0};  ///< ∫ |r − centroid|² dA / A: I_zz = mass × this
  };
  AreaMoments area_moments() const;

  /// The points whose projection onto a segment can be the segment's point nearest the contour
  /// (besides its ends): a circle's centre, a rounded box's corner centres, a polygon's vertices.
  /// The nearest point of a segment outside the object is one of its ends or one of these
  /// projections (the distance to each edge is convex along the segment), so they are exact
  /// contact candidates for a capsule (docs/model.md, "Contact").
  const std::vector<Vec2>& features() const { return features_; }
  /// The radius of the smallest circle about `centre` that holds the whole object: every point
  /// farther than this from `centre` is outside it by at least the difference.
  double bounding_radius(const Vec2& centre) const;

  /// Where along the segment a -> b the candidates lie: 0 and 1 (the ends) and every feature's
  /// projection strictly inside (0, 1), as fractions of the segment.
  void candidate_fractions(const Vec2& a, const Vec2& b, std::vector<double>& out) const;

  /// Signed clearance of the segment a -> b from the contour: the least signed distance of its
  /// points (negative when it reaches inside; exact outside, and negative whenever the segment
  /// crosses the contour). A capsule of radius r clears the object by this minus r.
  double segment_clearance(const Vec2& a, const Vec2& b) const;

  /// How far a disc of `radius` at `p` can move straight down before touching the object;
  /// returns `limit` if it never touches within it.
  double vertical_clearance(const Vec2& p, double radius, double limit) const;

 private:
  /// Moves the whole contour by dx along x (object.offset_mm).
  void shift_x(double dx);

  struct Circle {
    Vec2 centre;
    double radius;
  };
  struct RoundedBox {
    Vec2 centre;
    Vec2 half_extent;
    double corner_radius;
  };
  struct Polygon {
    std::vector<Vec2> points;
  };

  std::variant<Circle, RoundedBox, Polygon> shape_;
  std::vector<Vec2> features_;
  double top_y_{0};
  double half_width_{0};
  bool symmetric_{true};
};

}  // namespace gripfarm
