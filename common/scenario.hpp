#pragma once
// A scenario: everything one optimisation or evaluation needs — object, environment, material,
// contact model, penalties, bounds, optimiser options and timeout. Loaded strictly from JSON
// (docs/scenario.md lists every key with unit and default). Thesis units (mm, deg, g) live here;
// the simulation converts to SI.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/bounds.hpp"
#include "common/ga_options.hpp"
#include "common/genes.hpp"
#include "common/physical_range.hpp"

namespace gripfarm {

enum class ObjectType { kCylinder, kSphere, kPrism, kBox, kPolygon };
std::string to_string(ObjectType type);

struct ObjectSpec {
  ObjectType type{ObjectType::kCylinder};
  double mass_g{10};
  double mu{0.72};       ///< friction between the glue and the object
  double table_mu{0.3};  ///< friction between the object and the table it stands on
  double radius_mm{23.6};                        ///< cylinder, sphere
  double height_mm{31};                          ///< prism, box
  double half_angle_deg{45};                     ///< prism: half the apex angle
  double width_mm{28};                           ///< box
  double edge_radius_mm{0};                      ///< box (the thesis' box: 3)
  std::vector<std::array<double, 2>> points_mm;  ///< polygon: closed contour, any orientation
  /// Where the object stands: its contour shifted by this along x, away from the gripper's axis
  /// (a placement error; the robust objective draws it). Not mirror-symmetric unless 0.
  double offset_mm{0};

  bool operator==(const ObjectSpec&) const = default;
};

struct EnvironmentSpec {
  double pos_ground_mm{90};  ///< start height of the attachment point E above the ground
  double descent_mm{30};     ///< C: how far E is driven down
  double speed_mm_s{8};      ///< v
  double gravity_m_s2{9.81};
  /// The robot's force limit (N): a design that needs a larger push to reach the lowest position
  /// fails with `push_limit`. 2 N in the solid contact model (docs/model.md: a small arm like the
  /// thesis'); infinity (the thesis' position-controlled drive) in the thesis model.
  double max_push_n{2.0};

  bool operator==(const EnvironmentSpec&) const = default;
};

struct MaterialSpec {
  double youngs_modulus_pa{8.9e6};
  double density_kg_m3{980};
  double thickness_mm{7};
  double damping{0.01};  ///< torsional joint damping, N·m·s/rad
  /// Largest bending strain a joint may see while the gripper is placed and lifted (`overstrained`
  /// beyond; in the pull F_hold is the load held up to it). docs/model.md gives the source.
  double max_strain{0.02};

  bool operator==(const MaterialSpec&) const = default;
};

struct ElementCounts {
  int upper{5};     ///< top beam (odd: the middle element carries E)
  int vertical{5};  ///< each vertical beam
  int tip{3};       ///< each tip

  bool operator==(const ElementCounts&) const = default;
};

/// Which contact model the simulation uses (docs/model.md, "Contact").
enum class ContactModel {
  /// Every element a solid capsule of its width, touching the object, the table and the other
  /// half (the mirror plane) during the whole simulation; the object free on the table.
  kSolid,
  /// The thesis' model: only tip samples touch, the object is fixed during the descent, no
  /// friction before the pull-out; for reproducing the thesis' runs.
  kThesis,
};
std::string to_string(ContactModel model);

struct ContactSpec {
  ContactModel model{ContactModel::kSolid};
  double stiffness_n_m{1e5};
  double damping_n_s_m{0};
  int points_per_tip{8};  ///< thesis model only: samples per tip
  /// A contact row is made this far before touching (it pushes only once the point is inside).
  double margin_mm{0.01};
  /// Solid model: friction between the glue and the object during the descent and the hold too
  /// (the thesis had it off there; docs/model.md).
  bool descent_friction{true};

