#include "common/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "common/config_reader.hpp"
#include "common/extra_genes.hpp"
#include "common/json_limits.hpp"

namespace gripfarm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = std::numbers::pi / 180.0;

constexpr KeyRange kKeyRanges[] = {
    {"timeout_s", {1e-3, 86400, "s"}},
    {"lift_threshold", {0, 1e6, ""}},
    {"lift_safety", {0, 1e6, ""}},
    {"fault.hang_probability", {0, 1, ""}},
    {"fault.crash_probability", {0, 1, ""}},
    {"robustness.deviations.l1", {0, 100, "mm"}},
    {"robustness.deviations.w1", {0, 100, "mm"}},
    {"robustness.deviations.l2", {0, 100, "mm"}},
    {"robustness.deviations.w2", {0, 100, "mm"}},
    {"robustness.deviations.l3", {0, 100, "mm"}},
    {"robustness.deviations.w3", {0, 100, "mm"}},
    {"robustness.deviations.alpha", {0, 90, "deg"}},
    {"robustness.deviations.beta", {0, 90, "deg"}},
    {"robustness.relative_pct.l1", {0, 100, "%"}},
    {"robustness.relative_pct.w1", {0, 100, "%"}},
    {"robustness.relative_pct.l2", {0, 100, "%"}},
    {"robustness.relative_pct.w2", {0, 100, "%"}},
    {"robustness.relative_pct.l3", {0, 100, "%"}},
    {"robustness.relative_pct.w3", {0, 100, "%"}},
    {"robustness.relative_pct.alpha", {0, 100, "%"}},
    {"robustness.relative_pct.beta", {0, 100, "%"}},
    {"object.mass_g", {0.01, 1e4, "g"}},
    {"object.mu", {0, 10, ""}},
    {"object.table_mu", {0, 10, ""}},
    {"object.radius_mm", {1, 500, "mm"}},
    {"object.height_mm", {1, 500, "mm"}},
    {"object.half_angle_deg", {1, 89, "deg"}},
    {"object.width_mm", {1, 1000, "mm"}},
    {"object.edge_radius_mm", {0, 250, "mm"}},
    {"object.points_mm", {-500, 500, "mm"}},
    {"object.offset_mm", {-100, 100, "mm"}},
    {"penalties.not_robust", {0, 1e6, ""}},
    {"robust.variants", {0, 4096, ""}},
    {"robust.quantile", {0, 0.5, ""}},
    {"robust.build_scale", {0, 2, ""}},
    {"robust.offset_mm", {0, 50, "mm"}},
    {"robust.size_pct", {0, 50, "%"}},
    {"robust.mass_pct", {0, 90, "%"}},
    {"robust.mu_pct", {0, 90, "%"}},
    {"robust.youngs_pct", {0, 90, "%"}},
    {"environment.pos_ground_mm", {1, 2000, "mm"}},
    {"environment.descent_mm", {0.1, 1990, "mm"}},
    {"environment.speed_mm_s", {0.01, 1000, "mm/s"}},
    {"environment.gravity_m_s2", {0, 100, "m/s^2"}},
    {"environment.max_push_n", {1e-3, 1e6, "N"}},
    {"material.youngs_modulus_pa", {1e4, 1e11, "Pa"}},
    {"material.density_kg_m3", {10, 1e5, "kg/m^3"}},
    {"material.thickness_mm", {0.1, 100, "mm"}},
    {"material.damping", {0, 10, "N*m*s/rad"}},
    {"material.max_strain", {1e-6, 10, ""}},
    {"elements.upper", {1, 99, ""}},
    {"elements.vertical", {1, 99, ""}},
    {"elements.tip", {1, 99, ""}},
    {"contact.stiffness_n_m", {1, 1e9, "N/m"}},
    {"contact.damping_n_s_m", {0, 1e6, "N*s/m"}},
    {"contact.points_per_tip", {1, 1000, ""}},
    {"contact.margin_mm", {0, 1, "mm"}},
    {"simulation.time_step_s", {1e-6, 0.1, "s"}},
    {"simulation.settle_s", {0, 3600, "s"}},
    {"simulation.settle_step_factor", {1, 1000, ""}},
    {"simulation.rest_speed_mm_s", {1e-6, 1000, "mm/s"}},
    {"simulation.approach_clearance_mm", {0, 1e4, "mm"}},
    {"pullout.lift_mm", {0.01, 1000, "mm"}},
    {"pullout.max_lift_mm", {0.01, 1000, "mm"}},
    {"pullout.speed_mm_s", {0.01, 1e4, "mm/s"}},
    {"pullout.pull_speed_mm_s", {0.01, 1e4, "mm/s"}},
    {"pullout.slip_mm", {0.01, 1000, "mm"}},
    {"pullout.travel_mm", {0.01, 1e4, "mm"}},
    {"pullout.joint_damping", {0, 1000, "N*m*s/rad"}},
    {"build.min_gap_mm", {0, 100, "mm"}},
    {"build.max_fold_share", {0.05, 1, ""}},
    {"build.layers", {1, 1000, ""}},
    {"build.temperature_c", {60, 300, "°C"}},
    {"build.speed_mm_s", {0.01, 100, "mm/s"}},
    {"penalties.tip_crossing", {0, 1e6, ""}},
    {"penalties.upper_edge_hit", {0, 1e6, ""}},
    {"penalties.beam_crossing", {0, 1e6, ""}},
    {"penalties.tips_crossing", {0, 1e6, ""}},
    {"penalties.not_low_enough", {0, 1e6, ""}},
    {"penalties.no_contact", {0, 1e6, ""}},
    {"penalties.hits_ground", {0, 1e6, ""}},
    {"penalties.ground_force_limit_n", {0, 1e6, "N"}},
    {"penalties.timeout", {0, 1e6, ""}},
    {"penalties.crashed", {0, 1e6, ""}},
    {"penalties.unstable", {0, 1e6, ""}},
    {"penalties.no_grip", {0, 1e6, ""}},
    {"penalties.low_enough_depth_mm", {0, 1000, "mm"}},
    {"penalties.tip_gap", {0, 1e6, ""}},
    {"penalties.folded", {0, 1e6, ""}},
    {"penalties.starts_inside", {0, 1e6, ""}},
    {"penalties.push_limit", {0, 1e6, ""}},
    {"penalties.overstrained", {0, 1e6, ""}},
    {"penalties.object_pushed", {0, 1e6, ""}},
    {"penalties.object_shift_mm", {0, 1000, "mm"}},
    {"penalties.object_tilt_deg", {0, 180, "deg"}},
    {"synthetic.mean_sleep_s", {0, 3600, "s"}},
    {"synthetic.pareto_shape", {1.01, 100, ""}},
};

