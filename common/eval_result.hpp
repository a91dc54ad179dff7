#pragma once
// The outcome of one evaluation. Penalties, timeouts and crashes are ordinary results with a
// reason code; the default is a failed state so a forgotten assignment shows.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace gripfarm {

/// Why a result carries a penalty fitness instead of F_weight / F_support.
enum class Reason {
  kNone,          ///< not penalised
  kTipCrossing,   ///< pre-check: tips would cross (no simulation run)
  kUpperEdgeHit,  ///< beams reach into the object
  kBeamCrossing,  ///< a vertical beam crossed the centre line
  kTipsCrossing,  ///< the tip ends crossed each other
  kNotLowEnough,  ///< beam ends not low enough to hold the object
  kNoContact,     ///< no supporting force (the thesis' Inf)
  kHitsGround,    ///< the tips press into the table the object stands on
  kTimeout,       ///< exceeded the wall-clock limit and was killed
  kCrashed,       ///< the evaluating process died
  kUnstable,      ///< non-finite or runaway values, or a jammed final state (docs/model.md)
  kNoGrip,        ///< holding fitness: the pull-out found no holding force (F_hold = 0)
  kLost,          ///< no answer came back: re-queued past the coordinator's limit (docs/farm.md)
  // The solid contact model's checks (docs/model.md, "A gripper you can build"); all graded.
  kTipGap,        ///< pre-check: the tips' inner edges closer than build.min_gap_mm at rest
  kStartsInside,  ///< pre-check: an element overlaps the object at the start pose
  kPushLimit,     ///< the robot would have to push harder than environment.max_push_n
  kOverstrained,  ///< a joint bent beyond material.max_strain while placing or lifting
  kObjectPushed,  ///< the gripper pushed the object away or tipped it over
  kNotRobust,     ///< robust objective: too few of a design's variants hold (coordinator only)
  kFolded,        ///< pre-check: a beam folds back onto the one it joins (fused, not built)
};
/// The last Reason (for range checks of stored codes).
inline constexpr Reason kLastReason = Reason::kFolded;

/// True for the reasons whose fitness is the penalty plus a grade in [0, 1) (`EvalResult::grade`).
bool graded_reason(Reason reason);

/// Machine-readable code, e.g. "tip_crossing"; kNone gives "".
std::string reason_code(Reason reason);
/// Inverse of reason_code; nullopt for an unknown code.
std::optional<Reason> reason_from_code(const std::string& code);

using Point2 = std::array<double, 2>;

/// One sampled tip point touching the object at the final (lowest) state.
struct ContactReport {
  std::string side;          ///< "left" | "right"
  int index{0};              ///< sample index along the tip, 0 at its root
  Point2 position_mm{};      ///< world position (x right, y up, ground y = 0)
  double depth_mm{0};        ///< penetration into the object
  double normal_force_n{0};  ///< F_n >= 0
  Point2 normal{};           ///< unit direction of the force the gripper exerts on the object
  Point2 tangent{};          ///< unit contact tangent
  double support_n{0};       ///< this contact's share of F_support
};

/// How the pull-out test ended (docs/model.md, "The pull-out").
struct PulloutReport {
  bool done{false};    ///< false when the design never reached the pull-out
  bool lifted{false};  ///< the object left the table with the gripper during the lift
  /// How the pull ended: "slip" (pulled slip_mm on without the load rising), "contact_lost",
  /// "beam_inside" (a beam reached into the object, which only the tips can touch), or "travel"
  /// (travel_mm reached).
  std::string end;
  double travel_mm{0};       ///< how far the object was pulled
  double peak_travel_mm{0};  ///< where the load peaked (F_hold)
  double slip_mm{0};         ///< largest slide of any contact
  double peak_normal_n{0};   ///< sum of the contacts' normal forces on the object at the peak
  /// At the peak: the normal forces' upward share of the load; the rest is friction.
  double peak_normal_up_n{0};
  double grade{0};  ///< no_grip designs: the grade added to the penalty, in [0, 1)
  double lift_mm{0};       ///< how far the robot raised E before the pull
  double last_rise_mm{0};  ///< pull travel at which the load last rose (the slip rule's clock)
};

