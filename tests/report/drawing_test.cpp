// The drawing against the numbers: the build sheet against the thesis' geometry formulas, and
// `gripfarm eval --svg` read back against the trace and the contact forces of the same run.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

#include "cli/report/build_sheet.hpp"
#include "cli/report/plots.hpp"
#include "common/config_reader.hpp"
#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(BuildSheet, CentreLineAndDimensionsFollowTheGeometryFormulas) {
  const Scenario s = load_scenario(scenario_path("cylinder"));
  const Genes g = *s.example_genes;
  const nlohmann::json sheet = report::build_sheet(s, g, nullptr);
  const double nu = s.elements.upper, nv = s.elements.vertical, nt = s.elements.tip;
  // MODEL.md §5: a = sin(alpha)·n_vert·l2 (outward shift of a beam's bottom), c = cos(beta −
  // alpha)·n_tip·l3 (inward reach of a tip); E at the origin of the robot's frame.
  const double a = std::sin(g.alpha_deg * kDeg) * nv * g.l2_mm;
  const double c = std::cos((g.beta_deg - g.alpha_deg) * kDeg) * nt * g.l3_mm;
  const double tip_x = nu * g.l1_mm / 2 + a - c;
  const double tip_y = -(nv * g.l2_mm * std::cos(g.alpha_deg * kDeg) +
                         nt * g.l3_mm * std::sin((g.beta_deg - g.alpha_deg) * kDeg));
  const auto& line = sheet.at("centre_line_mm");
  ASSERT_EQ(line.size(), static_cast<std::size_t>(2 * (1 + (nu - 1) / 2 + nv + nt)));
  EXPECT_NEAR(line.back()[0].get<double>(), tip_x, 1e-9);
  EXPECT_NEAR(line.back()[1].get<double>(), tip_y, 1e-9);
  EXPECT_NEAR(line.front()[0].get<double>(), -tip_x, 1e-9);  // mirror image
  EXPECT_NEAR(line.front()[1].get<double>(), tip_y, 1e-9);
  for (std::size_t i = 0; i < line.size(); ++i) {  // symmetric about x = 0, point by point
    const auto& p = line[i];
    const auto& q = line[line.size() - 1 - i];
    EXPECT_NEAR(p[0].get<double>(), -q[0].get<double>(), 1e-9);
    EXPECT_NEAR(p[1].get<double>(), q[1].get<double>(), 1e-9);
  }
  const std::size_t mid = line.size() / 2;  // the middle element's ends, E between them
  EXPECT_NEAR(line[mid][0].get<double>(), g.l1_mm / 2, 1e-12);
  EXPECT_NEAR(line[mid][1].get<double>(), 0.0, 1e-12);
  const auto& d = sheet.at("dimensions");
  EXPECT_NEAR(d.at("top_beam_width_mm").get<double>(), nu * g.l1_mm, 1e-12);
  EXPECT_NEAR(d.at("vertical_beam_length_mm").get<double>(), nv * g.l2_mm, 1e-12);
  EXPECT_NEAR(d.at("tip_length_mm").get<double>(), nt * g.l3_mm, 1e-12);
  EXPECT_NEAR(d.at("opening_mm").get<double>(), 2 * tip_x, 1e-9);
  EXPECT_NEAR(d.at("beam_bottom_spacing_mm").get<double>(), nu * g.l1_mm + 2 * a, 1e-9);
  EXPECT_EQ(sheet.at("widths_mm").at("tip").get<double>(), g.w3_mm);
  EXPECT_EQ(sheet.at("thickness_mm").get<double>(), s.material.thickness_mm);
  // The thesis' build settings by default (10 layers, 145 °C, 0.5 mm/s).
  EXPECT_EQ(sheet.at("build").at("layers").get<int>(), 10);
  EXPECT_EQ(sheet.at("build").at("temperature_c").get<double>(), 145);
  EXPECT_EQ(sheet.at("build").at("speed_mm_s").get<double>(), 0.5);
}

