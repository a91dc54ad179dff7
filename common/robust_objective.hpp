#pragma once
// The first-try objective (docs/robust.md): the variants a design is simulated on, the job that
// carries one of them, and the score of a design from its variants' results. Both processes use
// it: the worker to simulate a variant job, the coordinator to check and combine its results.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// One draw of everything the robot cannot know exactly. Factors multiply the nominal value.
struct Variant {
  std::array<double, kGeneCount> build_factor{1, 1, 1, 1, 1, 1, 1, 1};  ///< per gene
  double offset_mm{0};    ///< the object stands this far off the gripper's axis (x)
  double size_factor{1};  ///< every length of the object
  double mass_factor{1};
  double mu_factor{1};
  double youngs_factor{1};  ///< the glue's Young's modulus
};

/// Variant k (0 <= k < robust.variants) of the scenario's run: a pure function of the robust
/// block, robustness.relative_pct, the seed and k, so every design of a run, every worker and
/// every resume sees the same variants (common random numbers).
Variant draw_variant(const Scenario& scenario, int k);

/// The scenario and genes that variant `v` of design `genes` is simulated with. Genes are kept
/// inside their physical ranges (a build error cannot make a negative length).
struct VariantCase {
  Scenario scenario;
  Genes genes;
};
VariantCase apply_variant(const Scenario& scenario, const Genes& genes, const Variant& v);

/// The cases one design is simulated on: every listed object (`objects`), each on every robust
/// variant (or once, as planned, with robust.variants 0). Case k is object k / per_object and
/// variant k % per_object. 1 for a plain scenario, whose jobs carry only the genes.
int cases_per_design(const Scenario& scenario);
inline bool has_cases(const Scenario& scenario) {
  return scenario.is_gripper() && cases_per_design(scenario) > 1;
}
/// Variants per object: max(robust.variants, 1).
int variants_per_object(const Scenario& scenario);

/// A variant job's inputs: the design's values followed by the case's index k (protocol.md).
std::vector<double> variant_job_inputs(std::span<const double> design, int k);
/// The design and the case index of a variant job's inputs; throws std::invalid_argument
/// naming the problem (wrong count, an index that is not an integer in [0, cases_per_design)).
struct VariantJob {
  Genes design;
  std::vector<double> extras;  ///< the design's extra genes (common/extra_genes.hpp)
  int index{0};
};
VariantJob split_variant_job(const Scenario& scenario, std::span<const double> inputs);
/// The eight gripper genes of a design (its first values; the extra genes follow them).
Genes gripper_genes(std::span<const double> design);
/// Case k of a design: its object, and its variant applied when robust.variants > 0.
VariantCase case_of(const Scenario& scenario, const Genes& design, int k);
/// The case a variant job is simulated with (split_variant_job, its extra genes applied, then
/// case_of).
VariantCase variant_case(const Scenario& scenario, std::span<const double> inputs);
/// What any gripper job is simulated with: variant_case for a scenario with cases, else the
/// design's genes and the scenario with its extra genes applied. Throws std::invalid_argument
/// naming a wrong count or a bad extra gene; the eight genes' ranges are the caller's check.
VariantCase gripper_case(const Scenario& scenario, std::span<const double> inputs);

/// What one variant contributes to a design's score.
struct VariantOutcome {
  double safety_factor{0};  ///< F_hold / F_weight; 0 for a penalised variant
  bool lifts{false};        ///< the lift rule of the variant's own scenario
  double fitness{0};        ///< its own (holding) fitness, penalties included
  bool penalised{false};
  Reason reason{Reason::kNone};
};
VariantOutcome variant_outcome(const Scenario& variant_scenario, const EvalResult& result);

/// A share of successes with its 95 % Wilson score interval.
struct LiftShare {
  int lifting{0};
  int total{0};
  double share{0};
  double low{0};
  double high{0};
};
LiftShare lift_share(int lifting, int total);

/// The score of a design from all its variants (docs/robust.md):
/// SF_q = the floor(quantile × K)-th smallest safety factor (0-based), what all but that many
/// variants reach. If SF_q × penalties.no_grip > 1: fitness 1 / SF_q, not penalised (the holding
/// fitness' scale). Otherwise: penalised `not_robust`, fitness penalties.not_robust + grade with
/// grade = m / (m + penalties.no_grip), m the mean of the variants' own fitnesses: fewer
/// penalised variants, and variants closer to holding, score lower.
/// robust.score "share": fitness = the number of variants that do not lift + that grade, never
/// penalised (for objects where no design meets the quantile: fewer failures first).
/// Either way the design lifts when SF_q >= lift_safety.
struct RobustScore {
  double quantile_safety_factor{0};
  LiftShare lift;
  EvalResult result;  ///< what the optimiser is told (fitness, penalised, reason, grade, lift)
};
RobustScore robust_score(const Scenario& scenario, std::span<const VariantOutcome> outcomes);

/// A design's score over all its cases: each object's (robust_score of its variants, or its one
/// nominal result), and the design's, the worst of them (the highest fitness; it lifts when
/// every object does).
struct DesignScore {
  std::vector<RobustScore> per_object;
  EvalResult result;
};
DesignScore design_score(const Scenario& scenario, std::span<const VariantOutcome> cases);

}  // namespace gripfarm
