#include "common/eval_result.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

namespace gripfarm {

namespace {

constexpr std::array<std::pair<Reason, const char*>, 20> kReasonCodes{{
    {Reason::kNone, ""},
    {Reason::kTipCrossing, "tip_crossing"},
    {Reason::kUpperEdgeHit, "upper_edge_hit"},
    {Reason::kBeamCrossing, "beam_crossing"},
    {Reason::kTipsCrossing, "tips_crossing"},
    {Reason::kNotLowEnough, "not_low_enough"},
    {Reason::kNoContact, "no_contact"},
    {Reason::kHitsGround, "hits_ground"},
    {Reason::kTimeout, "timeout"},
    {Reason::kCrashed, "crashed"},
    {Reason::kUnstable, "unstable"},
    {Reason::kNoGrip, "no_grip"},
    {Reason::kLost, "lost"},
    {Reason::kTipGap, "tip_gap"},
    {Reason::kStartsInside, "starts_inside"},
    {Reason::kPushLimit, "push_limit"},
    {Reason::kOverstrained, "overstrained"},
    {Reason::kObjectPushed, "object_pushed"},
    {Reason::kNotRobust, "not_robust"},
    {Reason::kFolded, "folded"},
}};

nlohmann::json point(const Point2& p) { return nlohmann::json::array({p[0], p[1]}); }

const nlohmann::json& field(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw std::invalid_argument(std::string("result.") + key + ": missing");
  return *it;
}

double finite(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = field(j, key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    throw std::invalid_argument(std::string("result.") + key + ": must be a finite number");
  }
  return v.get<double>();
}

Point2 read_point(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
    throw std::invalid_argument(where + ": must be [x, y]");
  }
  return {v[0].get<double>(), v[1].get<double>()};
}

}  // namespace

std::string reason_code(Reason reason) {
  for (const auto& [r, code] : kReasonCodes) {
    if (r == reason) return code;
  }
  return "unknown";
}

std::optional<Reason> reason_from_code(const std::string& code) {
  for (const auto& [r, c] : kReasonCodes) {
    if (code == c && r != Reason::kNone) return r;
  }
  return std::nullopt;
}

bool graded_reason(Reason reason) {
  switch (reason) {
    case Reason::kTipGap:
    case Reason::kStartsInside:
    case Reason::kPushLimit:
    case Reason::kOverstrained:
    case Reason::kObjectPushed:
    case Reason::kNoGrip:
    case Reason::kNotRobust:
    case Reason::kFolded:
      return true;
    default:
      return false;
  }
}

double violation_grade(double violation, double scale) {
  if (!(violation > 0)) return 0.0;
  if (!(scale > 0)) return 0.5;
  if (std::isinf(violation)) return std::nextafter(1.0, 0.0);  // inf / inf would be NaN
  const double g = violation / (violation + scale);
  return std::min(g, std::nextafter(1.0, 0.0));
}

EvalResult graded_penalty_result(Reason reason, double penalty, double grade) {
  EvalResult r = penalty_result(reason, penalty + grade);
  r.grade = grade;
  return r;
}

EvalResult penalty_result(Reason reason, double fitness) {
  EvalResult r;
  r.penalised = true;
  r.reason = reason;
  r.fitness = fitness;
  r.thesis_fitness = fitness;
  r.lift = false;  // a design that cannot be built or cannot work lifts nothing, whatever kind
  return r;
}

nlohmann::json verdict_json(const EvalResult& r) {
  return {{"f_weight_n", r.f_weight_n},
          {"f_support_n", r.f_support_n},
          {"thesis_fitness", r.thesis_fitness},
          {"f_hold_n", r.f_hold_n},
          {"safety_factor", r.safety_factor},
          {"holds_2d", r.holds_2d},
          {"lift", r.lift},
          {"pullout", {{"done", r.pullout.done}, {"grade", r.pullout.grade}}},
          {"grade", r.grade},
          {"simulated", r.simulated},
          {"steps", r.steps}};
}

