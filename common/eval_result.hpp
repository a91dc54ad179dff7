#pragma once
// The outcome of one evaluation. Penalties, timeouts and crashes are ordinary results with a
// reason code; the default is a failed state so a forgotten assignment shows.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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
};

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

struct EvalResult {
  bool penalised{true};
  Reason reason{Reason::kCrashed};
  double fitness{0};
  double f_weight_n{0};
  double f_support_n{0};
  bool lift{false};
  bool simulated{false};  ///< false when a pre-check decided without simulating
  std::vector<ContactReport> contacts;
  Point2 tip_left_mm{}, tip_right_mm{};            ///< tip ends
  Point2 beam_end_left_mm{}, beam_end_right_mm{};  ///< bottom ends of the vertical beams
  Point2 drive_force_n{};    ///< force the robot exerts on the gripper at E, final state
  double ground_force_n{0};  ///< upward force of the table on the tips, final state
  long long steps{0};
  double sim_time_s{0};
  double wall_time_s{0};
};

/// A penalised result with no simulation data.
EvalResult penalty_result(Reason reason, double fitness, double lift_threshold);

/// The `gripfarm eval` output object (status, reason, fitness, ...).
nlohmann::json to_json(const EvalResult& result);
/// Strict inverse of to_json; throws std::invalid_argument naming the bad field.
EvalResult eval_result_from_json(const nlohmann::json& j);

}  // namespace gripfarm
