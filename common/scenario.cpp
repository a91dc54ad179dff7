#include "common/scenario.hpp"

#include <cstdio>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/json_limits.hpp"
#include "common/scenario_reading.hpp"

namespace gripfarm {

namespace {

using scenario_reading::Field;
using scenario_reading::ranged;
using scenario_reading::read_fields;

constexpr Field<Scenario> kTopLevelFields[] = {
    {"timeout_s", &Scenario::timeout_s},
    {"lift_threshold", &Scenario::lift_threshold},
    {"lift_safety", &Scenario::lift_safety},
};

constexpr Field<FaultSpec> kFaultFields[] = {
    {"hang_probability", &FaultSpec::hang_probability},
    {"crash_probability", &FaultSpec::crash_probability},
};

/// Sets `doc[a][b]...` from "a.b=value"; the value is JSON if it parses, else a string.
void apply_override(nlohmann::json& doc, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set '" + assignment + "': expected dotted.key=value");
  }
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  try {  // a key or a raw-string value enters the document, whose dump() needs valid UTF-8
    (void)nlohmann::json(assignment).dump();
  } catch (const nlohmann::json::type_error&) {
    std::string shown = assignment;  // printable whatever the terminal's encoding
    for (char& c : shown) {
      if (static_cast<unsigned char>(c) >= 0x80) c = '?';
    }
    throw ConfigError("--set '" + shown + "': not valid UTF-8");
  }
  if (json_nests_deeper_than(text)) {
    throw ConfigError("--set " + path + ": value " + json_depth_problem());
  }
  nlohmann::json value = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;
  nlohmann::json* node = &doc;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw ConfigError("--set '" + assignment + "': empty key segment");
    if (!node->is_object()) {
      throw ConfigError("--set " + path + ": '" + path.substr(0, start - 1) + "' is not an object");
    }
    if (dot == std::string::npos) {
      (*node)[part] = std::move(value);
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = nlohmann::json::object();
    start = dot + 1;
  }
}

Bounds analytic_bounds(const std::string& function, int dim) {
  const double half = function == "rosenbrock" ? 2.048 : 5.12;
  return Bounds{std::vector<double>(dim, -half), std::vector<double>(dim, half)};
}

/// The keys of an analytic objective (sphere, rastrigin, ...): dimension, synthetic, bounds.
void read_analytic(ConfigReader& r, Scenario& s) {
  s.dimension = static_cast<int>(r.integer("dimension", s.dimension, 1, 10000));
  std::string function = s.objective;
  if (s.objective == "synthetic") {
    auto syn = r.child("synthetic");
    SyntheticSpec& spec = s.synthetic;
    spec.function = syn.choice("function", spec.function, {"sphere", "rastrigin", "rosenbrock"});
    spec.mean_sleep_s = ranged(syn, "mean_sleep_s", spec.mean_sleep_s);
    spec.distribution =
        syn.choice("distribution", spec.distribution, {"constant", "exponential", "pareto"});
    spec.pareto_shape = ranged(syn, "pareto_shape", spec.pareto_shape);
    syn.reject_unknown();
    function = spec.function;
  }
  const Bounds derived = analytic_bounds(function, s.dimension);
  auto b = r.child("bounds");
  const auto dim = static_cast<std::size_t>(s.dimension);
  s.bounds.lower = scenario_reading::read_bound_vector(b, "lower", dim, derived.lower);
  s.bounds.upper = scenario_reading::read_bound_vector(b, "upper", dim, derived.upper);
  b.reject_unknown();
}

}  // namespace

std::vector<double> scenario_reading::read_bound_vector(ConfigReader& r, const std::string& key,
                                                        std::size_t dim,
                                                        std::vector<double> fallback) {
  if (!r.has(key)) return fallback;
  const nlohmann::json& v = r.raw(key);
  std::vector<double> out;
  if (v.is_object() && dim == kGeneCount) {  // {"l1": .., ...}: named genes
    const auto named = genes_from_json(v, r.key_path(key)).to_array();
    return std::vector<double>(named.begin(), named.end());
  }
  if (!v.is_array() || v.size() != dim) {
    r.fail(key, "must be an array of " + std::to_string(dim) + " numbers" +
                    (dim == kGeneCount ? " or an object of the 8 named genes" : ""));
  }
  for (const auto& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) r.fail(key, "must hold finite numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

Scenario parse_scenario(const nlohmann::json& input, const std::vector<std::string>& overrides) {
  nlohmann::json doc = input;
  if (!doc.is_object()) throw ConfigError("scenario: must be a JSON object");
  for (const auto& o : overrides) apply_override(doc, o);

  ConfigReader r(doc, "");
  Scenario s;
  s.name = r.text("name", s.name);
  s.objective =
      r.choice("objective", s.objective,
               {"gripper", "sphere", "rastrigin", "rosenbrock", "rotated_ellipsoid", "synthetic"});
  s.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<long long>(s.seed), 0,
                                                std::numeric_limits<long long>::max()));
  read_fields(r, s, kTopLevelFields);
  auto fault = r.child("fault");
  read_fields(fault, s.fault, kFaultFields);
  fault.reject_unknown();

  if (s.is_gripper()) {
    scenario_reading::read_gripper(r, s);
  } else {
    read_analytic(r, s);
  }
  for (std::size_t i = 0; i < s.bounds.lower.size(); ++i) {
    if (!(s.bounds.lower[i] < s.bounds.upper[i])) {
      throw ConfigError("bounds.lower[" + std::to_string(i) +
                        "] = " + std::to_string(s.bounds.lower[i]) + ": must be < bounds.upper[" +
                        std::to_string(i) + "] = " + std::to_string(s.bounds.upper[i]));
    }
  }

  auto ga = r.child("ga");
  s.ga = read_ga_options(ga, static_cast<std::size_t>(s.dimension));
  r.reject_unknown();
  s.source = doc.dump();
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::string text;
  try {
    text = read_capped_file(path, kMaxScenarioFileBytes, "the scenario file");
  } catch (const FileLimitError& e) {
    throw ConfigError(e.what());
  }
  if (json_nests_deeper_than(text)) throw ConfigError(path + ": " + json_depth_problem());
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) throw ConfigError(path + ": not valid JSON");
  try {
    return parse_scenario(doc, overrides);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

nlohmann::json Scenario::source_json() const { return nlohmann::json::parse(source); }

std::string scenario_hash(const Scenario& scenario) {
  std::uint64_t h = 14695981039346656037ULL;  // FNV-1a 64 offset basis (protocol version 2)
  for (unsigned char c : scenario.source) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace gripfarm
