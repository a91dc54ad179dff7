#pragma once
// The build sheet of a gripper design (RUN_DIR/build.json, docs/report.md): its centre line in
// the robot's frame, overall dimensions, widths, thickness and the build settings (scenario
// keys build.*, the thesis' values by default).

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/genes.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"

namespace gripfarm::report {

inline constexpr int kBuildSheetFormat = 1;

/// The undeformed centre line, left tip end to right tip end, through every joint, in the robot's
/// frame: origin at E (the attachment point, middle of the top beam), x right, y up, mm.
std::vector<Vec2> rest_centre_line(const Scenario& scenario, const Genes& genes);

/// The build sheet as written to build.json. `design` (fitness, verdict, where it came from) is
/// copied in as "design".
nlohmann::json build_sheet(const Scenario& scenario, const Genes& genes,
                           const nlohmann::json& design);

/// Where and how the robot places the gripper: the environment's start height, descent and
/// speed, and which of them the optimiser chose (extra_genes).
nlohmann::json placement_json(const Scenario& scenario);

/// The build sheet as an HTML section body (tables).
std::string build_sheet_html(const nlohmann::json& sheet);

}  // namespace gripfarm::report
