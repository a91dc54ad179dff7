// Fuzzes the scenario reader with --set overrides (common/scenario.*, common/config_reader.*).
// The input is a scenario document, then up to kMaxOverrides lines "#set KEY=VALUE" (a raw
// newline cannot occur inside a JSON string, so the split never cuts a valid document).
// Oracle: the only exception is a std::invalid_argument (a ConfigError, or the genes' own error
// for example_genes), which the CLI reports with exit code 2; an accepted scenario's validated
// document (`source`, overrides applied) parses again to the same document and hash, with bounds
// of the scenario's dimension and lower < upper.

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using gripfarm::fuzz::check;

constexpr std::size_t kMaxOverrides = 4;

constexpr std::string_view kSetLine = "\n#set ";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::size_t cut = input.find(kSetLine);
  const std::string_view document = input.substr(0, cut);
  std::vector<std::string> overrides;
  while (cut != std::string_view::npos && overrides.size() < kMaxOverrides) {
    const std::size_t start = cut + kSetLine.size();
    cut = input.find(kSetLine, start);
    overrides.emplace_back(input.substr(start, cut == std::string_view::npos ? cut : cut - start));
  }

  const nlohmann::json doc = nlohmann::json::parse(document, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;  // load_scenario refuses it before parse_scenario
  gripfarm::Scenario scenario;
  try {
    scenario = gripfarm::parse_scenario(doc, overrides);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const auto dim = static_cast<std::size_t>(scenario.dimension);
  check(scenario.bounds.lower.size() == dim && scenario.bounds.upper.size() == dim,
        "bounds do not have the scenario's dimension");
  for (std::size_t i = 0; i < dim; ++i) {
    check(scenario.bounds.lower[i] < scenario.bounds.upper[i],
          "accepted bounds with lower >= upper");
  }
  gripfarm::Scenario again;
  try {
    again = gripfarm::parse_scenario(scenario.source_json());
  } catch (const std::invalid_argument&) {
    check(false, "the validated document of an accepted scenario is refused");
  }
  check(again.source == scenario.source, "re-reading the validated document changes it");
  check(gripfarm::scenario_hash(again) == gripfarm::scenario_hash(scenario),
        "re-reading the validated document changes its hash");
  return 0;
}