nlohmann::json to_json(const EvalResult& r) {
  nlohmann::json contacts = nlohmann::json::array();
  for (const auto& c : r.contacts) {
    contacts.push_back({{"side", c.side},
                        {"index", c.index},
                        {"position_mm", point(c.position_mm)},
                        {"depth_mm", c.depth_mm},
                        {"normal_force_n", c.normal_force_n},
                        {"normal", point(c.normal)},
                        {"tangent", point(c.tangent)},
                        {"support_n", c.support_n}});
  }
  // The verdict's fields, then the rest (objects keep their keys sorted: the order added is moot).
  nlohmann::json out = verdict_json(r);
  out.update(nlohmann::json{
      {"status", r.penalised ? "penalty" : "ok"},
      {"reason", r.penalised ? nlohmann::json(reason_code(r.reason)) : nlohmann::json(nullptr)},
      {"fitness", r.fitness},
      {"max_strain", r.strain.max_strain},
      {"strain",
       {{"max_stress_pa", r.strain.max_stress_pa},
        {"phase", r.strain.phase},
        {"side", r.strain.side},
        {"joint", r.strain.joint},
        {"time_s", r.strain.time_s}}},
      {"object_shift_mm", r.object_shift_mm},
      {"object_tilt_deg", r.object_tilt_deg},
      {"phase_wall_s",
       {{"descent", r.phase_wall.descent_s},
        {"hold", r.phase_wall.hold_s},
        {"lift", r.phase_wall.lift_s},
        {"pull", r.phase_wall.pull_s}}},
      {"contacts", contacts},
      {"tips_mm", {{"left", point(r.tip_left_mm)}, {"right", point(r.tip_right_mm)}}},
      {"beam_ends_mm",
       {{"left", point(r.beam_end_left_mm)}, {"right", point(r.beam_end_right_mm)}}},
      {"drive_force_n", point(r.drive_force_n)},
      {"peak_push_n", r.peak_push_n},
      {"ground_force_n", r.ground_force_n},
      {"solver_warnings", r.solver_warnings},
      {"sim_time_s", r.sim_time_s},
      {"wall_time_s", r.wall_time_s},
  });
  out["pullout"].update(nlohmann::json{{"lifted", r.pullout.lifted},
                                       {"end", r.pullout.end},
                                       {"travel_mm", r.pullout.travel_mm},
                                       {"peak_travel_mm", r.pullout.peak_travel_mm},
                                       {"slip_mm", r.pullout.slip_mm},
                                       {"peak_normal_n", r.pullout.peak_normal_n},
                                       {"peak_normal_up_n", r.pullout.peak_normal_up_n},
                                       {"lift_mm", r.pullout.lift_mm},
                                       {"last_rise_mm", r.pullout.last_rise_mm}});
  return out;
}

