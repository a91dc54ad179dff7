// The report's "First try" section (docs/robust.md) on a real robust run and its held-out check:
// what it says is what result.json and held-out.json say.

#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

/// The text of the table row whose header is `name` ("" when there is none).
std::string row_text(const std::string& html, const std::string& name) {
  const auto at = html.find("<th>" + name + "</th><td>");
  if (at == std::string::npos) return "";
  const auto from = at + name.size() + 13;
  return html.substr(from, html.find("</td>", from) - from);
}

TEST(FirstTryReport, ShowsTheBestsVariantsAndItsHeldOutCheckAsTheirFilesHaveThem) {
  const ScratchDir scratch("first-try");
  const std::string run = scratch.path() + "/run";
  Outcome o = gripfarm("run --scenario " + scenario_path("cylinder") +
                           " --set ga.population_size=6 --set ga.generations=2"
                           " --set robust.variants=4 --workers 2 --quiet --run-dir " +
                           run,
                       scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  o = gripfarm("robustness " + run + " --variants 8 --workers 2 --quiet", scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  o = gripfarm("report " + run, scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string html = read_file(run + "/report.html");
  ASSERT_NE(html.find("id=\"table-first-try\""), std::string::npos);

  const auto result = nlohmann::json::parse(read_file(run + "/result.json"));
  const auto held = nlohmann::json::parse(read_file(run + "/held-out.json"));
  const int lifting = result.at("robust").at("lifting").get<int>();
  EXPECT_EQ(row_text(html, "the best&#39;s variants: lifting")
                .rfind(std::to_string(lifting) + " of 4, P(lift) ", 0),
            0u)
      << row_text(html, "the best&#39;s variants: lifting");
  // Held out: 8 variants drawn with the run's seed plus 1.
  EXPECT_EQ(held.at("seed").get<long long>(), result.at("seed").get<long long>() + 1);
  EXPECT_EQ(row_text(html, "held-out variants")
                .rfind("8 (seed " + std::to_string(held.at("seed").get<long long>()) + "): " +
                           std::to_string(held.at("lifting").get<int>()) + " lift, P(lift) ",
                       0),
            0u)
      << row_text(html, "held-out variants");
}

/// Every <rect> of the held-out plot with its class and data-count, and the lift line's x.
struct HeldOutBars {
  int none{-1};                 ///< the "holds nothing" bar's count (-1: no such bar)
  int right_of_line{0};         ///< binned variants whose bin starts at or above the line
  int binned{0};
  double lift_safety{-1};
};

HeldOutBars held_out_bars(const std::string& html) {
  HeldOutBars b;
  const auto from = html.find("id=\"plot-held-out\"");
  if (from == std::string::npos) return b;
  const std::string plot = html.substr(from, html.find("</svg>", from) - from);
  for (const Tag& t : tags(plot)) {
    if (t.name == "line" && t.has_class("gf-threshold")) b.lift_safety = t.num("data-lift-safety");
  }
  for (const Tag& t : tags(plot)) {
    if (t.name != "rect") continue;
    const int n = std::stoi(t.attr.at("data-count"));
    if (t.has_class("gf-none")) {
      b.none = n;
    } else {
      b.binned += n;
      if (t.num("data-from") >= b.lift_safety) b.right_of_line += n;
    }
  }
  return b;
}

TEST(FirstTryReport, TheHeldOutPlotCountsEveryVariantOnTheRightSideOfTheLiftLine) {
  const ScratchDir scratch("held-out-plot");
  const std::string run = scratch.path() + "/run";
  // A short run (seed 2) whose best lifts as planned (safety factor 1.8); at the thesis' build
  // error some of its variants hold nothing and some still lift (10 of 32).
  Outcome o = gripfarm("run --scenario " + scenario_path("cylinder") +
                           " --set ga.population_size=10 --set ga.generations=20 --seed 2"
                           " --workers 2"
                           " --quiet --run-dir " + run,
                       scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  o = gripfarm("robustness " + run + " --variants 32 --workers 2 --quiet", scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  o = gripfarm("report " + run, scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const auto held = nlohmann::json::parse(read_file(run + "/held-out.json"));
  const std::string html = read_file(run + "/report.html");
  const HeldOutBars bars = held_out_bars(html);
  int zero = 0;
  for (const auto& f : held.at("safety_factors")) zero += f.get<double>() == 0;
  EXPECT_EQ(bars.lift_safety, held.at("lift_safety").get<double>());
  EXPECT_EQ(bars.none, zero > 0 ? zero : -1);
  EXPECT_EQ(bars.binned + std::max(bars.none, 0), 32);
  // The lift line is a bin edge (docs/report.md): the bars right of it are the lifting variants.
  EXPECT_EQ(bars.right_of_line, held.at("lifting").get<int>());
  EXPECT_GT(held.at("lifting").get<int>(), 0);  // both sides are populated, else this proves little
  EXPECT_GT(zero, 0);
  // The sensitivity table lists every source, the strongest first.
  const auto sources = held.at("sensitivity_spearman");
  std::vector<double> shown;
  for (const Tag& t : tags(html))
    if (t.name == "tr" && t.attr.count("data-rho")) shown.push_back(std::abs(t.num("data-rho")));
  EXPECT_EQ(shown.size(), sources.size());
  EXPECT_TRUE(std::is_sorted(shown.rbegin(), shown.rend()));
}

TEST(FirstTryReport, ARunOnSeveralObjectsIsCheckedOnEachAndReportsItsWorst) {
  const ScratchDir scratch("held-out-objects");
  const std::string run = scratch.path() + "/run";
  // The bundled cylinders, smallest first: this short run's best lifts the middle one in every
  // variant and the first in a quarter of them (measured), so the objects' checks differ.
  nlohmann::json listed = nlohmann::json::parse(read_file(scenario_path("cylinders"))).at("objects");
  std::reverse(listed.begin(), listed.end());
  Outcome o = gripfarm("run --scenario " + scenario_path("cylinders") + " --set 'objects=" +
                           listed.dump() + "'" +
                           " --set ga.population_size=10 --set ga.generations=10 --workers 2"
                           " --quiet --run-dir " + run,
                       scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  o = gripfarm("robustness " + run + " --variants 8 --workers 2 --quiet"
                   " --set robust.build_scale=0.1 --set robust.size_pct=1",
               scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const auto held = nlohmann::json::parse(read_file(run + "/held-out.json"));
  ASSERT_EQ(held.at("objects").size(), listed.size());
  // Each object's check ran on that object: its own run directory's scenario says so.
  for (std::size_t j = 0; j < listed.size(); ++j) {
    const auto& one = held["objects"][j];
    EXPECT_EQ(one.at("object").at("index").get<std::size_t>(), j);
    EXPECT_EQ(one.at("object").at("mass_g"), listed[j].at("mass_g"));
    EXPECT_EQ(one.at("variants").get<int>(), 8);
    const std::string dir = run + (j == 0 ? "/held-out" : "/held-out-object-" + std::to_string(j));
    const auto checked = nlohmann::json::parse(read_file(dir + "/scenario.json"));
    EXPECT_EQ(checked.at("object").at("radius_mm"), listed[j].at("radius_mm")) << j;
    EXPECT_FALSE(checked.contains("objects"));
  }
  // The top level is the worst object's: the lowest P(lift), then the lowest 10 % quantile.
  std::size_t worst = 0;
  const auto key = [&](std::size_t j) {
    const auto& one = held["objects"][j];
    return std::pair{one.at("p_lift").get<double>(),
                     one.at("safety_factor").at("q10").get<double>()};
  };
  for (std::size_t j = 1; j < listed.size(); ++j)
    if (key(j) < key(worst)) worst = j;
  EXPECT_EQ(held.at("worst_object").get<std::size_t>(), worst);
  EXPECT_NE(held["objects"][0].at("lifting"), held["objects"][1].at("lifting"));
  EXPECT_EQ(held.at("safety_factors"), held["objects"][worst].at("safety_factors"));
  o = gripfarm("report " + run, scratch.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string html = read_file(run + "/report.html");
  for (std::size_t j = 0; j < listed.size(); ++j) {
    const std::string name = "held-out object " + std::to_string(j) + " (cylinder " +
                             listed[j].at("mass_g").dump() + " g)";
    EXPECT_EQ(row_text(html, name).rfind(std::to_string(held["objects"][j].at("lifting").get<int>()) +
                                             " lift, P(lift) ",
                                         0),
              0u)
        << name << ": " << row_text(html, name);
  }
}

}  // namespace
}  // namespace gripfarm::report_test