/// The largest bending strain of any joint and where it happened (docs/model.md, "Strain").
struct StrainReport {
  double max_strain{0};     ///< ε = M·(w/2)/(E·I) at the thinner side of the joint
  double max_stress_pa{0};  ///< E·ε
  std::string phase;        ///< "descent" | "hold" | "lift" | "pull" ("" if never bent)
  std::string side;         ///< "left" | "right"
  int joint{0};             ///< the joint at the start of element `joint` of that half's chain
  double time_s{0};
};

/// Wall time of each simulated phase, s (not part of the physics; for the benchmarks).
struct PhaseTimes {
  double descent_s{0}, hold_s{0}, lift_s{0}, pull_s{0};
};

struct EvalResult {
  bool penalised{true};
  Reason reason{Reason::kCrashed};
  double fitness{0};  ///< what the optimiser minimises: per the scenario's fitness.kind
  double f_weight_n{0};
  double f_support_n{0};     ///< the thesis' supporting force at the final (lowest) state
  double thesis_fitness{0};  ///< F_weight / F_support, or the penalty (any fitness.kind)
  double f_hold_n{0};        ///< the largest load the gripper held in the pull-out
  double safety_factor{0};   ///< F_hold / F_weight
  bool holds_2d{false};      ///< F_hold >= F_weight: the 2D slice alone holds the object
  /// Holding kind: F_hold >= lift_safety × F_weight; thesis kind: fitness <= lift_threshold.
  bool lift{false};
  /// Graded reasons (graded_reason): the share in [0, 1) added to the penalty; 0 otherwise.
  double grade{0};
  StrainReport strain;
  /// The object's pose at the held state relative to where it stood (solid model: it is free).
  double object_shift_mm{0}, object_tilt_deg{0};
  PulloutReport pullout;
  PhaseTimes phase_wall;
  bool simulated{false};  ///< false when a pre-check decided without simulating
  std::vector<ContactReport> contacts;
  Point2 tip_left_mm{}, tip_right_mm{};            ///< tip ends
  Point2 beam_end_left_mm{}, beam_end_right_mm{};  ///< bottom ends of the vertical beams
  Point2 drive_force_n{};    ///< force the robot exerts on the gripper at E, final state
  double peak_push_n{0};     ///< largest downward push of the robot while placing the gripper
  double ground_force_n{0};  ///< upward force of the table on the tips, final state
  long long steps{0};
  long long solver_warnings{0};  ///< steps whose LCP ODE reported degenerate (docs/model.md)
  double sim_time_s{0};
  double wall_time_s{0};
};

/// A penalised result with no simulation data; it never lifts.
EvalResult penalty_result(Reason reason, double fitness);
/// A penalised result of a graded reason: fitness = penalty + grade, grade in [0, 1).
EvalResult graded_penalty_result(Reason reason, double penalty, double grade);
/// Maps a violation v >= 0 of a check onto [0, 1): v / (v + scale). Larger violations grade worse.
double violation_grade(double violation, double scale);

/// The `gripfarm eval` output object (status, reason, fitness, ...).
nlohmann::json to_json(const EvalResult& result);
/// Strict inverse of to_json; throws std::invalid_argument naming the bad field.
EvalResult eval_result_from_json(const nlohmann::json& j);
/// What a coordinator reads of a result besides its status, reason, fitness and wall time: the
/// plausibility rule's forces, grades and flags, --verify-share's `steps`, the cache's and the
/// journal's figures (docs/protocol.md, "diagnostics"). The C++ worker and its evaluation child
/// send only these; the rest of to_json (contacts, the pull-out's detail, strain, tips and beam
/// ends, phase times: 89 % of a gripper result's bytes) stays with `gripfarm eval`.
nlohmann::json verdict_json(const EvalResult& result);

}  // namespace gripfarm
