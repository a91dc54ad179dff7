#include "common/object_shape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace gripfarm {

namespace {

SurfacePoint circle_query(const Vec2& centre, double radius, const Vec2& p) {
  const Vec2 d = p - centre;
  const double len = d.norm();
  return {len - radius, len > 0 ? Vec2(d / len) : Vec2(0, 1)};
}

/// Polygon signed distance: nearest edge for the magnitude, even-odd crossings for the sign.
SurfacePoint polygon_query(const std::vector<Vec2>& pts, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  Vec2 closest = pts[0];
  bool inside = false;
  const std::size_t n = pts.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = pts[j];
    const Vec2& b = pts[i];
    const Vec2 ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const Vec2 c = a + t * ab;
    const double d2 = (p - c).squaredNorm();
    if (d2 < best) {
      best = d2;
      closest = c;
    }
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  const double dist = std::sqrt(best);
  Vec2 normal = p - closest;
  if (dist > 1e-15) {
    normal /= dist;
    if (inside) normal = -normal;
  } else {
    // On the contour: use the outward normal of the nearest edge.
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const Vec2 ab = pts[i] - pts[j];
      const double t = (p - pts[j]).dot(ab) / ab.squaredNorm();
      if (t >= 0 && t <= 1 && (pts[j] + t * ab - p).norm() < 1e-12) {
        double area2 = 0;
        for (std::size_t k = 0, m = n - 1; k < n; m = k++) {
          area2 += pts[m].x() * pts[k].y() - pts[k].x() * pts[m].y();
        }
        const Vec2 right(ab.y(), -ab.x());  // outward for a counter-clockwise contour
        normal = (area2 > 0 ? right : Vec2(-right)).normalized();
        break;
      }
    }
  }
  return {inside ? -dist : dist, normal};
}

SurfacePoint rounded_box_query(const Vec2& centre, const Vec2& half, double r, const Vec2& p) {
  const Vec2 local = p - centre;
  const Vec2 sign(local.x() < 0 ? -1.0 : 1.0, local.y() < 0 ? -1.0 : 1.0);
  const Vec2 q = local.cwiseAbs() - (half - Vec2(r, r));
  if (q.x() > 0 && q.y() > 0) {  // near a rounded corner
    const double len = q.norm();
    return {len - r, Vec2(q.cwiseProduct(sign) / len)};
  }
  if (q.x() > q.y()) return {q.x() - r, Vec2(sign.x(), 0)};
  return {q.y() - r, Vec2(0, sign.y())};
}

bool contour_mirror_symmetric(const std::vector<Vec2>& pts, double tolerance) {
  for (const Vec2& p : pts) {
    const Vec2 mirrored(-p.x(), p.y());
    bool found = false;
    for (const Vec2& q : pts) found = found || (q - mirrored).norm() < tolerance;
    if (!found) return false;
  }
  return true;
}

}  // namespace

ObjectShape ObjectShape::from_spec(const ObjectSpec& spec, double scale) {
  ObjectShape s;
  switch (spec.type) {
    case ObjectType::kCylinder:
    case ObjectType::kSphere: {
      const double r = spec.radius_mm * scale;
      s.shape_ = Circle{Vec2(0, r), r};
      s.features_ = {Vec2(0, r)};
      s.top_y_ = 2 * r;
      s.half_width_ = r;
      break;
    }
    case ObjectType::kPrism: {
      const double h = spec.height_mm * scale;
      const double half_base = h * std::tan(spec.half_angle_deg * std::numbers::pi / 180.0);
      s.shape_ = Polygon{{Vec2(-half_base, 0), Vec2(half_base, 0), Vec2(0, h)}};
      s.features_ = std::get<Polygon>(s.shape_).points;
      s.top_y_ = h;
      s.half_width_ = half_base;
      break;
    }
    case ObjectType::kBox: {
      const Vec2 half(spec.width_mm * scale / 2, spec.height_mm * scale / 2);
      const double r = spec.edge_radius_mm * scale;
      s.shape_ = RoundedBox{Vec2(0, half.y()), half, r};
      const Vec2 inner = half - Vec2(r, r);
      for (const Vec2& sign : {Vec2(1, 1), Vec2(-1, 1), Vec2(-1, -1), Vec2(1, -1)})
        s.features_.push_back(Vec2(0, half.y()) + inner.cwiseProduct(sign));
      s.top_y_ = 2 * half.y();
      s.half_width_ = half.x();
      break;
    }
    case ObjectType::kPolygon: {
      std::vector<Vec2> pts;
      double top = -std::numeric_limits<double>::infinity(), extent = 0;
      for (const auto& p : spec.points_mm) {
        pts.emplace_back(p[0] * scale, p[1] * scale);
        top = std::max(top, p[1] * scale);
        extent = std::max(extent, std::abs(p[0] * scale));
      }
      s.symmetric_ = contour_mirror_symmetric(pts, 1e-9 * std::max(extent, top));
      s.features_ = pts;
      s.shape_ = Polygon{std::move(pts)};
      s.top_y_ = top;
      s.half_width_ = extent;
      break;
    }
  }
  if (spec.offset_mm != 0) s.shift_x(spec.offset_mm * scale);
  return s;
}

