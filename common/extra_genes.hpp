#pragma once
// Extra genes (docs/scenario.md, "extra_genes"): environment values the optimiser chooses with
// the gripper's shape, such as the robot's start height. A design is then the eight genes
// followed by one value per scenario.extra_genes entry, in the scenario's order.

#include <span>
#include <string>
#include <string_view>

#include "common/scenario.hpp"

namespace gripfarm {

/// The keys an extra gene may name: what the robot chooses when it places the gripper. The
/// others are facts of the robot or the world (max_push_n, gravity_m_s2), not choices.
std::span<const std::string_view> extra_gene_keys();

/// Sets the scenario's environment to a design's extra-gene values (`extras`: one per
/// scenario.extra_genes entry). Throws std::invalid_argument "genes[8] (environment.pos_ground_mm)
/// = ...: ..." for a wrong count, a value outside the key's physical range, or an environment
/// that cannot be run (E would reach the ground).
void apply_extra_genes(Scenario& scenario, std::span<const double> extras);

/// The design's values beyond the eight genes (empty when the scenario declares none).
inline std::span<const double> extras_of(std::span<const double> design) {
  return design.size() > kGeneCount ? design.subspan(kGeneCount) : std::span<const double>{};
}

/// The scenario a design is simulated in: a copy with the design's extra genes applied
/// (`design`: the 8 genes then the extras, or only the 8 when the scenario declares none).
Scenario with_extra_genes(const Scenario& scenario, std::span<const double> design);

/// An extra gene's name in results and as its field of the scenario's `environment` block: its
/// key's last part ("pos_ground_mm").
inline std::string extra_gene_name(const ExtraGene& gene) {
  return gene.key.substr(gene.key.rfind('.') + 1);
}

/// The environment's value at an extra gene's key.
double environment_value(const EnvironmentSpec& environment, std::string_view key);

}  // namespace gripfarm