const PhysicalRange& range_of(const std::string& dotted_key) {
  // objects[i].mass_g has the range of object.mass_g
  if (dotted_key.starts_with("objects[")) {
    if (const auto close = dotted_key.find("]."); close != std::string::npos)
      return range_of("object." + dotted_key.substr(close + 2));
  }
  for (const KeyRange& k : kKeyRanges) {
    if (k.key == dotted_key) return k.range;
  }
  throw std::logic_error(dotted_key + ": no range in kKeyRanges");
}

/// Reads a number through the range table.
double ranged(ConfigReader& r, const std::string& key, std::optional<double> fallback) {
  return r.number_in(key, fallback, range_of(r.key_path(key)));
}

/// Reads an integer through the range table.
int ranged_int(ConfigReader& r, const std::string& key, long long fallback) {
  const PhysicalRange& range = range_of(r.key_path(key));
  return static_cast<int>(r.integer(key, fallback, static_cast<long long>(range.min),
                                    static_cast<long long>(range.max)));
}

ObjectType object_type_from(const std::string& s) {
  if (s == "cylinder") return ObjectType::kCylinder;
  if (s == "sphere") return ObjectType::kSphere;
  if (s == "prism") return ObjectType::kPrism;
  if (s == "box") return ObjectType::kBox;
  return ObjectType::kPolygon;
}

