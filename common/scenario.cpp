#include "common/scenario.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "common/config_reader.hpp"
#include "common/json_limits.hpp"

namespace gripfarm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = std::numbers::pi / 180.0;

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
  o.mass_g = r.number("mass_g", std::nullopt, 0.0, std::nullopt, true);
  o.mu = r.number("mu", std::nullopt, 0.0, 10.0);
  switch (o.type) {
    case ObjectType::kCylinder:
    case ObjectType::kSphere:
      o.radius_mm = r.number("radius_mm", std::nullopt, 0.0, std::nullopt, true);
      break;
    case ObjectType::kPrism:
      o.height_mm = r.number("height_mm", std::nullopt, 0.0, std::nullopt, true);
      o.half_angle_deg = r.number("half_angle_deg", std::nullopt, 0.0, 89.0, true);
      break;
    case ObjectType::kBox:
      o.width_mm = r.number("width_mm", std::nullopt, 0.0, std::nullopt, true);
      o.height_mm = r.number("height_mm", std::nullopt, 0.0, std::nullopt, true);
      o.edge_radius_mm = r.number("edge_radius_mm", 0.0, 0.0);
      if (2 * o.edge_radius_mm > std::min(o.width_mm, o.height_mm)) {
        r.fail("edge_radius_mm", "must be <= half the smaller of width_mm and height_mm");
      }
      break;
    case ObjectType::kPolygon:
      o.points_mm = read_polygon(r);
      break;
  }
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
    p.low_enough_depth_mm = 6;
  }
  return p;
}

