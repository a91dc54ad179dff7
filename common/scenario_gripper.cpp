// The gripper's part of a scenario: its object(s), the physics (contact, environment, material,
// elements, simulation, pull-out), the build, the penalties, the gene bounds and extra genes, and
// the robustness checks. Each section's numbers are read through a table of its struct's
// members, whose in-class initialisers are the defaults.

#include <algorithm>
#include <array>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/extra_genes.hpp"
#include "common/scenario_reading.hpp"

namespace gripfarm {

namespace {

using scenario_reading::Field;
using scenario_reading::range_of;
using scenario_reading::ranged;
using scenario_reading::ranged_int;
using scenario_reading::read_fields;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// contact.stiffness_n_m's default for an object that is no cylinder or sphere (thesis: a box,
/// a prism or a polygon is softer in contact); the struct's is the cylinder's.
constexpr double kFlatObjectStiffnessNM = 1e4;

constexpr Field<ContactSpec> kContactFields[] = {
    {"stiffness_n_m", &ContactSpec::stiffness_n_m},
    {"damping_n_s_m", &ContactSpec::damping_n_s_m},
    {"points_per_tip", &ContactSpec::points_per_tip},
    {"margin_mm", &ContactSpec::margin_mm},
};

constexpr Field<EnvironmentSpec> kEnvironmentFields[] = {
    {"pos_ground_mm", &EnvironmentSpec::pos_ground_mm},
    {"descent_mm", &EnvironmentSpec::descent_mm},
    {"speed_mm_s", &EnvironmentSpec::speed_mm_s},
    {"gravity_m_s2", &EnvironmentSpec::gravity_m_s2},
    {"max_push_n", &EnvironmentSpec::max_push_n},
};

constexpr Field<MaterialSpec> kMaterialFields[] = {
    {"youngs_modulus_pa", &MaterialSpec::youngs_modulus_pa},
    {"density_kg_m3", &MaterialSpec::density_kg_m3},
    {"thickness_mm", &MaterialSpec::thickness_mm},
    {"damping", &MaterialSpec::damping},
    {"max_strain", &MaterialSpec::max_strain},
};

constexpr Field<SimulationSpec> kSimulationFields[] = {
    {"time_step_s", &SimulationSpec::time_step_s},
    {"settle_s", &SimulationSpec::settle_s},
    {"settle_step_factor", &SimulationSpec::settle_step_factor},
    {"rest_speed_mm_s", &SimulationSpec::rest_speed_mm_s},
    {"approach_clearance_mm", &SimulationSpec::approach_clearance_mm},
};

constexpr Field<PulloutSpec> kPulloutFields[] = {
    {"lift_mm", &PulloutSpec::lift_mm},
    {"max_lift_mm", &PulloutSpec::max_lift_mm},  // a shorter cap: one stroke
    {"speed_mm_s", &PulloutSpec::speed_mm_s},
    {"pull_speed_mm_s", &PulloutSpec::pull_speed_mm_s},
    {"slip_mm", &PulloutSpec::slip_mm},
    {"travel_mm", &PulloutSpec::travel_mm},
    {"joint_damping", &PulloutSpec::joint_damping},
};

constexpr Field<BuildSpec> kBuildFields[] = {
    {"min_gap_mm", &BuildSpec::min_gap_mm},
    {"max_fold_share", &BuildSpec::max_fold_share},
    {"layers", &BuildSpec::layers},
    {"temperature_c", &BuildSpec::temperature_c},
    {"speed_mm_s", &BuildSpec::speed_mm_s},
};

constexpr Field<PenaltySpec> kPenaltyFields[] = {
    {"tip_crossing", &PenaltySpec::tip_crossing},
    {"upper_edge_hit", &PenaltySpec::upper_edge_hit},
    {"beam_crossing", &PenaltySpec::beam_crossing},
    {"tips_crossing", &PenaltySpec::tips_crossing},
    {"not_low_enough", &PenaltySpec::not_low_enough},
    {"no_contact", &PenaltySpec::no_contact},
    {"hits_ground", &PenaltySpec::hits_ground},
    {"ground_force_limit_n", &PenaltySpec::ground_force_limit_n},
    {"timeout", &PenaltySpec::timeout},
    {"crashed", &PenaltySpec::crashed},
    {"unstable", &PenaltySpec::unstable},
    {"no_grip", &PenaltySpec::no_grip},
    {"low_enough_depth_mm", &PenaltySpec::low_enough_depth_mm},
    {"tip_gap", &PenaltySpec::tip_gap},
    {"folded", &PenaltySpec::folded},
    {"starts_inside", &PenaltySpec::starts_inside},
    {"push_limit", &PenaltySpec::push_limit},
    {"overstrained", &PenaltySpec::overstrained},
    {"object_pushed", &PenaltySpec::object_pushed},
    {"not_robust", &PenaltySpec::not_robust},
    {"object_shift_mm", &PenaltySpec::object_shift_mm},
    {"object_tilt_deg", &PenaltySpec::object_tilt_deg},
};

/// robust.* after `score` (`variants` and `score` come first).
constexpr Field<RobustSpec> kRobustFields[] = {
    {"quantile", &RobustSpec::quantile},     {"build_scale", &RobustSpec::build_scale},
    {"offset_mm", &RobustSpec::offset_mm},   {"size_pct", &RobustSpec::size_pct},
    {"mass_pct", &RobustSpec::mass_pct},     {"mu_pct", &RobustSpec::mu_pct},
    {"youngs_pct", &RobustSpec::youngs_pct},
};

/// The struct's penalties, or for a box the thesis' box fitness function's (appendix A.3).
PenaltySpec default_penalties(ObjectType type) {
  PenaltySpec p;
  if (type == ObjectType::kBox) {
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

/// robustness.*: the deviations `gripfarm robustness` checks.
void read_robustness(ConfigReader& r, RobustnessSpec& spec) {
  spec.relative = r.choice("mode", spec.relative ? "relative" : "absolute",
                           {"relative", "absolute"}) == "relative";
  auto pct = r.child("relative_pct");
  for (std::size_t i = 0; i < kGeneCount; ++i)
    spec.relative_pct[i] = ranged(pct, std::string(kGeneNames[i]), spec.relative_pct[i]);
  pct.reject_unknown();
  auto dev = r.child("deviations");
  for (std::size_t i = 0; i < kGeneCount; ++i)
    spec.deviations[i] = ranged(dev, std::string(kGeneNames[i]), spec.deviations[i]);
  dev.reject_unknown();
  spec.samples = static_cast<int>(r.integer("samples", spec.samples, 0, 100000));
  spec.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<long long>(spec.seed), 0,
                                                   std::numeric_limits<long long>::max()));
  r.reject_unknown();
}

/// robust.*: the first-try objective.
void read_robust(ConfigReader& r, RobustSpec& spec, FitnessKind fitness_kind) {
  spec.variants = ranged_int(r, "variants", spec.variants);
  spec.score_share = r.choice("score", spec.score_share ? "share" : "quantile",
                              {"quantile", "share"}) == "share";
  read_fields(r, spec, kRobustFields);
  spec.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<long long>(spec.seed), 0,
                                                   std::numeric_limits<long long>::max()));
  if (spec.enabled() && fitness_kind != FitnessKind::kHolding)
    r.fail("variants", "the robust objective scores F_hold: it needs fitness.kind holding");
  r.reject_unknown();
}

}  // namespace

