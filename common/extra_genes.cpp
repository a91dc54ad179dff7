#include "common/extra_genes.hpp"

#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gripfarm {

namespace {

constexpr std::array<std::string_view, 3> kExtraGeneKeys{
    "environment.pos_ground_mm", "environment.descent_mm", "environment.speed_mm_s"};

/// The field an extra-gene key names (const or not, as `env` is).
template <class Environment>
auto* environment_field(Environment& env, std::string_view key) {
  if (key == "environment.pos_ground_mm") return &env.pos_ground_mm;
  if (key == "environment.descent_mm") return &env.descent_mm;
  if (key == "environment.speed_mm_s") return &env.speed_mm_s;
  throw std::logic_error(std::string(key) + ": not an extra-gene key");
}

const PhysicalRange& key_range(std::string_view key) {
  for (const KeyRange& k : scenario_key_ranges())
    if (k.key == key) return k.range;
  throw std::logic_error(std::string(key) + ": no physical range");
}

}  // namespace

std::span<const std::string_view> extra_gene_keys() { return kExtraGeneKeys; }

double environment_value(const EnvironmentSpec& environment, std::string_view key) {
  return *environment_field(environment, key);
}

void apply_extra_genes(Scenario& s, std::span<const double> extras) {
  if (extras.size() != s.extra_genes.size()) {
    throw std::invalid_argument("genes: the scenario declares " +
                                std::to_string(s.extra_genes.size()) + " extra genes, got " +
                                std::to_string(extras.size()));
  }
  for (std::size_t i = 0; i < extras.size(); ++i) {
    const std::string& key = s.extra_genes[i].key;
    const PhysicalRange& range = key_range(key);
    if (!range.contains(extras[i])) {
      std::ostringstream message;
      message.precision(17);
      message << "genes[" << kGeneCount + i << "] (" << key << ") = " << extras[i] << ": "
              << range_rule(range);
      throw std::invalid_argument(message.str());
    }
    *environment_field(s.environment, key) = extras[i];
  }
  if (!extras.empty() && !(s.environment.descent_mm < s.environment.pos_ground_mm)) {
    std::ostringstream message;
    message.precision(17);
    message << "genes: environment.descent_mm = " << s.environment.descent_mm
            << " must be < environment.pos_ground_mm = " << s.environment.pos_ground_mm
            << " (E would hit the ground)";
    throw std::invalid_argument(message.str());
  }
}

Scenario with_extra_genes(const Scenario& scenario, std::span<const double> design) {
  Scenario placed = scenario;
  apply_extra_genes(placed, extras_of(design));
  return placed;
}

}  // namespace gripfarm