  bool operator==(const ContactSpec&) const = default;
};

struct SimulationSpec {
  double time_step_s{0.01};
  /// Longest hold at the lowest position; the hold ends earlier once the gripper is at rest.
  double settle_s{10.0};
  /// The hold is stepped at time_step_s times this factor (implicit springs allow it).
  double settle_step_factor{5.0};
  /// At rest: no element centre moves faster than this.
  double rest_speed_mm_s{0.01};
  /// The free descent is skipped down to this clearance above the first contact.
  double approach_clearance_mm{3.0};
  /// Simulate one half and mirror it when design and object are mirror-symmetric.
  bool use_symmetry{true};

  bool operator==(const SimulationSpec&) const = default;
};

/// What the optimiser minimises (docs/model.md, "Fitness").
enum class FitnessKind {
  kHolding,  ///< F_weight / F_hold from the simulated pull-out (GripFarm's default)
  kThesis,   ///< F_weight / F_support, the thesis' force-closure formula (MODEL.md §4)
};
std::string to_string(FitnessKind kind);

/// The pull-out test after the hold (docs/model.md, "The pull-out"): friction on, the object
/// free, E raised, then the object pulled down out of the gripper.
struct PulloutSpec {
  /// The robot raises E in strokes of this length (cosine profile, then at rest) until the object
  /// has left the table, at most max_lift_mm in all.
  double lift_mm{3};
  double max_lift_mm{30};      ///< the longest lift; an object still on the table then is pulled
                               ///< out of a gripper that never carried it
  double speed_mm_s{8};        ///< E's speed during the lift (the descent's, by default)
  double pull_speed_mm_s{10};  ///< the object is pulled out of the gripper at this speed
  double slip_mm{1};  ///< slipped out: pulled this far on without the gripper taking 1 % more load
  double travel_mm{60};     ///< longest pull; the test ends earlier once contact is lost
  double joint_damping{0};  ///< N·m·s/rad during lift and pull (quasi-static: see docs)

  bool operator==(const PulloutSpec&) const = default;
};

/// Fitness given to designs that cannot be built or cannot work, each with its reason code.
struct PenaltySpec {
  double tip_crossing{370};    ///< pre-check: the tips would cross before any contact
  double upper_edge_hit{100};  ///< beams reach into the object (pre- and post-check)
  double beam_crossing{380};   ///< post-check: a vertical beam crossed the centre line
  double tips_crossing{380};   ///< post-check: right tip end left of the left tip end
  double not_low_enough{70};   ///< post-check: beam ends not low enough to hold the object
  double no_contact{350};      ///< post-check: no supporting force at all
  double hits_ground{
      360};              ///< post-check: tips press into the table harder than ground_force_limit_n
  double timeout{40};    ///< the thesis' timer: simulation exceeded timeout_s
  double crashed{40};    ///< the simulation process died twice
  double unstable{400};  ///< the simulation produced non-finite values
  /// Holding fitness: the pull-out found (almost) no holding force, F_hold <= F_weight / no_grip.
  /// The fitness is no_grip + a grade in [0, 1) (docs/model.md), so designs that hold nothing
  /// still rank; below every check's penalty, so a design that passes the checks ranks first.
  double no_grip{60};
  /// not_low_enough fires when a beam end stays above object top minus this depth (mm).
  double low_enough_depth_mm{0};
  double ground_force_limit_n{0.01};
  // Solid contact model (docs/model.md, "A gripper you can build"). Each of these is graded: the
  // penalty plus a grade in [0, 1) that grows with the violation, so the optimiser can climb out.
  double tip_gap{370};        ///< pre-check: the tips' inner edges closer than build.min_gap_mm
  double folded{380};         ///< pre-check: a beam folds back onto the one it joins
  double starts_inside{390};  ///< pre-check: an element overlaps the object at the start pose
  double push_limit{65};      ///< the robot would need more than environment.max_push_n
  double overstrained{66};    ///< a joint bent beyond material.max_strain before the pull
  double object_pushed{75};   ///< the gripper pushed the object away or tipped it over
  double not_robust{60};      ///< robust objective: too few variants hold (docs/robust.md)
  double object_shift_mm{5};  ///< object_pushed: largest sideways shift of the object
  double object_tilt_deg{10};  ///< object_pushed: largest rotation of the object

