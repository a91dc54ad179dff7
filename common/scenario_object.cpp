// The scenario's object (`object`, each entry of `objects`): its keys, the polygon's checks and
// the gene bounds the thesis derives from its size.

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "common/scenario_reading.hpp"

namespace gripfarm {

namespace {

using scenario_reading::range_of;
using scenario_reading::ranged;

constexpr double kDegToRad = std::numbers::pi / 180.0;

ObjectType object_type_from(const std::string& s) {
  if (s == "cylinder") return ObjectType::kCylinder;
  if (s == "sphere") return ObjectType::kSphere;
  if (s == "prism") return ObjectType::kPrism;
  if (s == "box") return ObjectType::kBox;
  return ObjectType::kPolygon;
}

double cross(const std::array<double, 2>& o, const std::array<double, 2>& a,
             const std::array<double, 2>& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

bool segments_cross(const std::array<double, 2>& p1, const std::array<double, 2>& p2,
                    const std::array<double, 2>& q1, const std::array<double, 2>& q2) {
  const double d1 = cross(q1, q2, p1), d2 = cross(q1, q2, p2);
  const double d3 = cross(p1, p2, q1), d4 = cross(p1, p2, q2);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

std::vector<std::array<double, 2>> read_polygon(ConfigReader& r) {
  const nlohmann::json& pts = r.raw("points_mm");
  if (!pts.is_array() || pts.size() < 3)
    r.fail("points_mm", "must be an array of at least 3 [x, y] points");
  std::vector<std::array<double, 2>> out;
  for (const auto& p : pts) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number() ||
        !std::isfinite(p[0].get<double>()) || !std::isfinite(p[1].get<double>())) {
      r.fail("points_mm", "every point must be [x, y] with finite numbers");
    }
    if (p[1].get<double>() < 0)
      r.fail("points_mm", "y is height above the ground and must be >= 0");
    const PhysicalRange& range = range_of(r.key_path("points_mm"));
    if (!range.contains(p[0].get<double>()) || !range.contains(p[1].get<double>()))
      r.fail("points_mm", "every coordinate " + range_rule(range));
    out.push_back({p[0].get<double>(), p[1].get<double>()});
  }
  double area2 = 0;
  const std::size_t n = out.size();
  for (std::size_t i = 0; i < n; ++i) area2 += cross({0, 0}, out[i], out[(i + 1) % n]);
  if (std::abs(area2) < 1e-9) r.fail("points_mm", "contour encloses no area");
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // neighbouring edges share a point
      if (segments_cross(out[i], out[(i + 1) % n], out[j], out[(j + 1) % n])) {
        r.fail("points_mm", "contour crosses itself (edges " + std::to_string(i) + " and " +
                                std::to_string(j) + ")");
      }
    }
  }
  return out;
}

/// Object extent for bound derivation: half-width and height.
std::pair<double, double> object_extent(const ObjectSpec& o) {
  switch (o.type) {
    case ObjectType::kCylinder:
    case ObjectType::kSphere:
      return {o.radius_mm, 2 * o.radius_mm};
    case ObjectType::kPrism:
      return {o.height_mm * std::tan(o.half_angle_deg * kDegToRad), o.height_mm};
    case ObjectType::kBox:
      return {o.width_mm / 2, o.height_mm};
    case ObjectType::kPolygon: {
      double xmax = 0, ymax = 0;
      for (const auto& p : o.points_mm) {
        xmax = std::max(xmax, std::abs(p[0]));
        ymax = std::max(ymax, p[1]);
      }
      return {xmax, ymax};
    }
  }
  return {0, 0};
}

}  // namespace

std::string to_string(ObjectType type) {
  switch (type) {
    case ObjectType::kCylinder:
      return "cylinder";
    case ObjectType::kSphere:
      return "sphere";
    case ObjectType::kPrism:
      return "prism";
    case ObjectType::kBox:
      return "box";
    case ObjectType::kPolygon:
      return "polygon";
  }
  return "unknown";
}

Bounds default_gene_bounds(const ObjectSpec& o, const EnvironmentSpec& env,
                           const ElementCounts& n) {
  // Thesis appendix A.1: bounds bring the gripper's shape near the object.
  const double drop = env.pos_ground_mm - env.descent_mm;  // E's height at the lowest position
  const auto [half_width, height] = object_extent(o);
  const double nu = n.upper, nv = n.vertical;
  std::vector<double> lo, hi;
  switch (o.type) {
    case ObjectType::kCylinder:
    case ObjectType::kSphere: {
      const double r = o.radius_mm;
      lo = {0.2 * r / nu, 2, (drop - r) / nv, 2, 3, 2, 0, 0};
      hi = {2 * r / nu, 5, drop / nv, 5, 6, 5, 45, 70};
      break;
    }
    case ObjectType::kPrism: {
      const double base = 2 * half_width;
      lo = {0.4 * base / nu, 2, (drop - 0.3 * height) / nv, 2, 3, 2, 0, 0};
      hi = {0.6 * base / nu, 5, 1.3 * drop / nv, 5, 15, 5, 30, 60};
      break;
    }
    case ObjectType::kBox:
    case ObjectType::kPolygon: {
      const double width = 2 * half_width;
      lo = {0.4 * width / nu, 2, (drop - height / 2) / nv, 2, 3, 2, 0, 0};
      hi = {3.2 * width / nu, 5, 0.9 * drop / nv, 5, 15, 5, 45, 80};
      break;
    }
  }
  for (std::size_t i = 0; i < kGeneCount; ++i) {  // genes stay physical for any object
    lo[i] = std::clamp(lo[i], kGeneRanges[i].min, kGeneRanges[i].max);
    hi[i] = std::clamp(hi[i], kGeneRanges[i].min, kGeneRanges[i].max);
  }
  return Bounds{lo, hi};
}

ObjectSpec scenario_reading::read_object(ConfigReader& r) {
  ObjectSpec o;
  const std::string type =
      r.choice("type", std::nullopt, {"cylinder", "sphere", "prism", "box", "polygon"});
  o.type = object_type_from(type);
  o.mass_g = ranged(r, "mass_g", std::nullopt);
  o.mu = ranged(r, "mu", std::nullopt);
  o.table_mu = ranged(r, "table_mu", o.table_mu);
  switch (o.type) {
    case ObjectType::kCylinder:
    case ObjectType::kSphere:
      o.radius_mm = ranged(r, "radius_mm", std::nullopt);
      break;
    case ObjectType::kPrism:
      o.height_mm = ranged(r, "height_mm", std::nullopt);
      o.half_angle_deg = ranged(r, "half_angle_deg", std::nullopt);
      break;
    case ObjectType::kBox:
      o.width_mm = ranged(r, "width_mm", std::nullopt);
      o.height_mm = ranged(r, "height_mm", std::nullopt);
      o.edge_radius_mm = ranged(r, "edge_radius_mm", o.edge_radius_mm);
      if (2 * o.edge_radius_mm > std::min(o.width_mm, o.height_mm)) {
        r.fail("edge_radius_mm", "must be <= half the smaller of width_mm and height_mm");
      }
      break;
    case ObjectType::kPolygon:
      o.points_mm = read_polygon(r);
      break;
  }
  o.offset_mm = ranged(r, "offset_mm", o.offset_mm);
  r.reject_unknown();
  return o;
}

}  // namespace gripfarm