std::string to_string(ContactModel model) {
  return model == ContactModel::kThesis ? "thesis" : "solid";
}

std::string to_string(FitnessKind kind) {
  return kind == FitnessKind::kThesis ? "thesis" : "holding";
}

void scenario_reading::read_gripper(ConfigReader& r, Scenario& s) {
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
  s.contact.model =
      con.choice("model", to_string(s.contact.model), {"solid", "thesis"}) == "thesis"
          ? ContactModel::kThesis
          : ContactModel::kSolid;
  const bool solid = s.contact.model == ContactModel::kSolid;
  if (!stiff_object) s.contact.stiffness_n_m = kFlatObjectStiffnessNM;
  read_fields(con, s.contact, kContactFields);
  s.contact.descent_friction = con.boolean("descent_friction", solid);  // the thesis had none
  con.reject_unknown();

  auto env = r.child("environment");
  if (!solid) s.environment.max_push_n = kInf;  // the thesis' position-controlled drive
  read_fields(env, s.environment, kEnvironmentFields);
  if (s.environment.descent_mm >= s.environment.pos_ground_mm) {
    env.fail("descent_mm", "must be < environment.pos_ground_mm (E would hit the ground)");
  }
  env.reject_unknown();

  auto mat = r.child("material");
  read_fields(mat, s.material, kMaterialFields);
  mat.reject_unknown();

  auto el = r.child("elements");
  s.elements.upper = ranged_int(el, "upper", s.elements.upper);
  if (s.elements.upper % 2 == 0) el.fail("upper", "must be odd (the middle element carries E)");
  s.elements.vertical = ranged_int(el, "vertical", s.elements.vertical);
  s.elements.tip = ranged_int(el, "tip", s.elements.tip);
  el.reject_unknown();

  auto sim = r.child("simulation");
  read_fields(sim, s.simulation, kSimulationFields);
  s.simulation.use_symmetry = sim.boolean("use_symmetry", s.simulation.use_symmetry);
  sim.reject_unknown();

  auto fit = r.child("fitness");
  s.fitness_kind =
      fit.choice("kind", to_string(s.fitness_kind), {"holding", "thesis"}) == "thesis"
          ? FitnessKind::kThesis
          : FitnessKind::kHolding;
  fit.reject_unknown();

  auto pull = r.child("pullout");
  s.pullout.speed_mm_s = s.environment.speed_mm_s;  // E lifts at its descent's speed
  read_fields(pull, s.pullout, kPulloutFields);
  pull.reject_unknown();

  auto bld = r.child("build");
  read_fields(bld, s.build, kBuildFields);
  bld.reject_unknown();

  auto pen = r.child("penalties");
  s.penalties = default_penalties(s.object.type);
  read_fields(pen, s.penalties, kPenaltyFields);
  pen.reject_unknown();

  const Bounds derived = default_gene_bounds(s.object, s.environment, s.elements);
  auto b = r.child("bounds");
  s.bounds.lower = read_bound_vector(b, "lower", kGeneCount, derived.lower);
  s.bounds.upper = read_bound_vector(b, "upper", kGeneCount, derived.upper);
  b.reject_unknown();
  check_physical_bound(s.bounds.lower, b.key_path("lower"));
  check_physical_bound(s.bounds.upper, b.key_path("upper"));
  if (r.has("extra_genes")) read_extra_genes(r, s);
  s.dimension = static_cast<int>(kGeneCount + s.extra_genes.size());
  auto rob = r.child("robustness");
  read_robustness(rob, s.robustness);
  auto rb = r.child("robust");
  read_robust(rb, s.robust, s.fitness_kind);
  if (r.has("example_genes")) {
    try {
      const Genes genes = genes_from_json(r.raw("example_genes"), "example_genes");
      check_gene_ranges(genes, "example_genes");
      s.example_genes = genes;
    } catch (const std::invalid_argument& e) {
      throw ConfigError(e.what());
    }
  }
}

}  // namespace gripfarm
