#include "common/genes.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

namespace gripfarm {

std::array<double, kGeneCount> Genes::to_array() const {
  return {l1_mm, w1_mm, l2_mm, w2_mm, l3_mm, w3_mm, alpha_deg, beta_deg};
}

Genes Genes::from_array(const std::array<double, kGeneCount>& v) {
  return Genes{v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
}

Genes Genes::parse_csv(std::string_view text) {
  std::vector<std::string> fields;
  std::string current;
  for (char ch : text) {
    if (ch == ',') {
      fields.push_back(current);
      current.clear();
    } else if (ch != ' ') {
      current.push_back(ch);
    }
  }
  fields.push_back(current);
  if (fields.size() != kGeneCount) {
    throw std::invalid_argument(
        "genes: expected 8 comma-separated numbers (l1,w1,l2,w2,l3,w3,alpha,beta), got " +
        std::to_string(fields.size()));
  }
  std::array<double, kGeneCount> values{};
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const std::string& f = fields[i];
    double value = 0;
    const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
    if (f.empty() || ec != std::errc() || end != f.data() + f.size() || !std::isfinite(value)) {
      throw std::invalid_argument("genes: " + std::string(kGeneNames[i]) + " = '" + f +
                                  "' is not a finite number");
    }
    values[i] = value;
  }
  return from_array(values);
}

void check_gene_ranges(const Genes& genes, const std::string& where) {
  const auto values = genes.to_array();
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const PhysicalRange& range = kGeneRanges[i];
    if (!range.contains(values[i])) {
      std::ostringstream value;
      value.precision(12);
      value << values[i];
      throw std::invalid_argument(where + "." + std::string(kGeneNames[i]) + " = " + value.str() +
                                  ": " + range_rule(range));
    }
  }
}

nlohmann::json genes_to_json(const Genes& genes) {
  nlohmann::json j = nlohmann::json::object();
  const auto values = genes.to_array();
  for (std::size_t i = 0; i < kGeneCount; ++i) j[std::string(kGeneNames[i])] = values[i];
  return j;
}

Genes genes_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw std::invalid_argument(where + ": must be an object of the 8 genes");
  std::array<double, kGeneCount> values{};
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const std::string name(kGeneNames[i]);
    const auto it = j.find(name);
    if (it == j.end()) throw std::invalid_argument(where + "." + name + ": missing");
    if (!it->is_number() || !std::isfinite(it->get<double>())) {
      throw std::invalid_argument(where + "." + name + ": must be a finite number");
    }
    values[i] = it->get<double>();
  }
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (auto n : kGeneNames) known = known || key == n;
    if (!known) throw std::invalid_argument(where + "." + key + ": unknown gene");
  }
  return Genes::from_array(values);
}

}  // namespace gripfarm