void ObjectShape::shift_x(double dx) {
  const Vec2 d(dx, 0);
  if (auto* c = std::get_if<Circle>(&shape_)) c->centre += d;
  if (auto* b = std::get_if<RoundedBox>(&shape_)) b->centre += d;
  if (auto* p = std::get_if<Polygon>(&shape_)) {
    for (Vec2& q : p->points) q += d;
  }
  for (Vec2& f : features_) f += d;
  half_width_ += std::abs(dx);  // its extent either side of the gripper's axis
  symmetric_ = false;
}

SurfacePoint ObjectShape::query(const Vec2& p) const {
  if (const auto* c = std::get_if<Circle>(&shape_)) return circle_query(c->centre, c->radius, p);
  if (const auto* b = std::get_if<RoundedBox>(&shape_)) {
    return rounded_box_query(b->centre, b->half_extent, b->corner_radius, p);
  }
  return polygon_query(std::get<Polygon>(shape_).points, p);
}

double ObjectShape::bounding_radius(const Vec2& centre) const {
  // The features are the centres of the contour's arcs (circle, rounded corners) or its
  // vertices (polygon): the farthest point is a feature plus its arc's radius.
  double rounding = 0;
  if (const auto* c = std::get_if<Circle>(&shape_)) rounding = c->radius;
  if (const auto* b = std::get_if<RoundedBox>(&shape_)) rounding = b->corner_radius;
  double farthest = 0;
  for (const Vec2& f : features_) farthest = std::max(farthest, (f - centre).norm());
  return farthest + rounding;
}

std::vector<Vec2> ObjectShape::outline(int arc_segments) const {
  std::vector<Vec2> out;
  const int quarter = std::max(arc_segments, 1);
  auto arc = [&](const Vec2& centre, double r, double from) {
    for (int k = 0; k <= quarter; ++k) {
      const double a = from + k * (std::numbers::pi / 2) / quarter;
      out.push_back(centre + r * Vec2(std::cos(a), std::sin(a)));
    }
  };
  if (const auto* c = std::get_if<Circle>(&shape_)) {
    // Starts at the bottom so the point resting on the table is a vertex.
    for (int k = 0; k < 4 * quarter; ++k) {
      const double a = -std::numbers::pi / 2 + k * (std::numbers::pi / 2) / quarter;
      out.push_back(c->centre + c->radius * Vec2(std::cos(a), std::sin(a)));
    }
  } else if (const auto* b = std::get_if<RoundedBox>(&shape_)) {
    const Vec2 inner = b->half_extent - Vec2(b->corner_radius, b->corner_radius);
    const double r = b->corner_radius;
    const Vec2 corners[4] = {Vec2(inner.x(), -inner.y()), Vec2(inner.x(), inner.y()),
                             Vec2(-inner.x(), inner.y()), Vec2(-inner.x(), -inner.y())};
    for (int q = 0; q < 4; ++q) {
      const Vec2 centre = b->centre + corners[q];
      const double from = -std::numbers::pi / 2 + q * std::numbers::pi / 2;
      if (r > 0) {
        arc(centre, r, from);
      } else {
        out.push_back(centre);
      }
    }
  } else {
    out = std::get<Polygon>(shape_).points;
    double area2 = 0;
    for (std::size_t i = 0, j = out.size() - 1; i < out.size(); j = i++)
      area2 += out[j].x() * out[i].y() - out[i].x() * out[j].y();
    if (area2 < 0) std::reverse(out.begin(), out.end());
  }
  return out;
}

