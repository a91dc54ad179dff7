// Depth-limited JSON reading: 100,000 nested brackets in a scenario file, a --set value or a
// network message are refused with the limit named, instead of overflowing the stack.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "common/config_reader.hpp"
#include "common/json_limits.hpp"
#include "common/protocol.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

std::string nested(std::size_t depth, bool closed = true) {
  std::string s(depth, '[');
  if (closed) s += std::string(depth, ']');
  return s;
}

TEST(JsonLimits, DepthIsCountedUpToTheLimitAndRefusedOneLevelPastIt) {
  EXPECT_FALSE(json_nests_deeper_than(nested(kMaxJsonDepth)));
  EXPECT_TRUE(json_nests_deeper_than(nested(kMaxJsonDepth + 1)));
  EXPECT_TRUE(json_nests_deeper_than(nested(kMaxJsonDepth + 1, /*closed=*/false)));
  // Siblings do not add up: 64 arrays side by side nest one level.
  std::string siblings = "[";
  for (std::size_t i = 0; i < 2 * kMaxJsonDepth; ++i) siblings += "[],";
  siblings += "[]]";
  EXPECT_FALSE(json_nests_deeper_than(siblings, 2));
  EXPECT_TRUE(json_nests_deeper_than(siblings, 1));
  // Objects count like arrays.
  EXPECT_TRUE(json_nests_deeper_than(R"({"a":{"b":[1]}})", 2));
  EXPECT_FALSE(json_nests_deeper_than(R"({"a":{"b":[1]}})", 3));
}

TEST(JsonLimits, BracketsInsideStringsAndEscapedQuotesDoNotCount) {
  std::string brackets_in_text = "[\"";
  brackets_in_text.append(200, '[');
  brackets_in_text += "\"]";
  EXPECT_FALSE(json_nests_deeper_than(brackets_in_text, 1));
  // \" does not end the string, so the brackets after it are still text; \\ does end an escape.
  EXPECT_FALSE(json_nests_deeper_than(R"(["a\"[[[[", 1])", 1));
  EXPECT_TRUE(json_nests_deeper_than(R"(["a\\", [[1]]])", 2));
}

TEST(JsonLimits, ADeeplyNestedScenarioFileIsRefusedNamingTheFileAndTheLimit) {
  const std::string path = ::testing::TempDir() + "/deep_scenario.json";
  std::ofstream(path) << R"({"object":{"type":"cylinder","mass_g":10,"mu":0.7,"radius_mm":)"
                      << nested(100000) << "}}";
  try {
    load_scenario(path);
    FAIL() << "accepted 100,000 nested arrays";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("deep_scenario.json: nests deeper than 64 levels"),
              std::string::npos)
        << e.what();
  }
}

TEST(JsonLimits, ADeeplyNestedSetValueIsRefusedNamingTheKey) {
  const nlohmann::json doc = {
      {"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.72}, {"radius_mm", 23.6}}}};
  try {
    parse_scenario(doc, {"object.mass_g=" + nested(100000)});
    FAIL() << "accepted 100,000 nested arrays";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--set object.mass_g: value nests deeper than 64 levels"),
              std::string::npos)
        << e.what();
  }
  // Within the limit the value is read and then refused for its type, as before.
  try {
    parse_scenario(doc, {"object.mass_g=" + nested(kMaxJsonDepth)});
    FAIL() << "accepted an array as mass";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("object.mass_g"), std::string::npos) << e.what();
  }
}

TEST(JsonLimits, ADeeplyNestedMessageIsAProtocolErrorNamingTheLimit) {
  for (const bool closed : {true, false}) {
    const std::string payload =
        R"({"type":"hello","protocol":)" + nested(100000, closed) + (closed ? "}" : "");
    try {
      decode(payload);
      FAIL() << "decoded 100,000 nested arrays";
    } catch (const ProtocolError& e) {
      const std::string what = e.what();
      // Closed brackets are valid JSON: the limit is what refuses them.
      if (closed) {
        EXPECT_NE(what.find("message: nests deeper than 64 levels"), std::string::npos);
      }
      EXPECT_LT(what.size(), 200u) << "the error must not echo the payload";
    }
  }
}

TEST(JsonLimits, AMessageJustWithinTheLimitStillReachesTheProtocolChecks) {
  const std::string payload = R"({"type":"hello","protocol":)" + nested(kMaxJsonDepth - 1) + "}";
  try {
    decode(payload);
    FAIL() << "accepted an array as protocol version";
  } catch (const ProtocolError& e) {
    EXPECT_NE(std::string(e.what()).find("hello.protocol"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace gripfarm