TEST(BuildSheet, BuildKeysOverrideTheDefaultsWithinTheirRanges) {
  const std::string path = scenario_path("cylinder");
  const Scenario s =
      load_scenario(path, {"build.layers=12", "build.temperature_c=160", "build.speed_mm_s=0.8"});
  const nlohmann::json sheet = report::build_sheet(s, *s.example_genes, nullptr);
  EXPECT_EQ(sheet.at("build").at("layers").get<int>(), 12);
  EXPECT_EQ(sheet.at("build").at("temperature_c").get<double>(), 160);
  EXPECT_EQ(sheet.at("build").at("speed_mm_s").get<double>(), 0.8);
  EXPECT_NEAR(sheet.at("build").at("layer_height_mm").get<double>(), 7.0 / 12, 1e-12);
  // Both ends of each range are accepted, just outside them refused, naming the key.
  for (const char* ok :
       {"build.layers=1", "build.layers=1000", "build.temperature_c=60", "build.temperature_c=300",
        "build.speed_mm_s=0.01", "build.speed_mm_s=100"}) {
    EXPECT_NO_THROW(load_scenario(path, {ok})) << ok;
  }
  for (const char* bad : {"build.layers=0", "build.layers=1001", "build.temperature_c=59.9",
                          "build.temperature_c=300.1", "build.speed_mm_s=0.009",
                          "build.speed_mm_s=100.1", "build.nozzle=1"}) {
    try {
      load_scenario(path, {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const ConfigError& e) {
      const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
      EXPECT_NE(std::string(e.what()).find(key.substr(key.find('.') + 1)), std::string::npos)
          << e.what();
    }
  }
}

TEST(FitnessPlot, LogScaleOnlyWhenTheValuesSpanMoreThanTwoDecades) {
  auto rows = [](double mean) {
    std::vector<report::HistoryRow> r(3);
    for (int i = 0; i < 3; ++i) {
      r[i].generation = i;
      r[i].best = r[i].best_so_far = 1.0;
      r[i].mean = mean;
    }
    return r;
  };
  EXPECT_NE(report::fitness_history_svg(rows(99), 0).find("data-log=\"0\""), std::string::npos);
  EXPECT_NE(report::fitness_history_svg(rows(101), 0).find("data-log=\"1\""), std::string::npos);
  // The verdict's threshold is drawn at its value and widens the range.
  const std::string with = report::fitness_history_svg(rows(2), 16);
  EXPECT_NE(with.find("class=\"gf-threshold\""), std::string::npos);
  EXPECT_NE(with.find("data-value=\"16\""), std::string::npos);
  EXPECT_NE(with.find("data-log=\"0\""), std::string::npos);  // 1..16: linear
}

/// The y pixels of a polyline of class `cls` in the fitness plot.
std::vector<double> plotted_y(const std::string& svg, const std::string& cls) {
  for (const Tag& t : tags(svg)) {
    if (t.name != "polyline" || !t.has_class(cls)) continue;
    std::vector<double> ys;
    for (const auto& [x, y] : points_of(t.attr.at("points"))) ys.push_back(y);
    return ys;
  }
  return {};
}

// The plot's range covers every value, however small: the frame spans y = 270 (bottom) to 20
// (top) px; linear, the range is [lo, hi] widened by 5 % of its span at each end; log, whole
// decades around lo and hi.
TEST(FitnessPlot, TheRangeCoversValuesBelowATenth) {
  std::vector<report::HistoryRow> rows(3);
  const double best[3] = {0.05, 0.02, 0.01}, mean[3] = {0.09, 0.08, 0.07};
  for (int i = 0; i < 3; ++i) {
    rows[i].generation = i;
    rows[i].best = rows[i].best_so_far = best[i];
    rows[i].mean = mean[i];
  }
  const std::string linear = report::fitness_history_svg(rows, 0);
  ASSERT_NE(linear.find("data-log=\"0\""), std::string::npos);  // 0.01 .. 0.09: linear
  const double span = 0.09 - 0.01, lo = 0.01 - 0.05 * span, hi = 0.09 + 0.05 * span;
  const auto y_of = [&](double v) { return 270 - 250 * (v - lo) / (hi - lo); };
  const std::vector<double> ys = plotted_y(linear, "gf-best"), ms = plotted_y(linear, "gf-mean");
  ASSERT_EQ(ys.size(), 3u);
  ASSERT_EQ(ms.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(ys[i], y_of(best[i]), 0.006) << i;  // points are written to 2 decimals
    EXPECT_NEAR(ms[i], y_of(mean[i]), 0.006) << i;
    EXPECT_GE(ys[i], 20);
    EXPECT_LE(ys[i], 270);
  }
  // Spanning more than two decades below 0.1: log scale from 1e-3 to 1e-1.
  rows[2].best = rows[2].best_so_far = 0.0005;
  const std::string log = report::fitness_history_svg(rows, 0);
  ASSERT_NE(log.find("data-log=\"1\""), std::string::npos);  // 0.0005 .. 0.09
  const auto log_y = [](double v) { return 270 - 250 * (std::log10(v) + 4) / 3; };  // 1e-4 .. 1e-1
  const std::vector<double> lys = plotted_y(log, "gf-best");
  ASSERT_EQ(lys.size(), 3u);
  EXPECT_NEAR(lys[2], log_y(0.0005), 0.006);
  EXPECT_NEAR(lys[0], log_y(0.05), 0.006);
  for (double y : lys) {
    EXPECT_GE(y, 20);
    EXPECT_LE(y, 270);
  }
}

/// An element drawn as a line, read back in mm.
struct DrawnElement {
  double cx, cy, length, angle_deg;
};

DrawnElement read_element(const Tag& t, const PanelTransform& p) {
  const double x1 = p.x_mm(t.num("x1")), y1 = p.y_mm(t.num("y1"));
  const double x2 = p.x_mm(t.num("x2")), y2 = p.y_mm(t.num("y2"));
  return {(x1 + x2) / 2, (y1 + y2) / 2, std::hypot(x2 - x1, y2 - y1),
          std::atan2(y2 - y1, x2 - x1) / kDeg};
}

/// Checks that `panel` draws exactly the elements of `frame` (a trace line), the left half
/// mirrored in when the trace holds only the right one.
void expect_panel_draws(const std::string& panel, const nlohmann::json& frame) {
  ASSERT_FALSE(panel.empty());
  const PanelTransform p = transform_of(panel);
  std::map<std::pair<std::string, int>, DrawnElement> drawn;
  for (const Tag& t : tags(panel)) {
    if (t.name == "line" && t.has_class("gf-element"))
      drawn[{t.attr.at("data-side"), std::stoi(t.attr.at("data-index"))}] = read_element(t, p);
  }
  std::size_t expected = 0;
  bool has_left = false;
  for (const auto& e : frame.at("elements")) has_left |= e.at("side") == "left";
  for (const auto& e : frame.at("elements")) {
    std::vector<std::pair<std::string, double>> sides{{e.at("side"), 1.0}};
    if (!has_left && e.at("side") == "right") sides.push_back({"left", -1.0});
    for (const auto& [side, sign] : sides) {
      ++expected;
      const auto it = drawn.find({side, e.at("index").get<int>()});
      ASSERT_NE(it, drawn.end()) << side << " " << e.at("index");
      const DrawnElement& d = it->second;
      const double tol = 2e-3;  // mm: the SVG holds px to 3 decimals
      EXPECT_NEAR(d.cx, sign * e.at("x_mm").get<double>(), tol) << side << e.at("index");
      EXPECT_NEAR(d.cy, e.at("y_mm").get<double>(), tol);
      EXPECT_NEAR(d.length, e.at("length_mm").get<double>(), tol);
      // A line has no direction: compare the angle modulo 180 degrees (mirrored: 180 − angle).
      const double want =
          sign > 0 ? e.at("angle_deg").get<double>() : 180.0 - e.at("angle_deg").get<double>();
      double diff = std::fmod(std::abs(d.angle_deg - want), 180.0);
      diff = std::min(diff, 180.0 - diff);
      if (e.at("length_mm").get<double>() > 1) {
        EXPECT_LT(diff, 0.05) << side << e.at("index");
      }
    }
  }
  EXPECT_EQ(drawn.size(), expected);
}

TEST(EvalSvg, DrawsTheTracedStatesAndTheContactForces) {
  const ScratchDir scratch("eval-svg");
  const std::string& dir = scratch.path();
  const Outcome o = gripfarm("eval --scenario " + scenario_path("cylinder") + " --svg " + dir +
                                 "/d.svg --trace " + dir + "/t.jsonl --trace-every 7",
                             dir);
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json result = nlohmann::json::parse(o.out);
  const std::string svg = read_file(dir + "/d.svg");
  ASSERT_EQ(svg.rfind("<?xml", 0), 0u);
  std::vector<nlohmann::json> frames;
  {
    std::ifstream in(dir + "/t.jsonl");
    for (std::string line; std::getline(in, line);) frames.push_back(nlohmann::json::parse(line));
  }
  ASSERT_FALSE(frames.empty());
  nlohmann::json held;
  for (const auto& f : frames)
    if (f.at("phase") == "hold") held = f;
  ASSERT_FALSE(held.is_null());
  ASSERT_EQ(frames.back().at("phase"), "pull");  // the cylinder example is pulled out
  expect_panel_draws(panel_text(svg, "panel-held"), held);
  expect_panel_draws(panel_text(svg, "state-held"), held);
  expect_panel_draws(panel_text(svg, "state-last"), frames.back());
  expect_panel_draws(panel_text(svg, "state-start"), frames.front());

  // Force arrows: from each contact, along its normal, length F · mm_per_n (shared scale).
  const double mm_per_n = tags(svg).at(0).num("data-mm-per-n");  // the <svg> element
  ASSERT_GT(mm_per_n, 0);
  const std::string panel = panel_text(svg, "panel-held");
  const PanelTransform p = transform_of(panel);
  std::map<std::pair<std::string, int>, Tag> arrows;
  for (const Tag& t : tags(panel))
    if (t.name == "line" && t.has_class("gf-force"))
      arrows[{t.attr.at("data-side"), std::stoi(t.attr.at("data-index"))}] = t;
  const auto& contacts = result.at("contacts");
  ASSERT_GE(contacts.size(), 2u);
  EXPECT_EQ(arrows.size(), contacts.size());
  double largest = 0;
  for (const auto& c : contacts) {
    const Tag& t = arrows.at({c.at("side"), c.at("index").get<int>()});
    const double x1 = p.x_mm(t.num("x1")), y1 = p.y_mm(t.num("y1"));
    const double dx = p.x_mm(t.num("x2")) - x1, dy = p.y_mm(t.num("y2")) - y1;
    EXPECT_NEAR(x1, c.at("position_mm")[0].get<double>(), 2e-3);
    EXPECT_NEAR(y1, c.at("position_mm")[1].get<double>(), 2e-3);
    const double f = c.at("normal_force_n").get<double>();
    const double len = std::hypot(dx, dy);
    EXPECT_NEAR(len / mm_per_n, f, 1e-3 * f + 1e-4);
    EXPECT_GT((dx * c.at("normal")[0].get<double>() + dy * c.at("normal")[1].get<double>()) / len,
              0.99999);
    largest = std::max(largest, len);
  }
  EXPECT_NEAR(largest, 12.0, 1e-3);  // the documented scale: the largest arrow is 12 mm
}

}  // namespace
}  // namespace gripfarm::report_test
