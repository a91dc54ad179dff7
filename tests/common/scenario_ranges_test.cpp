// Every numeric scenario key and every gene has a physical range: both ends are accepted, a value
// 1 % past either end is refused with a message naming the key, the value and the range.

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "common/config_reader.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

bool is_integer_key(std::string_view key) {
  return key.starts_with("elements.") || key == "contact.points_per_tip" || key == "build.layers" ||
         key == "robust.variants";
}

std::string number_text(double v) {
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}

/// A valid document for the key: the object type that reads it, and the neighbouring values a
/// relation between keys needs (descent < pos_ground, edge radius <= half the box).
nlohmann::json document_for(std::string_view key, double value) {
  nlohmann::json object = {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.7}, {"radius_mm", 20}};
  if (key == "object.height_mm" || key == "object.half_angle_deg") {
    object = {
        {"type", "prism"}, {"mass_g", 10}, {"mu", 0.7}, {"height_mm", 30}, {"half_angle_deg", 30}};
  } else if (key == "object.width_mm" || key == "object.edge_radius_mm") {
    object = {{"type", "box"}, {"mass_g", 10}, {"mu", 0.7}, {"width_mm", 500}, {"height_mm", 500}};
  }
  nlohmann::json doc = {{"object", object}};
  if (key.starts_with("synthetic.")) doc = {{"objective", "synthetic"}};
  if (key == "environment.pos_ground_mm" && value < 31) doc["environment"]["descent_mm"] = 0.1;
  if (key == "environment.descent_mm" && value > 89) doc["environment"]["pos_ground_mm"] = 2000;
  return doc;
}