  bool operator==(const PenaltySpec&) const = default;
};

/// How the gripper is built (the build sheet, docs/report.md): the thesis' settings by default.
struct BuildSpec {
  /// Solid model: the tips' inner edges keep at least this gap at rest, or the robot would build
  /// one fused ring (`tip_gap`).
  double min_gap_mm{1.0};
  /// Solid model: at an acute corner (shoulder or knee), at most this share of either beam may lie
  /// inside the other's glue; beyond it the robot lays one fused beam, not two (`folded`).
  double max_fold_share{0.5};
  int layers{10};             ///< layers of glue laid on top of each other
  double temperature_c{145};  ///< glue temperature at the nozzle, deg C
  double speed_mm_s{0.5};     ///< travel speed of the glue gun while laying a layer

  bool operator==(const BuildSpec&) const = default;
};

/// Deliberate faults for testing the farm (all off by default); decided per genes so they are
/// reproducible.
struct FaultSpec {
  double hang_probability{0};   ///< evaluation never returns (tests timeout handling)
  double crash_probability{0};  ///< evaluation aborts the process (tests crash handling)

  bool operator==(const FaultSpec&) const = default;
};

/// Analytic objectives for exercising optimisers and the farm without the simulator.
struct SyntheticSpec {
  std::string function{"sphere"};  ///< sphere | rastrigin | rosenbrock
  double mean_sleep_s{0.01};
  std::string distribution{"constant"};  ///< constant | exponential | pareto (heavy-tailed)
  double pareto_shape{1.5};

  bool operator==(const SyntheticSpec&) const = default;
};

/// `gripfarm robustness` (docs/robustness.md): how far a built gripper's genes may be off (the
/// thesis' measured build deviations, MODEL.md §8, mm or deg per gene in gene order) and how
/// many random designs inside that box it checks besides the 2^8 corners.
struct RobustnessSpec {
  /// `relative` (default): gene i may be off by relative_pct[i] % of its nominal value, the
  /// thesis' relative column; `absolute`: by deviations[i] (mm or deg, its other column, which
  /// are one build's measured errors rather than tolerances: docs/robustness.md).
  bool relative{true};
  std::array<double, kGeneCount> relative_pct{10, 43, 12, 25, 9.5, 40, 2, 1};
  std::array<double, kGeneCount> deviations{0.5, 5, 1, 2, 0.5, 4, 0.3, 0.4};
  /// The deviation of gene i around `nominal` (mm or deg).
  double deviation(std::size_t i, double nominal) const {
    return relative ? relative_pct[i] / 100 * (nominal < 0 ? -nominal : nominal) : deviations[i];
  }
  int samples{64};
  std::uint64_t seed{1};  ///< of the samples inside the box

  bool operator==(const RobustnessSpec&) const = default;
};

/// The first-try objective (docs/robust.md): every design is simulated on `variants` variants
/// of the build, the placement, the object and the glue, drawn once per run from `seed` (common
/// random numbers: the same variants for every design), and scored by a low quantile of their
/// safety factors. Each variant is a job of its own. Off (nominal objective) with variants 0.
struct RobustSpec {
  int variants{0};
  /// `quantile`: the safety factor that all but `quantile` of the variants reach; `share`: how
  /// many variants do not lift (docs/robust.md).
  bool score_share{false};
  /// The score is the safety factor that all but this share of the variants reach; a design
  /// lifts when at most this share of its variants do not.
  double quantile{0.1};
  /// Build error of gene i: uniform within ± build_scale × robustness.relative_pct[i] % of it.
  double build_scale{1};
  double offset_mm{1};     ///< placement: the object stands uniform within ± this off the axis
  double size_pct{5};      ///< object size (radius, width, height, polygon) ± this %
  double mass_pct{10};     ///< object mass ± this %
  double mu_pct{20};       ///< glue–object friction ± this %
  double youngs_pct{20};   ///< the glue's Young's modulus ± this % (it depends on temperature)
  std::uint64_t seed{0};   ///< of the variants; 0: the scenario's seed
  bool enabled() const { return variants > 0; }

