#pragma once
// Robustness to build error (`gripfarm robustness`, docs/robustness.md): the designs a built
// gripper may really be, given how far the robot's build misses each gene (MODEL.md §8), and the
// report of how many of them still lift.

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/run/result_cache.hpp"

namespace gripfarm {

/// Corners of the deviation box: every gene at its nominal value minus or plus its deviation.
inline constexpr int kRobustnessCorners = 1 << kGeneCount;

/// One design checked for robustness.
struct RobustnessDesign {
  enum class Kind { kNominal, kCorner, kSample };
  Kind kind{Kind::kNominal};
  int index{0};  ///< corner k: gene i at + its deviation when bit i of k is set, else at -
  GeneVector genes;
  bool clipped{false};  ///< a gene was moved back into its physical range (kGeneRanges)
};

std::string to_string(RobustnessDesign::Kind kind);

/// The nominal design first, then the kRobustnessCorners corners, then spec.samples designs
/// drawn uniformly inside the box (deterministic for spec.seed, the same on every platform).
/// Genes are not clipped to the scenario's search bounds (a built gripper is where the robot
/// put it), only to their physical ranges. Throws std::invalid_argument for a nominal design
/// that is not 8 genes inside their physical ranges.
std::vector<RobustnessDesign> robustness_designs(const GeneVector& nominal,
                                                 const RobustnessSpec& spec);

/// The robustness.json document (docs/robustness.md) from each design's result (same order as
/// `designs`; designs[0] the nominal): share_meeting_verdict (the share of corners and samples
/// whose lift verdict, fitness <= lift_threshold, is true), samples, corners, deviations,
/// lift_threshold, lifting, checked, clipped, nominal, worst (the highest fitness among corners
/// and samples, the first on ties) and per_design.
nlohmann::json robustness_report(const Scenario& scenario,
                                 const std::vector<RobustnessDesign>& designs,
                                 const std::vector<CachedResult>& results);

/// A few lines for a person: nominal verdict, share that lifts, the worst design.
std::string robustness_summary(const nlohmann::json& report);

/// The held-out check of a design on `scenario`'s robust variants (`gripfarm robustness
/// --variants N`, docs/robust.md) from each variant's cached result, in variant order:
/// P(lift) with its 95 % Wilson interval, quantiles of the safety factor, and for each source of
/// deviation the Spearman rank correlation of its draw with the safety factor (the source with
/// the largest |rho| hurts most).
nlohmann::json held_out_report(const Scenario& scenario, const GeneVector& design,
                               const std::vector<CachedResult>& variant_results);
/// The held-out report of a design checked on several objects, one held_out_report each (in
/// object order): the worst object's report (the lowest P(lift), then the lowest 10 % safety
/// factor; the first try is on an object of the set the robot has not seen) with `worst_object`
/// its index and `objects` all of them. One report is returned as it is.
nlohmann::json several_objects_report(std::vector<nlohmann::json> reports);
std::string held_out_summary(const nlohmann::json& report);

}  // namespace gripfarm