/// The ConfigError message for `key` = `value`; "" when accepted.
std::string error_for(std::string_view key, double value) {
  try {
    const std::string set = std::string(key) + "=" + number_text(value);
    parse_scenario(document_for(key, value), {set});
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioRanges, EveryNumericKeyAcceptsBothEndsOfItsRange) {
  for (const KeyRange& k : scenario_key_ranges()) {
    if (k.key == "object.points_mm") continue;  // a contour, tested below
    EXPECT_EQ(error_for(k.key, k.range.min), "") << k.key << " = " << k.range.min;
    EXPECT_EQ(error_for(k.key, k.range.max), "") << k.key << " = " << k.range.max;
  }
}

TEST(ScenarioRanges, EveryNumericKeyRefusesAValueJustPastEitherEndNamingKeyValueAndRange) {
  for (const KeyRange& k : scenario_key_ranges()) {
    if (k.key == "object.points_mm") continue;
    const bool integral = is_integer_key(k.key);
    // 1 % of the end's magnitude (of the range's span at an end of 0); integers one past.
    auto step = [&](double end) {
      return integral ? 1.0 : 0.01 * (end != 0 ? std::abs(end) : k.range.max - k.range.min);
    };
    for (const double outside :
         {k.range.min - step(k.range.min), k.range.max + step(k.range.max)}) {
      const std::string message = error_for(k.key, outside);
      // The value as the document holds it (JSON may print 1.01e11 as 101000000000.0).
      const std::string shown = nlohmann::json::parse(number_text(outside)).dump();
      const std::string expected = std::string(k.key) + " = " + shown + ": " +
                                   (integral ? "must be in [" : range_rule(k.range));
      EXPECT_NE(message.find(expected), std::string::npos)
          << k.key << " = " << outside << "\n  got: " << message << "\n  want: " << expected;
    }
  }
}

TEST(ScenarioRanges, TheReportedExtremeValuesAreRefused) {
  // What a tester fed `gripfarm eval` before the ranges existed: each made ODE abort.
  EXPECT_NE(error_for("material.density_kg_m3", 1e308).find("must be in [10, 100000] kg/m^3"),
            std::string::npos);
  EXPECT_NE(error_for("material.density_kg_m3", 1e-300).find("material.density_kg_m3 = 1e-300"),
            std::string::npos);
  EXPECT_NE(error_for("material.thickness_mm", 1e-300).find("must be in [0.1, 100] mm"),
            std::string::npos);
  EXPECT_NE(error_for("simulation.time_step_s", 1e-300).find("must be in [1e-06, 0.1] s"),
            std::string::npos);
}

TEST(ScenarioRanges, PolygonCoordinatesHaveARange) {
  const PhysicalRange* range = nullptr;
  for (const KeyRange& k : scenario_key_ranges())
    if (k.key == "object.points_mm") range = &k.range;
  ASSERT_NE(range, nullptr);
  auto polygon = [](double x) {
    return nlohmann::json{{"object",
                           {{"type", "polygon"},
                            {"mass_g", 10},
                            {"mu", 0.7},
                            {"points_mm", {{-x, 0}, {x, 0}, {0, 100}}}}}};
  };
  EXPECT_NO_THROW(parse_scenario(polygon(range->max)));
  try {
    parse_scenario(polygon(range->max * 1.01));
    FAIL() << "accepted a coordinate past the range";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("object.points_mm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(range_rule(*range)), std::string::npos) << e.what();
  }
}

TEST(GeneRanges, BothEndsOfEveryGeneAreAcceptedAndOnePercentPastAreRefused) {
  const Genes inside = Genes::parse_csv("9,3,9,3,5,3,5,35");
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const PhysicalRange& r = kGeneRanges[i];
    for (const double end : {r.min, r.max}) {
      auto values = inside.to_array();
      values[i] = end;
      EXPECT_NO_THROW(check_gene_ranges(Genes::from_array(values), "genes")) << kGeneNames[i];
      values[i] = end + 0.01 * std::abs(end) * (end == r.min ? -1 : 1);
      try {
        check_gene_ranges(Genes::from_array(values), "genes");
        ADD_FAILURE() << kGeneNames[i] << " = " << values[i] << " accepted";
      } catch (const std::invalid_argument& e) {
        const std::string want = "genes." + std::string(kGeneNames[i]) + " = " +
                                 number_text(values[i]) + ": " + range_rule(r);
        EXPECT_EQ(e.what(), want);
      }
    }
  }
  auto values = inside.to_array();
  values[2] = std::nan("");
  EXPECT_THROW(check_gene_ranges(Genes::from_array(values), "genes"), std::invalid_argument);
}

TEST(GeneRanges, ScenarioBoundsMustLieInsideThePhysicalRanges) {
  nlohmann::json doc = {
      {"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.7}, {"radius_mm", 20}}}};
  doc["bounds"]["upper"] = {10, 5, 12, 5, 1e29, 5, 45, 70};
  try {
    parse_scenario(doc);
    FAIL() << "accepted l3 up to 1e29 mm";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "bounds.upper.l3 = 1e+29: must be in [0.1, 500] mm");
  }
}

TEST(GeneRanges, DerivedBoundsStayInsideThePhysicalRangesForAHugeSetUp) {
  // A 1 m wide box would derive l1 up to 3.2 W / 5 = 640 mm.
  const Scenario s = parse_scenario(
      {{"object",
        {{"type", "box"}, {"mass_g", 10}, {"mu", 0.7}, {"width_mm", 1000}, {"height_mm", 500}}}});
  EXPECT_EQ(s.bounds.upper[0], kGeneRanges[0].max);
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    EXPECT_GE(s.bounds.lower[i], kGeneRanges[i].min) << kGeneNames[i];
    EXPECT_LE(s.bounds.upper[i], kGeneRanges[i].max) << kGeneNames[i];
  }
}

TEST(GeneRanges, AnExampleGeneOutsideItsRangeIsNamedByItsKeyPath) {
  nlohmann::json doc = {
      {"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.7}, {"radius_mm", 20}}}};
  doc["example_genes"] = {{"l1", 9}, {"w1", 3}, {"l2", 9},    {"w2", 3},
                          {"l3", 0}, {"w3", 3}, {"alpha", 5}, {"beta", 35}};
  try {
    parse_scenario(doc);
    FAIL() << "accepted l3 = 0";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "example_genes.l3 = 0: must be in [0.1, 500] mm");
  }
}

}  // namespace
}  // namespace gripfarm