  bool operator==(const RobustSpec&) const = default;
};

/// An environment value the optimiser chooses (common/extra_genes.hpp, docs/scenario.md): gene
/// 8 + i of a design is scenario.extra_genes[i], within [lower, upper].
struct ExtraGene {
  std::string key;  ///< "environment.pos_ground_mm", ...
  double lower{0};
  double upper{0};

  bool operator==(const ExtraGene&) const = default;
};

/// The most objects one scenario may list.
inline constexpr std::size_t kMaxObjects = 16;

struct Scenario {
  std::string name{"unnamed"};
  std::string objective{"gripper"};  ///< gripper | sphere | rastrigin | rosenbrock | synthetic
  int dimension{8};
  ObjectSpec object;
  /// `objects` beyond the first (which is `object`): the same gripper must lift each of them.
  std::vector<ObjectSpec> more_objects;
  EnvironmentSpec environment;
  MaterialSpec material;
  ElementCounts elements;
  ContactSpec contact;
  SimulationSpec simulation;
  PenaltySpec penalties;
  FitnessKind fitness_kind{FitnessKind::kHolding};
  PulloutSpec pullout;
  BuildSpec build;
  double lift_threshold{16};  ///< thesis kind: lift when fitness <= this (the thesis' ×16)
  /// Holding kind: lift when F_hold >= lift_safety × F_weight (docs/model.md).
  double lift_safety{1};
  double timeout_s{10};
  /// Gripper only: values beyond the eight genes (dimension = 8 + their number); their bounds
  /// are the last entries of `bounds`.
  std::vector<ExtraGene> extra_genes;
  Bounds bounds;
  GaOptions ga;
  std::uint64_t seed{1};
  std::optional<Genes> example_genes;
  RobustnessSpec robustness;  ///< gripper only
  RobustSpec robust;          ///< gripper only
  FaultSpec fault;
  SyntheticSpec synthetic;

  /// The validated document (overrides applied) as compact JSON text, keys sorted: the bytes
  /// scenario_hash() hashes and a jobs message carries to the workers.
  std::string source;
  /// `source` as a JSON document (e.g. for a run's snapshot, or to derive another scenario).
  nlohmann::json source_json() const;

  bool is_gripper() const { return objective == "gripper"; }
};

/// One numeric scenario key (dotted path) and the range its value must lie in.
struct KeyRange {
  std::string_view key;
  PhysicalRange range;
};

/// Every numeric scenario key with its physical range (docs/scenario.md), the one place the
/// ranges are written down: parse_scenario reads every number through it, so no value the
/// simulation was not built for reaches it. Integers are listed with integral ends.
std::span<const KeyRange> scenario_key_ranges();

/// Parses a scenario document; `overrides` are "dotted.key=value" strings (value as JSON, else
/// as a string) applied before validation. Throws ConfigError naming the key and the problem.
Scenario parse_scenario(const nlohmann::json& document,
                        const std::vector<std::string>& overrides = {});
/// Largest scenario file load_scenario() reads (1 MiB; the bundled ones are a few KiB).
inline constexpr std::size_t kMaxScenarioFileBytes = std::size_t{1} << 20;
/// Reads (at most kMaxScenarioFileBytes, else ConfigError) and parses a file; errors are
/// prefixed with the file name.
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});

/// Thesis-style default gene bounds derived from the object and environment (MODEL.md §6).
Bounds default_gene_bounds(const ObjectSpec& object, const EnvironmentSpec& env,
                           const ElementCounts& counts);

/// Stable 64-bit FNV-1a hash of the canonical scenario document, as hex.
std::string scenario_hash(const Scenario& scenario);

}  // namespace gripfarm