/// Sets `doc[a][b]...` from "a.b=value"; the value is JSON if it parses, else a string.
void apply_override(nlohmann::json& doc, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set '" + assignment + "': expected dotted.key=value");
  }
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  try {  // a key or a raw-string value enters the document, whose dump() needs valid UTF-8
    (void)nlohmann::json(assignment).dump();
  } catch (const nlohmann::json::type_error&) {
    std::string shown = assignment;  // printable whatever the terminal's encoding
    for (char& c : shown) {
      if (static_cast<unsigned char>(c) >= 0x80) c = '?';
    }
    throw ConfigError("--set '" + shown + "': not valid UTF-8");
  }
  if (json_nests_deeper_than(text)) {
    throw ConfigError("--set " + path + ": value " + json_depth_problem());
  }
  nlohmann::json value = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;
  nlohmann::json* node = &doc;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw ConfigError("--set '" + assignment + "': empty key segment");
    if (!node->is_object()) {
      throw ConfigError("--set " + path + ": '" + path.substr(0, start - 1) + "' is not an object");
    }
    if (dot == std::string::npos) {
      (*node)[part] = std::move(value);
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = nlohmann::json::object();
    start = dot + 1;
  }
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

ObjectSpec read_object(ConfigReader& r) {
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
      o.edge_radius_mm = ranged(r, "edge_radius_mm", 0.0);
      if (2 * o.edge_radius_mm > std::min(o.width_mm, o.height_mm)) {
        r.fail("edge_radius_mm", "must be <= half the smaller of width_mm and height_mm");
      }
      break;
    case ObjectType::kPolygon:
      o.points_mm = read_polygon(r);
      break;
  }
  o.offset_mm = ranged(r, "offset_mm", 0.0);
  r.reject_unknown();
  return o;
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

PenaltySpec default_penalties(ObjectType type) {
  PenaltySpec p;
  if (type == ObjectType::kBox) {  // thesis A.3 box fitness function
    p.tip_crossing = 70;
    p.beam_crossing = 50;
    p.tips_crossing = 70;
    p.not_low_enough = 70;
    p.no_contact = 50;
    p.hits_ground = 70;
    p.no_grip = 45;
    p.not_robust = 45;
    p.low_enough_depth_mm = 6;
  }
  return p;
}

PenaltySpec read_penalties(ConfigReader& r, PenaltySpec p) {
  p.tip_crossing = ranged(r, "tip_crossing", p.tip_crossing);
  p.upper_edge_hit = ranged(r, "upper_edge_hit", p.upper_edge_hit);
  p.beam_crossing = ranged(r, "beam_crossing", p.beam_crossing);
  p.tips_crossing = ranged(r, "tips_crossing", p.tips_crossing);
  p.not_low_enough = ranged(r, "not_low_enough", p.not_low_enough);
  p.no_contact = ranged(r, "no_contact", p.no_contact);
  p.hits_ground = ranged(r, "hits_ground", p.hits_ground);
  p.ground_force_limit_n = ranged(r, "ground_force_limit_n", p.ground_force_limit_n);
  p.timeout = ranged(r, "timeout", p.timeout);
  p.crashed = ranged(r, "crashed", p.crashed);
  p.unstable = ranged(r, "unstable", p.unstable);
  p.no_grip = ranged(r, "no_grip", p.no_grip);
  p.low_enough_depth_mm = ranged(r, "low_enough_depth_mm", p.low_enough_depth_mm);
  p.tip_gap = ranged(r, "tip_gap", p.tip_gap);
  p.folded = ranged(r, "folded", p.folded);
  p.starts_inside = ranged(r, "starts_inside", p.starts_inside);
  p.push_limit = ranged(r, "push_limit", p.push_limit);
  p.overstrained = ranged(r, "overstrained", p.overstrained);
  p.object_pushed = ranged(r, "object_pushed", p.object_pushed);
  p.not_robust = ranged(r, "not_robust", p.not_robust);
  p.object_shift_mm = ranged(r, "object_shift_mm", p.object_shift_mm);
  p.object_tilt_deg = ranged(r, "object_tilt_deg", p.object_tilt_deg);
  r.reject_unknown();
  return p;
}

