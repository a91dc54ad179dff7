#pragma once
// The identity of a design for caching: the exact bit patterns of its genes, so two individuals
// share a result only when they are the same doubles (no rounding, -0.0 differs from 0.0).

#include <cstring>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace gripfarm {

using GeneKey = std::string;

inline GeneKey gene_key(const std::vector<double>& genes) {
  GeneKey key(genes.size() * sizeof(double), '\0');
  if (!genes.empty()) std::memcpy(key.data(), genes.data(), key.size());
  return key;
}

struct GeneKeyHash {
  std::size_t operator()(std::string_view key) const noexcept {
    return std::hash<std::string_view>{}(key);
  }
};

}  // namespace gripfarm
