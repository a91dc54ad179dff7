#pragma once
// What result.json says of a robust or several-object run's best design (docs/robust.md).

#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/robust_objective.hpp"

namespace gripfarm {

/// Adds `robust` (the variants, and for one object the best's lifting count, P(lift) and safety
/// factors) and, with several objects, `objects` (each one's score) to result.json's `doc`, and
/// sets doc["lift"] to the design's verdict; `outcomes` are the best's cases (nullopt while one
/// is missing from the cache).
void add_case_documents(nlohmann::json& doc, const Scenario& scenario,
                        const std::optional<std::vector<VariantOutcome>>& outcomes);

}  // namespace gripfarm