PenaltySpec read_penalties(ConfigReader& r, PenaltySpec p) {
  p.tip_crossing = r.number("tip_crossing", p.tip_crossing, 0.0);
  p.upper_edge_hit = r.number("upper_edge_hit", p.upper_edge_hit, 0.0);
  p.beam_crossing = r.number("beam_crossing", p.beam_crossing, 0.0);
  p.tips_crossing = r.number("tips_crossing", p.tips_crossing, 0.0);
  p.not_low_enough = r.number("not_low_enough", p.not_low_enough, 0.0);
  p.no_contact = r.number("no_contact", p.no_contact, 0.0);
  p.hits_ground = r.number("hits_ground", p.hits_ground, 0.0);
  p.ground_force_limit_n = r.number("ground_force_limit_n", p.ground_force_limit_n, 0.0);
  p.timeout = r.number("timeout", p.timeout, 0.0);
  p.crashed = r.number("crashed", p.crashed, 0.0);
  p.unstable = r.number("unstable", p.unstable, 0.0);
  p.no_grip = r.number("no_grip", p.no_grip, 0.0);
  p.low_enough_depth_mm = r.number("low_enough_depth_mm", p.low_enough_depth_mm, 0.0);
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

std::string to_string(FitnessKind kind) {
  return kind == FitnessKind::kThesis ? "thesis" : "holding";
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
  for (std::size_t i = 0; i < 6; ++i)
    lo[i] = std::max(lo[i], 0.1);  // lengths stay physical for any object
  return Bounds{lo, hi};
}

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
  s.timeout_s = r.number("timeout_s", s.timeout_s, 0.0, 86400.0, true);
  s.lift_threshold = r.number("lift_threshold", s.lift_threshold, 0.0, std::nullopt, true);
  {
    auto f = r.child("fault");
    s.fault.hang_probability = f.number("hang_probability", 0.0, 0.0, 1.0);
    s.fault.crash_probability = f.number("crash_probability", 0.0, 0.0, 1.0);
    f.reject_unknown();
  }

  if (s.is_gripper()) {
    s.dimension = static_cast<int>(r.integer("dimension", kGeneCount, kGeneCount, kGeneCount));
    auto obj = r.child("object");
    if (!r.has("object")) r.fail("object", "missing (required for objective gripper)");
    s.object = read_object(obj);
    const bool stiff_object =
        s.object.type == ObjectType::kCylinder || s.object.type == ObjectType::kSphere;

    auto env = r.child("environment");
    s.environment.pos_ground_mm = env.number("pos_ground_mm", 90.0, 0.0, std::nullopt, true);
    s.environment.descent_mm = env.number("descent_mm", 30.0, 0.0, std::nullopt, true);
    s.environment.speed_mm_s = env.number("speed_mm_s", 8.0, 0.0, std::nullopt, true);
    s.environment.gravity_m_s2 = env.number("gravity_m_s2", 9.81, 0.0);
    s.environment.max_push_n = env.number("max_push_n", kInf, 0.0, std::nullopt, true);
    if (s.environment.descent_mm >= s.environment.pos_ground_mm) {
      env.fail("descent_mm", "must be < environment.pos_ground_mm (E would hit the ground)");
    }
    env.reject_unknown();

    auto mat = r.child("material");
    s.material.youngs_modulus_pa = mat.number("youngs_modulus_pa", 8.9e6, 0.0, std::nullopt, true);
    s.material.density_kg_m3 = mat.number("density_kg_m3", 980.0, 0.0, std::nullopt, true);
    s.material.thickness_mm = mat.number("thickness_mm", 7.0, 0.0, std::nullopt, true);
    s.material.damping = mat.number("damping", 0.01, 0.0);
    mat.reject_unknown();

    auto el = r.child("elements");
    s.elements.upper = static_cast<int>(el.integer("upper", 5, 1, 99));
    if (s.elements.upper % 2 == 0) el.fail("upper", "must be odd (the middle element carries E)");
    s.elements.vertical = static_cast<int>(el.integer("vertical", 5, 1, 99));
    s.elements.tip = static_cast<int>(el.integer("tip", 3, 1, 99));
    el.reject_unknown();

    auto con = r.child("contact");
    s.contact.stiffness_n_m =
        con.number("stiffness_n_m", stiff_object ? 1e5 : 1e4, 0.0, std::nullopt, true);
    s.contact.damping_n_s_m = con.number("damping_n_s_m", 0.0, 0.0);
    s.contact.points_per_tip = static_cast<int>(con.integer("points_per_tip", 8, 1, 1000));
    s.contact.margin_mm = con.number("margin_mm", s.contact.margin_mm, 0.0, 1.0);
    con.reject_unknown();

    auto sim = r.child("simulation");
    s.simulation.time_step_s = sim.number("time_step_s", s.simulation.time_step_s, 0.0, 0.1, true);
    s.simulation.settle_s = sim.number("settle_s", s.simulation.settle_s, 0.0, 3600.0);
    s.simulation.settle_step_factor =
        sim.number("settle_step_factor", s.simulation.settle_step_factor, 1.0, 1000.0);
    s.simulation.rest_speed_mm_s =
        sim.number("rest_speed_mm_s", s.simulation.rest_speed_mm_s, 0.0, std::nullopt, true);
    s.simulation.approach_clearance_mm =
        sim.number("approach_clearance_mm", s.simulation.approach_clearance_mm, 0.0);
    s.simulation.use_symmetry = sim.boolean("use_symmetry", s.simulation.use_symmetry);
    sim.reject_unknown();

    auto fit = r.child("fitness");
    s.fitness_kind = fit.choice("kind", "holding", {"holding", "thesis"}) == "thesis"
                         ? FitnessKind::kThesis
                         : FitnessKind::kHolding;
    fit.reject_unknown();

    auto pull = r.child("pullout");
    PulloutSpec& po = s.pullout;
    po.lift_mm = pull.number("lift_mm", po.lift_mm, 0.0, 1000.0, true);
    po.speed_mm_s = pull.number("speed_mm_s", s.environment.speed_mm_s, 0.0, 1e4, true);
    po.pull_speed_mm_s = pull.number("pull_speed_mm_s", po.pull_speed_mm_s, 0.0, 1e4, true);
    po.slip_mm = pull.number("slip_mm", po.slip_mm, 0.0, 1000.0, true);
    po.travel_mm = pull.number("travel_mm", po.travel_mm, 0.0, 1e4, true);
    po.joint_damping = pull.number("joint_damping", po.joint_damping, 0.0, 1e3);
    pull.reject_unknown();

    auto pen = r.child("penalties");
    s.penalties = read_penalties(pen, default_penalties(s.object.type));

    const Bounds derived = default_gene_bounds(s.object, s.environment, s.elements);
    auto b = r.child("bounds");
    s.bounds.lower = read_bound_vector(b, "lower", kGeneCount, derived.lower);
    s.bounds.upper = read_bound_vector(b, "upper", kGeneCount, derived.upper);
    b.reject_unknown();
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      const bool length_or_width = i < 6;
      if (length_or_width && !(s.bounds.lower[i] > 0)) {
        b.fail("lower", std::string(kGeneNames[i]) + " must be > 0 mm");
      }
      if (!length_or_width && (s.bounds.lower[i] < -90 || s.bounds.upper[i] > 180)) {
        b.fail("lower", std::string(kGeneNames[i]) + " must lie within [-90, 180] deg");
      }
    }
    if (r.has("example_genes"))
      s.example_genes = genes_from_json(r.raw("example_genes"), "example_genes");
  } else {
    s.dimension = static_cast<int>(r.integer("dimension", 8, 1, 10000));
    std::string function = s.objective;
    if (s.objective == "synthetic") {
      auto syn = r.child("synthetic");
      s.synthetic.function =
          syn.choice("function", "sphere", {"sphere", "rastrigin", "rosenbrock"});
      s.synthetic.mean_sleep_s = syn.number("mean_sleep_s", 0.01, 0.0, 3600.0);
      s.synthetic.distribution =
          syn.choice("distribution", "constant", {"constant", "exponential", "pareto"});
      s.synthetic.pareto_shape = syn.number("pareto_shape", 1.5, 1.0, std::nullopt, true);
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
  s.source = doc;
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open scenario file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (json_nests_deeper_than(text)) throw ConfigError(path + ": " + json_depth_problem());
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) throw ConfigError(path + ": not valid JSON");
  try {
    return parse_scenario(doc, overrides);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

std::string scenario_hash(const Scenario& scenario) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : scenario.source.dump()) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace gripfarm
