#pragma once
// The eight genes that describe one symmetric gripper, in the thesis' order and units.

#include <array>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "common/physical_range.hpp"

namespace gripfarm {

inline constexpr std::size_t kGeneCount = 8;

/// Gene names in order: lengths and widths in mm, angles in degrees.
inline constexpr std::array<std::string_view, kGeneCount> kGeneNames{"l1", "w1", "l2",    "w2",
                                                                     "l3", "w3", "alpha", "beta"};

/// The physical range of each gene, in gene order: what the simulation is built and tested for
/// (docs/scenario.md). Element lengths 0.1 mm to 0.5 m, widths 0.1 to 100 mm; alpha within a
/// quarter turn either way, beta within a half turn. Scenario bounds must lie inside these.
inline constexpr std::array<PhysicalRange, kGeneCount> kGeneRanges{{{0.1, 500, "mm"},
                                                                    {0.1, 100, "mm"},
                                                                    {0.1, 500, "mm"},
                                                                    {0.1, 100, "mm"},
                                                                    {0.1, 500, "mm"},
                                                                    {0.1, 100, "mm"},
                                                                    {-90, 90, "deg"},
                                                                    {-180, 180, "deg"}}};

/// One gripper design. Lengths are per element (a beam of n elements is n·l long).
struct Genes {
  double l1_mm{0};      ///< length of one top-beam element
  double w1_mm{0};      ///< width of the top beam
  double l2_mm{0};      ///< length of one vertical-beam element
  double w2_mm{0};      ///< width of the vertical beams
  double l3_mm{0};      ///< length of one tip element
  double w3_mm{0};      ///< width of the tips
  double alpha_deg{0};  ///< outward splay of each vertical beam from straight down
  double beta_deg{0};   ///< tip rotation: the tip points inward, (beta - alpha) below horizontal

  std::array<double, kGeneCount> to_array() const;
  static Genes from_array(const std::array<double, kGeneCount>& values);

  /// Parses "l1,w1,l2,w2,l3,w3,alpha,beta". Throws std::invalid_argument naming the bad field.
  static Genes parse_csv(std::string_view text);

  bool operator==(const Genes&) const = default;
};

/// Throws std::invalid_argument "<where>.l3 = 1e+29: must be in [0.1, 500] mm" for the first
/// gene outside kGeneRanges (or not finite).
void check_gene_ranges(const Genes& genes, const std::string& where);

/// {"l1": .., ..., "beta": ..}. Strict: all eight names, finite numbers, nothing else.
nlohmann::json genes_to_json(const Genes& genes);
/// Throws std::invalid_argument naming `where` and the offending gene.
Genes genes_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace gripfarm
