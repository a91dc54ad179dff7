#pragma once
// The scenario reader's own tools, shared by its parts: scenario.cpp (the top level, the
// analytic objectives and the optimiser), scenario_gripper.cpp (the gripper, its physics and
// its checks), scenario_object.cpp (the object) and scenario_ranges.cpp (every number's range).
// Only common/scenario*.cpp include it.

#include <cstddef>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "common/config_reader.hpp"
#include "common/physical_range.hpp"
#include "common/scenario.hpp"

namespace gripfarm::scenario_reading {

/// The range of a numeric key (dotted path; objects[i].k has object.k's) in
/// scenario_key_ranges(). Throws std::logic_error for a key the table lacks.
const PhysicalRange& range_of(const std::string& dotted_key);

/// A number of `r`'s object within its key's range; `fallback` when absent (none: required).
double ranged(ConfigReader& r, const std::string& key, std::optional<double> fallback);
/// An integer within its key's range (whose ends are integral).
int ranged_int(ConfigReader& r, const std::string& key, long long fallback);

/// One numeric key of a section and the member of the section's struct that holds it.
template <class Spec>
struct Field {
  const char* key;
  std::variant<double Spec::*, int Spec::*> member;
};

/// Reads `fields` in their order (the first bad one is the error reported) through the range
/// table. An absent key keeps the member's value, so a default is written once: the struct's
/// in-class initialiser, or a default derived from other keys and set before the call.
template <class Spec, std::size_t N>
void read_fields(ConfigReader& r, Spec& spec, const Field<Spec> (&fields)[N]) {
  for (const Field<Spec>& f : fields) {
    std::visit(
        [&](auto member) {
          if constexpr (std::is_same_v<std::remove_cvref_t<decltype(spec.*member)>, int>) {
            spec.*member = ranged_int(r, f.key, spec.*member);
          } else {
            spec.*member = ranged(r, f.key, spec.*member);
          }
        },
        f.member);
  }
}

/// bounds.lower or bounds.upper: `dim` finite numbers (an array, or for the gripper an object of
/// the 8 named genes); `fallback` when absent.
std::vector<double> read_bound_vector(ConfigReader& r, const std::string& key, std::size_t dim,
                                      std::vector<double> fallback);

/// One object (`object`, or an entry of `objects`): its type's keys, unknown keys rejected.
ObjectSpec read_object(ConfigReader& r);

/// Every key of an objective "gripper" scenario below the top level's name, objective, seed,
/// timeout, lift and fault keys, and above `ga`: object(s), physics, checks, bounds, extra
/// genes, robustness and example genes (scenario_gripper.cpp).
void read_gripper(ConfigReader& r, Scenario& s);

}  // namespace gripfarm::scenario_reading
