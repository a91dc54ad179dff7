// The report's "First try" section (docs/robust.md) on a real robust run and its held-out check:
// what it says is what result.json and held-out.json say.

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace gripfarm::report_test
