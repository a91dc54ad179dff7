#pragma once
// A closed interval a scenario value or a gene must lie in, so the simulation only ever sees
// values it is built and tested for (docs/scenario.md lists every range).

#include <sstream>
#include <string>
#include <string_view>

namespace gripfarm {

struct PhysicalRange {
  double min;
  double max;
  std::string_view unit;  ///< for messages; "" for dimensionless values

  bool contains(double x) const { return x >= min && x <= max; }  // false for NaN
};

/// "must be in [0.1, 500] mm".
inline std::string range_rule(const PhysicalRange& range) {
  std::ostringstream out;
  out.precision(12);
  out << "must be in [" << range.min << ", " << range.max << "]";
  if (!range.unit.empty()) out << " " << range.unit;
  return out.str();
}

}  // namespace gripfarm