ObjectShape::AreaMoments ObjectShape::area_moments() const {
  // Green's theorem over the outline's edges (shoelace sums about the origin, then shifted).
  const std::vector<Vec2> pts = outline(64);
  double a2 = 0, cx = 0, cy = 0, ixx = 0, iyy = 0;
  for (std::size_t i = 0, j = pts.size() - 1; i < pts.size(); j = i++) {
    const Vec2& p = pts[j];
    const Vec2& q = pts[i];
    const double cr = p.x() * q.y() - q.x() * p.y();
    a2 += cr;
    cx += (p.x() + q.x()) * cr;
    cy += (p.y() + q.y()) * cr;
    ixx += (p.y() * p.y() + p.y() * q.y() + q.y() * q.y()) * cr;  // ∫ y² dA × 12
    iyy += (p.x() * p.x() + p.x() * q.x() + q.x() * q.x()) * cr;  // ∫ x² dA × 12
  }
  AreaMoments m;
  m.area = a2 / 2;
  m.centroid = Vec2(cx, cy) / (3 * a2);
  const double polar_origin = (ixx + iyy) / 12;  // ∫ |r|² dA
  m.polar_per_area = polar_origin / m.area - m.centroid.squaredNorm();
  return m;
}

void ObjectShape::candidate_fractions(const Vec2& a, const Vec2& b,
                                      std::vector<double>& out) const {
  out.clear();
  out.push_back(0.0);
  out.push_back(1.0);
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (!(len2 > 0)) return;
  for (const Vec2& f : features_) {
    const double t = (f - a).dot(ab) / len2;
    if (t > 0 && t < 1) out.push_back(t);
  }
}

double ObjectShape::segment_clearance(const Vec2& a, const Vec2& b) const {
  std::vector<double> fractions;
  candidate_fractions(a, b, fractions);
  double least = std::numeric_limits<double>::infinity();
  for (double t : fractions) least = std::min(least, signed_distance(a + t * (b - a)));
  if (least <= 0) return least;
  // A segment can cross a polygon's corner with every candidate outside: split it where it
  // crosses the edges and look at the middle of each piece.
  if (const auto* poly = std::get_if<Polygon>(&shape_)) {
    const auto& pts = poly->points;
    const Vec2 ab = b - a;
    std::vector<double> cuts{0.0, 1.0};
    for (std::size_t i = 0, j = pts.size() - 1; i < pts.size(); j = i++) {
      const Vec2 e = pts[i] - pts[j];
      const double denom = ab.x() * e.y() - ab.y() * e.x();
      if (denom == 0) continue;
      const Vec2 w = pts[j] - a;
      const double t = (w.x() * e.y() - w.y() * e.x()) / denom;
      const double u = (w.x() * ab.y() - w.y() * ab.x()) / denom;
      if (t > 0 && t < 1 && u >= 0 && u <= 1) cuts.push_back(t);
    }
    std::sort(cuts.begin(), cuts.end());
    for (std::size_t k = 0; k + 1 < cuts.size(); ++k)
      least = std::min(least, signed_distance(a + 0.5 * (cuts[k] + cuts[k + 1]) * ab));
  }
  return least;
}

double ObjectShape::vertical_clearance(const Vec2& p, double radius, double limit) const {
  // Sphere tracing along -y: a signed distance never overestimates the free path.
  const double tolerance = 1e-6 * std::max(top_y_, half_width_);
  double travelled = 0;
  while (travelled < limit) {
    const double gap = signed_distance(Vec2(p.x(), p.y() - travelled)) - radius;
    if (gap <= tolerance) return travelled;
    travelled += gap;
  }
  return limit;
}

}  // namespace gripfarm