std::vector<double> read_bound_vector(ConfigReader& r, const std::string& key, std::size_t dim,
                                      std::vector<double> fallback) {
  if (!r.has(key)) return fallback;
  const nlohmann::json& v = r.raw(key);
  std::vector<double> out;
  if (v.is_object() && dim == kGeneCount) {  // {"l1": .., ...}: named genes
    const auto named = genes_from_json(v, r.key_path(key)).to_array();
    return std::vector<double>(named.begin(), named.end());
  }
  if (!v.is_array() || v.size() != dim) {
    r.fail(key, "must be an array of " + std::to_string(dim) + " numbers" +
                    (dim == kGeneCount ? " or an object of the 8 named genes" : ""));
  }
  for (const auto& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) r.fail(key, "must hold finite numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

/// Gene bounds of the gripper must lie within the genes' physical ranges.
void check_physical_bound(const std::vector<double>& bound, const std::string& where) {
  std::array<double, kGeneCount> values{};
  std::copy(bound.begin(), bound.end(), values.begin());
  try {
    check_gene_ranges(Genes::from_array(values), where);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
}

Bounds analytic_bounds(const std::string& function, int dim) {
  const double half = function == "rosenbrock" ? 2.048 : 5.12;
  return Bounds{std::vector<double>(dim, -half), std::vector<double>(dim, half)};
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

std::string to_string(ContactModel model) {
  return model == ContactModel::kThesis ? "thesis" : "solid";
}

std::string to_string(FitnessKind kind) {
  return kind == FitnessKind::kThesis ? "thesis" : "holding";
}

std::span<const KeyRange> scenario_key_ranges() { return kKeyRanges; }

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

namespace {

/// `extra_genes`: environment values chosen by the optimiser (common/extra_genes.hpp). Appends
/// their bounds to s.bounds; every value in the bounds must give an environment that can be run.
void read_extra_genes(ConfigReader& r, Scenario& s) {
  const nlohmann::json& list = r.raw("extra_genes");
  const std::size_t most = extra_gene_keys().size();
  const std::string shape = "{\"key\", \"lower\", \"upper\"}";
  if (!list.is_array() || list.size() > most)
    r.fail("extra_genes", "must be an array of at most " + std::to_string(most) + " " + shape);
  std::string allowed;
  for (std::string_view key : extra_gene_keys())
    allowed += (allowed.empty() ? "" : ", ") + std::string(key);
  // The worst corner of the ranges: the lowest start height with the longest descent.
  double lowest_ground = s.environment.pos_ground_mm, longest_descent = s.environment.descent_mm;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string where = "extra_genes[" + std::to_string(i) + "]";
    if (!list[i].is_object()) r.fail(where, "must be an object " + shape);
    ConfigReader one(list[i], r.key_path(where));
    ExtraGene gene;
    gene.key = one.text("key", std::nullopt);
    const auto keys = extra_gene_keys();
    if (std::find(keys.begin(), keys.end(), gene.key) == keys.end()) {
      one.fail("key", "cannot be a gene; one of " + allowed +
                          " (what the robot chooses; the others are facts of the robot or world)");
    }
    for (const ExtraGene& earlier : s.extra_genes)
      if (earlier.key == gene.key) one.fail("key", "is already an extra gene");
    const PhysicalRange& range = range_of(gene.key);
    gene.lower = one.number_in("lower", std::nullopt, range);
    gene.upper = one.number_in("upper", std::nullopt, range);
    if (!(gene.lower < gene.upper)) one.fail("lower", "must be < upper");
    one.reject_unknown();
    if (gene.key == "environment.pos_ground_mm") lowest_ground = gene.lower;
    if (gene.key == "environment.descent_mm") longest_descent = gene.upper;
    s.extra_genes.push_back(gene);
    s.bounds.lower.push_back(gene.lower);
    s.bounds.upper.push_back(gene.upper);
  }
  if (!(longest_descent < lowest_ground)) {
    std::ostringstream problem;
    problem << "every design must keep environment.descent_mm < pos_ground_mm (E would hit the "
               "ground), but descent_mm reaches "
            << longest_descent << " and pos_ground_mm goes down to " << lowest_ground;
    r.fail("extra_genes", problem.str());
  }
}

}  // namespace

Scenario parse_scenario(const nlohmann::json& input, const std::vector<std::string>& overrides) {
  nlohmann::json doc = input;
  if (!doc.is_object()) throw ConfigError("scenario: must be a JSON object");
  for (const auto& o : overrides) apply_override(doc, o);

  ConfigReader r(doc, "");
  Scenario s;
  s.name = r.text("name", s.name);
  s.objective =
      r.choice("objective", s.objective,
               {"gripper", "sphere", "rastrigin", "rosenbrock", "rotated_ellipsoid", "synthetic"});
  s.seed =
      static_cast<std::uint64_t>(r.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
  s.timeout_s = ranged(r, "timeout_s", s.timeout_s);
  s.lift_threshold = ranged(r, "lift_threshold", s.lift_threshold);
  s.lift_safety = ranged(r, "lift_safety", s.lift_safety);
  {
    auto f = r.child("fault");
    s.fault.hang_probability = ranged(f, "hang_probability", 0.0);
    s.fault.crash_probability = ranged(f, "crash_probability", 0.0);
    f.reject_unknown();
  }

  if (s.is_gripper()) {
    s.dimension = static_cast<int>(r.integer("dimension", kGeneCount, kGeneCount, kGeneCount));
    if (r.has("objects")) {
      // One gripper for several objects: the first is `object` (the gene bounds and the
      // penalties follow it), the others must be lifted too (docs/robust.md).
      if (r.has("object")) r.fail("objects", "give either object or objects, not both");
      const nlohmann::json& list = r.raw("objects");
      if (!list.is_array() || list.empty() || list.size() > kMaxObjects)
        r.fail("objects", "must be an array of 1 to " + std::to_string(kMaxObjects) + " objects");
      for (std::size_t i = 0; i < list.size(); ++i) {
        if (!list[i].is_object())
          r.fail("objects", "entry " + std::to_string(i) + " must be an object");
        ConfigReader one(list[i], r.key_path("objects[" + std::to_string(i) + "]"));
        (i == 0 ? s.object : s.more_objects.emplace_back()) = read_object(one);
      }
    } else {
      auto obj = r.child("object");
      if (!r.has("object")) r.fail("object", "missing (required for objective gripper)");
      s.object = read_object(obj);
    }
    const bool stiff_object =
        s.object.type == ObjectType::kCylinder || s.object.type == ObjectType::kSphere;

    auto con = r.child("contact");
    s.contact.model = con.choice("model", "solid", {"solid", "thesis"}) == "thesis"
                          ? ContactModel::kThesis
                          : ContactModel::kSolid;
    const bool solid = s.contact.model == ContactModel::kSolid;
    s.contact.stiffness_n_m = ranged(con, "stiffness_n_m", stiff_object ? 1e5 : 1e4);
    s.contact.damping_n_s_m = ranged(con, "damping_n_s_m", 0.0);
    s.contact.points_per_tip = ranged_int(con, "points_per_tip", 8);
    s.contact.margin_mm = ranged(con, "margin_mm", s.contact.margin_mm);
    s.contact.descent_friction = con.boolean("descent_friction", solid);
    con.reject_unknown();

    auto env = r.child("environment");
    s.environment.pos_ground_mm = ranged(env, "pos_ground_mm", 90.0);
    s.environment.descent_mm = ranged(env, "descent_mm", 30.0);
    s.environment.speed_mm_s = ranged(env, "speed_mm_s", 8.0);
    s.environment.gravity_m_s2 = ranged(env, "gravity_m_s2", 9.81);
    s.environment.max_push_n = ranged(env, "max_push_n", solid ? EnvironmentSpec{}.max_push_n : kInf);
    if (s.environment.descent_mm >= s.environment.pos_ground_mm) {
      env.fail("descent_mm", "must be < environment.pos_ground_mm (E would hit the ground)");
    }
    env.reject_unknown();

    auto mat = r.child("material");
    s.material.youngs_modulus_pa = ranged(mat, "youngs_modulus_pa", 8.9e6);
    s.material.density_kg_m3 = ranged(mat, "density_kg_m3", 980.0);
    s.material.thickness_mm = ranged(mat, "thickness_mm", 7.0);
    s.material.damping = ranged(mat, "damping", 0.01);
    s.material.max_strain = ranged(mat, "max_strain", s.material.max_strain);
    mat.reject_unknown();

    auto el = r.child("elements");
    s.elements.upper = ranged_int(el, "upper", 5);
    if (s.elements.upper % 2 == 0) el.fail("upper", "must be odd (the middle element carries E)");
    s.elements.vertical = ranged_int(el, "vertical", 5);
    s.elements.tip = ranged_int(el, "tip", 3);
    el.reject_unknown();


    auto sim = r.child("simulation");
    SimulationSpec& sm = s.simulation;
    sm.time_step_s = ranged(sim, "time_step_s", sm.time_step_s);
    sm.settle_s = ranged(sim, "settle_s", sm.settle_s);
    sm.settle_step_factor = ranged(sim, "settle_step_factor", sm.settle_step_factor);
    sm.rest_speed_mm_s = ranged(sim, "rest_speed_mm_s", sm.rest_speed_mm_s);
    sm.approach_clearance_mm = ranged(sim, "approach_clearance_mm", sm.approach_clearance_mm);
    s.simulation.use_symmetry = sim.boolean("use_symmetry", s.simulation.use_symmetry);
    sim.reject_unknown();

    auto fit = r.child("fitness");
    s.fitness_kind = fit.choice("kind", "holding", {"holding", "thesis"}) == "thesis"
                         ? FitnessKind::kThesis
                         : FitnessKind::kHolding;
    fit.reject_unknown();

    auto pull = r.child("pullout");
    PulloutSpec& po = s.pullout;
    po.lift_mm = ranged(pull, "lift_mm", po.lift_mm);
    po.max_lift_mm = ranged(pull, "max_lift_mm", po.max_lift_mm);  // a shorter cap: one stroke
    po.speed_mm_s = ranged(pull, "speed_mm_s", s.environment.speed_mm_s);
    po.pull_speed_mm_s = ranged(pull, "pull_speed_mm_s", po.pull_speed_mm_s);
    po.slip_mm = ranged(pull, "slip_mm", po.slip_mm);
    po.travel_mm = ranged(pull, "travel_mm", po.travel_mm);
    po.joint_damping = ranged(pull, "joint_damping", po.joint_damping);
    pull.reject_unknown();

    auto bld = r.child("build");
    s.build.min_gap_mm = ranged(bld, "min_gap_mm", s.build.min_gap_mm);
    s.build.max_fold_share = ranged(bld, "max_fold_share", s.build.max_fold_share);
    s.build.layers = ranged_int(bld, "layers", s.build.layers);
    s.build.temperature_c = ranged(bld, "temperature_c", s.build.temperature_c);
    s.build.speed_mm_s = ranged(bld, "speed_mm_s", s.build.speed_mm_s);
    bld.reject_unknown();

    auto pen = r.child("penalties");
    s.penalties = read_penalties(pen, default_penalties(s.object.type));

    const Bounds derived = default_gene_bounds(s.object, s.environment, s.elements);
    auto b = r.child("bounds");
    s.bounds.lower = read_bound_vector(b, "lower", kGeneCount, derived.lower);
    s.bounds.upper = read_bound_vector(b, "upper", kGeneCount, derived.upper);
    b.reject_unknown();
    check_physical_bound(s.bounds.lower, b.key_path("lower"));
    check_physical_bound(s.bounds.upper, b.key_path("upper"));
    if (r.has("extra_genes")) read_extra_genes(r, s);
    s.dimension = static_cast<int>(kGeneCount + s.extra_genes.size());
    {
      auto rob = r.child("robustness");
      s.robustness.relative =
          rob.choice("mode", "relative", {"relative", "absolute"}) == "relative";
      auto pct = rob.child("relative_pct");
      for (std::size_t i = 0; i < kGeneCount; ++i) {
        const std::string gene(kGeneNames[i]);
        s.robustness.relative_pct[i] = ranged(pct, gene, s.robustness.relative_pct[i]);
      }
      pct.reject_unknown();
      auto dev = rob.child("deviations");
      for (std::size_t i = 0; i < kGeneCount; ++i) {
        const std::string gene(kGeneNames[i]);
        s.robustness.deviations[i] = ranged(dev, gene, s.robustness.deviations[i]);
      }
      dev.reject_unknown();
      s.robustness.samples =
          static_cast<int>(rob.integer("samples", s.robustness.samples, 0, 100000));
      s.robustness.seed = static_cast<std::uint64_t>(
          rob.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
      rob.reject_unknown();
    }
    {
      auto rb = r.child("robust");
      RobustSpec& spec = s.robust;
      spec.variants = ranged_int(rb, "variants", spec.variants);
      spec.score_share = rb.choice("score", "quantile", {"quantile", "share"}) == "share";
      spec.quantile = ranged(rb, "quantile", spec.quantile);
      spec.build_scale = ranged(rb, "build_scale", spec.build_scale);
      spec.offset_mm = ranged(rb, "offset_mm", spec.offset_mm);
      spec.size_pct = ranged(rb, "size_pct", spec.size_pct);
      spec.mass_pct = ranged(rb, "mass_pct", spec.mass_pct);
      spec.mu_pct = ranged(rb, "mu_pct", spec.mu_pct);
      spec.youngs_pct = ranged(rb, "youngs_pct", spec.youngs_pct);
      spec.seed = static_cast<std::uint64_t>(
          rb.integer("seed", 0, 0, std::numeric_limits<long long>::max()));
      if (spec.enabled() && s.fitness_kind != FitnessKind::kHolding)
        rb.fail("variants", "the robust objective scores F_hold: it needs fitness.kind holding");
      rb.reject_unknown();
    }
    if (r.has("example_genes")) {
      try {
        const Genes genes = genes_from_json(r.raw("example_genes"), "example_genes");
        check_gene_ranges(genes, "example_genes");
        s.example_genes = genes;
      } catch (const std::invalid_argument& e) {
        throw ConfigError(e.what());
      }
    }
  } else {
    s.dimension = static_cast<int>(r.integer("dimension", 8, 1, 10000));
    std::string function = s.objective;
    if (s.objective == "synthetic") {
      auto syn = r.child("synthetic");
      s.synthetic.function =
          syn.choice("function", "sphere", {"sphere", "rastrigin", "rosenbrock"});
      s.synthetic.mean_sleep_s = ranged(syn, "mean_sleep_s", 0.01);
      s.synthetic.distribution =
          syn.choice("distribution", "constant", {"constant", "exponential", "pareto"});
      s.synthetic.pareto_shape = ranged(syn, "pareto_shape", 1.5);
      syn.reject_unknown();
      function = s.synthetic.function;
    }
    const Bounds derived = analytic_bounds(function, s.dimension);
    auto b = r.child("bounds");
    s.bounds.lower = read_bound_vector(b, "lower", s.dimension, derived.lower);
    s.bounds.upper = read_bound_vector(b, "upper", s.dimension, derived.upper);
    b.reject_unknown();
  }
  for (std::size_t i = 0; i < s.bounds.lower.size(); ++i) {
    if (!(s.bounds.lower[i] < s.bounds.upper[i])) {
      throw ConfigError("bounds.lower[" + std::to_string(i) +
                        "] = " + std::to_string(s.bounds.lower[i]) + ": must be < bounds.upper[" +
                        std::to_string(i) + "] = " + std::to_string(s.bounds.upper[i]));
    }
  }

  auto ga = r.child("ga");
  s.ga = read_ga_options(ga, static_cast<std::size_t>(s.dimension));
  r.reject_unknown();
  s.source = doc.dump();
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open scenario file");
  // Read one byte past the limit, never more (a path such as /dev/zero has no end).
  std::string text(kMaxScenarioFileBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxScenarioFileBytes) {
    throw ConfigError(path + ": larger than the " + std::to_string(kMaxScenarioFileBytes) +
                      " bytes a scenario file may have");
  }
  if (json_nests_deeper_than(text)) throw ConfigError(path + ": " + json_depth_problem());
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) throw ConfigError(path + ": not valid JSON");
  try {
    return parse_scenario(doc, overrides);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

nlohmann::json Scenario::source_json() const { return nlohmann::json::parse(source); }

std::string scenario_hash(const Scenario& scenario) {
  std::uint64_t h = 14695981039346656037ULL;  // FNV-1a 64 offset basis (protocol version 2)
  for (unsigned char c : scenario.source) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace gripfarm
