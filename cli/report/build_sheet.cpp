#include "cli/report/build_sheet.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "cli/report/svg.hpp"
#include "common/gripper_geometry.hpp"

namespace gripfarm::report {

std::vector<Vec2> rest_centre_line(const Scenario& scenario, const Genes& genes) {
  const HalfLayout half = right_half_layout(genes, scenario.elements, 0.0);
  std::vector<Vec2> right{half.middle.end};
  for (const ElementLayout& e : half.elements) right.push_back(e.end);
  std::vector<Vec2> line;
  line.reserve(2 * right.size());
  for (auto it = right.rbegin(); it != right.rend(); ++it) line.push_back(mirrored(*it));
  line.insert(line.end(), right.begin(), right.end());
  return line;
}

namespace {

nlohmann::json point(const Vec2& p) { return nlohmann::json::array({p.x(), p.y()}); }

}  // namespace

nlohmann::json build_sheet(const Scenario& s, const Genes& g, const nlohmann::json& design) {
  const HalfLayout half = right_half_layout(g, s.elements, 0.0);
  const std::vector<Vec2> line = rest_centre_line(s, g);
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  for (const Vec2& p : line) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  const Vec2 tip_end = line.back();
  const Vec2 beam_end = half.elements[static_cast<std::size_t>(half.tip_begin)].start;
  nlohmann::json points = nlohmann::json::array();
  for (const Vec2& p : line) points.push_back(point(p));
  nlohmann::json joints = nlohmann::json::array();
  auto joint_kind = [&](std::size_t i) -> std::string {
    // line: left tip end ... left middle end, right middle end ... right tip end
    const std::size_t n = line.size() / 2;
    const std::size_t from_middle = i < n ? n - 1 - i : i - n;  // 0: an end of the middle element
    if (from_middle == 0) return "middle_end";
    const std::size_t k = from_middle - 1;  // index of the element this point ends
    if (k + 1 == half.elements.size()) return "tip_end";
    const BeamKind beam = half.elements[k].beam;
    return beam == BeamKind::kTop ? "top" : beam == BeamKind::kVertical ? "vertical" : "tip";
  };
  for (std::size_t i = 0; i < line.size(); ++i) joints.push_back(joint_kind(i));
  nlohmann::json sheet = {
      {"format", kBuildSheetFormat},
      {"frame",
       "robot: origin at E (the attachment point, middle of the top beam's centre line), x right, "
       "y up, mm; undeformed (as built)"},
      {"scenario", s.name},
      {"object", to_string(s.object.type)},
      {"genes", genes_to_json(g)},
      {"elements",
       {{"upper", s.elements.upper}, {"vertical", s.elements.vertical}, {"tip", s.elements.tip}}},
      {"centre_line_mm", points},
      {"centre_line_points", joints},
      {"dimensions",
       {{"top_beam_width_mm", s.elements.upper * g.l1_mm},
        {"vertical_beam_length_mm", s.elements.vertical * g.l2_mm},
        {"tip_length_mm", s.elements.tip * g.l3_mm},
        {"opening_mm", 2 * tip_end.x()},
        {"beam_bottom_spacing_mm", 2 * beam_end.x()},
        {"overall_width_mm", xmax - xmin},
        {"overall_height_mm", ymax - ymin},
        {"alpha_deg", g.alpha_deg},
        {"beta_deg", g.beta_deg},
        {"tip_below_horizontal_deg", g.beta_deg - g.alpha_deg}}},
      {"widths_mm", {{"top", g.w1_mm}, {"vertical", g.w2_mm}, {"tip", g.w3_mm}}},
      {"thickness_mm", s.material.thickness_mm},
      {"build",
       {{"layers", s.build.layers},
        {"layer_height_mm", s.material.thickness_mm / s.build.layers},
        {"temperature_c", s.build.temperature_c},
        {"speed_mm_s", s.build.speed_mm_s}}},
      {"placement", placement_json(s)},
      {"design", design}};
  return sheet;
}

nlohmann::json placement_json(const Scenario& s) {
  nlohmann::json chosen = nlohmann::json::array();
  for (const ExtraGene& gene : s.extra_genes) chosen.push_back(gene.key);
  return {{"pos_ground_mm", s.environment.pos_ground_mm},
          {"descent_mm", s.environment.descent_mm},
          {"speed_mm_s", s.environment.speed_mm_s},
          {"chosen_by_optimiser", chosen}};
}

std::string build_sheet_html(const nlohmann::json& sheet) {
  std::string h;
  auto row = [&](const std::string& name, const std::string& value) {
    h += "<tr><th>" + esc(name) + "</th><td>" + value + "</td></tr>";
  };
  const auto& d = sheet.at("dimensions");
  const auto& w = sheet.at("widths_mm");
  const auto& b = sheet.at("build");
  h += "<div class=\"gf-cols\"><table class=\"gf-table\" id=\"build-dimensions\"><caption>Overall "
       "dimensions (as built, mm, deg)</caption>";
  row("top beam width", sig(d.at("top_beam_width_mm").get<double>()) + " mm");
  row("vertical beam length", sig(d.at("vertical_beam_length_mm").get<double>()) + " mm");
  row("tip length", sig(d.at("tip_length_mm").get<double>()) + " mm");
  row("opening at the bottom (tip ends)", sig(d.at("opening_mm").get<double>()) + " mm");
  row("spacing of the beams' bottom ends",
      sig(d.at("beam_bottom_spacing_mm").get<double>()) + " mm");
  row("overall width × height", sig(d.at("overall_width_mm").get<double>()) + " × " +
                                    sig(d.at("overall_height_mm").get<double>()) + " mm");
  row("alpha (splay of the vertical beams)", sig(d.at("alpha_deg").get<double>()) + "°");
  row("beta (tip rotation)", sig(d.at("beta_deg").get<double>()) + "°");
  row("tip below horizontal (beta − alpha)",
      sig(d.at("tip_below_horizontal_deg").get<double>()) + "°");
  row("widths top / vertical / tip", sig(w.at("top").get<double>()) + " / " +
                                         sig(w.at("vertical").get<double>()) + " / " +
                                         sig(w.at("tip").get<double>()) + " mm");
  row("thickness", sig(sheet.at("thickness_mm").get<double>()) + " mm");
  h += "</table><table class=\"gf-table\" id=\"build-settings\"><caption>Build "
       "settings</caption>";
  row("layers", std::to_string(b.at("layers").get<int>()) + " (" +
                    sig(b.at("layer_height_mm").get<double>()) + " mm each)");
  row("glue temperature", sig(b.at("temperature_c").get<double>()) + " °C");
  row("glue gun speed", sig(b.at("speed_mm_s").get<double>()) + " mm/s");
  h += "</table><table class=\"gf-table\" id=\"build-placement\"><caption>Placement (the "
       "robot's moves; * chosen by the optimiser)</caption>";
  const auto& p = sheet.at("placement");
  const auto& chosen = p.at("chosen_by_optimiser");
  auto mark = [&](const std::string& key) {
    return std::find(chosen.begin(), chosen.end(), "environment." + key) != chosen.end() ? " *"
                                                                                         : "";
  };
  row("start height of E", sig(p.at("pos_ground_mm").get<double>()) + " mm" + mark("pos_ground_mm"));
  row("descent", sig(p.at("descent_mm").get<double>()) + " mm" + mark("descent_mm"));
  row("speed", sig(p.at("speed_mm_s").get<double>()) + " mm/s" + mark("speed_mm_s"));
  h += "</table><table class=\"gf-table\" id=\"build-centre-line\"><caption>Centre line (robot "
       "frame: origin at E, x right, y up, mm)</caption><tr><th>#</th><th>x</th><th>y</th><th>"
       "point</th></tr>";
  const auto& pts = sheet.at("centre_line_mm");
  const auto& kinds = sheet.at("centre_line_points");
  for (std::size_t i = 0; i < pts.size(); ++i) {
    h += "<tr><td>" + std::to_string(i) + "</td><td>" + num(pts[i][0].get<double>(), 2) +
         "</td><td>" + num(pts[i][1].get<double>(), 2) + "</td><td>" +
         esc(kinds[i].get<std::string>()) + "</td></tr>";
  }
  h += "</table></div>";
  return h;
}

}  // namespace gripfarm::report