EvalResult eval_result_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("result: must be an object");
  EvalResult r;
  const nlohmann::json& status = field(j, "status");
  if (status != "ok" && status != "penalty") {
    throw std::invalid_argument("result.status: must be \"ok\" or \"penalty\"");
  }
  r.penalised = status == "penalty";
  const nlohmann::json& reason = field(j, "reason");
  if (r.penalised) {
    if (!reason.is_string())
      throw std::invalid_argument("result.reason: a penalty needs a reason code");
    const auto parsed = reason_from_code(reason.get<std::string>());
    if (!parsed) throw std::invalid_argument("result.reason: unknown code " + reason.dump());
    r.reason = *parsed;
  } else {
    if (!reason.is_null())
      throw std::invalid_argument("result.reason: must be null when status is ok");
    r.reason = Reason::kNone;
  }
  r.fitness = finite(j, "fitness");
  r.f_weight_n = j.contains("f_weight_n") ? finite(j, "f_weight_n") : 0.0;
  r.f_support_n = j.contains("f_support_n") ? finite(j, "f_support_n") : 0.0;
  r.thesis_fitness = j.contains("thesis_fitness") ? finite(j, "thesis_fitness") : 0.0;
  r.f_hold_n = j.contains("f_hold_n") ? finite(j, "f_hold_n") : 0.0;
  r.safety_factor = j.contains("safety_factor") ? finite(j, "safety_factor") : 0.0;
  r.holds_2d = j.value("holds_2d", false);
  r.lift = j.value("lift", false);
  if (j.contains("pullout")) {
    const nlohmann::json& p = j["pullout"];
    if (!p.is_object()) throw std::invalid_argument("result.pullout: must be an object");
    r.pullout.done = p.value("done", false);
    r.pullout.lifted = p.value("lifted", false);
    r.pullout.end = p.value("end", std::string());
    r.pullout.travel_mm = p.value("travel_mm", 0.0);
    r.pullout.peak_travel_mm = p.value("peak_travel_mm", 0.0);
    r.pullout.slip_mm = p.value("slip_mm", 0.0);
    r.pullout.peak_normal_n = p.value("peak_normal_n", 0.0);
    r.pullout.peak_normal_up_n = p.value("peak_normal_up_n", 0.0);
    r.pullout.grade = p.value("grade", 0.0);
    r.pullout.lift_mm = p.value("lift_mm", 0.0);
    r.pullout.last_rise_mm = p.value("last_rise_mm", 0.0);
  }
  r.grade = j.contains("grade") ? finite(j, "grade") : 0.0;
  r.strain.max_strain = j.contains("max_strain") ? finite(j, "max_strain") : 0.0;
  if (j.contains("strain")) {
    const nlohmann::json& p = j["strain"];
    if (!p.is_object()) throw std::invalid_argument("result.strain: must be an object");
    r.strain.max_stress_pa = p.value("max_stress_pa", 0.0);
    r.strain.phase = p.value("phase", std::string());
    r.strain.side = p.value("side", std::string());
    r.strain.joint = p.value("joint", 0);
    r.strain.time_s = p.value("time_s", 0.0);
  }
  r.object_shift_mm = j.contains("object_shift_mm") ? finite(j, "object_shift_mm") : 0.0;
  r.object_tilt_deg = j.contains("object_tilt_deg") ? finite(j, "object_tilt_deg") : 0.0;
  if (j.contains("phase_wall_s")) {
    const nlohmann::json& p = j["phase_wall_s"];
    if (!p.is_object()) throw std::invalid_argument("result.phase_wall_s: must be an object");
    r.phase_wall = {p.value("descent", 0.0), p.value("hold", 0.0), p.value("lift", 0.0),
                    p.value("pull", 0.0)};
  }
  r.simulated = j.value("simulated", false);
  if (j.contains("contacts")) {
    for (const auto& c : field(j, "contacts")) {
      ContactReport cr;
      cr.side = c.at("side").get<std::string>();
      cr.index = c.at("index").get<int>();
      cr.position_mm = read_point(c.at("position_mm"), "result.contacts.position_mm");
      cr.depth_mm = c.at("depth_mm").get<double>();
      cr.normal_force_n = c.at("normal_force_n").get<double>();
      cr.normal = read_point(c.at("normal"), "result.contacts.normal");
      cr.tangent = read_point(c.at("tangent"), "result.contacts.tangent");
      cr.support_n = c.at("support_n").get<double>();
      r.contacts.push_back(cr);
    }
  }
  if (j.contains("tips_mm")) {
    r.tip_left_mm = read_point(j["tips_mm"].at("left"), "result.tips_mm.left");
    r.tip_right_mm = read_point(j["tips_mm"].at("right"), "result.tips_mm.right");
  }
  if (j.contains("beam_ends_mm")) {
    r.beam_end_left_mm = read_point(j["beam_ends_mm"].at("left"), "result.beam_ends_mm.left");
    r.beam_end_right_mm = read_point(j["beam_ends_mm"].at("right"), "result.beam_ends_mm.right");
  }
  if (j.contains("drive_force_n"))
    r.drive_force_n = read_point(j["drive_force_n"], "result.drive_force_n");
  r.ground_force_n = j.value("ground_force_n", 0.0);
  r.peak_push_n = j.value("peak_push_n", 0.0);
  r.steps = j.value("steps", 0LL);
  r.solver_warnings = j.value("solver_warnings", 0LL);
  r.sim_time_s = j.value("sim_time_s", 0.0);
  r.wall_time_s = j.value("wall_time_s", 0.0);
  return r;
}

}  // namespace gripfarm
