#include "coordinator/run/robust_result.hpp"

#include <nlohmann/json.hpp>

namespace gripfarm {

/// result.json's account of the best design's cases (docs/robust.md): its variants, and with
/// several objects each object's score. Sets doc["lift"] to the design's verdict.
void add_case_documents(nlohmann::json& doc, const Scenario& scenario,
                        const std::optional<std::vector<VariantOutcome>>& outcomes) {
  const RobustSpec& spec = scenario.robust;
  const std::optional<DesignScore> score =
      outcomes ? std::optional(design_score(scenario, *outcomes)) : std::nullopt;
  if (score) doc["lift"] = score->result.lift;
  if (spec.enabled()) {
    nlohmann::json robust{{"variants", spec.variants},
                          {"score", spec.score_share ? "share" : "quantile"},
                          {"quantile", spec.quantile},
                          {"seed", spec.seed != 0 ? spec.seed : scenario.seed}};
    if (score && scenario.more_objects.empty()) {
      const RobustScore& only = score->per_object.front();
      nlohmann::json factors = nlohmann::json::array();
      for (const VariantOutcome& o : *outcomes) factors.push_back(o.safety_factor);
      robust["safety_factor_quantile"] = only.quantile_safety_factor;
      robust["lifting"] = only.lift.lifting;
      robust["p_lift"] = only.lift.share;
      robust["p_lift_95"] = {only.lift.low, only.lift.high};
      robust["safety_factors"] = std::move(factors);
    }
    doc["robust"] = std::move(robust);
  }
  if (!score || scenario.more_objects.empty()) return;
  nlohmann::json objects = nlohmann::json::array();
  for (std::size_t o = 0; o < score->per_object.size(); ++o) {
    const ObjectSpec& spec_o = o == 0 ? scenario.object : scenario.more_objects[o - 1];
    const RobustScore& s = score->per_object[o];
    nlohmann::json entry{
        {"type", to_string(spec_o.type)},
        {"mass_g", spec_o.mass_g},
        {"fitness", s.result.fitness},
        {"status", s.result.penalised ? "penalty" : "ok"},
        {"reason", s.result.penalised ? nlohmann::json(reason_code(s.result.reason))
                                      : nlohmann::json(nullptr)},
        {"lift", s.result.lift},
        {"safety_factor", s.quantile_safety_factor},
    };
    if (spec.enabled()) {
      entry["lifting"] = s.lift.lifting;
      entry["p_lift"] = s.lift.share;
      entry["p_lift_95"] = {s.lift.low, s.lift.high};
    }
    objects.push_back(std::move(entry));
  }
  doc["objects"] = std::move(objects);
}

}  // namespace gripfarm
