#include "coordinator/run/genes_z85.hpp"

#include <zmq.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace gripfarm {

namespace {

constexpr std::size_t kCharsPerGene = 10;  // 8 bytes: two Z85 groups of 4 bytes -> 5 characters

void put_bits(std::uint8_t* out, double gene) {
  const auto bits = std::bit_cast<std::uint64_t>(gene);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
}

}  // namespace

void append_genes_z85(std::string& out, std::span<const double> genes) {
  std::uint8_t bytes[8];
  char text[kCharsPerGene + 1];
  for (const double gene : genes) {
    put_bits(bytes, gene);
    zmq_z85_encode(text, bytes, sizeof bytes);
    out.append(text, kCharsPerGene);
  }
}

std::vector<double> genes_from_z85(std::string_view text) {
  if (text.size() % kCharsPerGene != 0)
    throw std::invalid_argument("genes: Z85 text of " + std::to_string(text.size()) +
                                " characters, not a multiple of 10 (10 per gene)");
  std::vector<double> genes;
  genes.reserve(text.size() / kCharsPerGene);
  char group[kCharsPerGene + 1];
  char again[kCharsPerGene + 1];
  std::uint8_t bytes[8];
  for (std::size_t at = 0; at < text.size(); at += kCharsPerGene) {
    for (std::size_t i = 0; i < kCharsPerGene; ++i) {
      // libzmq 4.3's decoder indexes its table without a range check: keep it inside.
      const char c = text[at + i];
      if (c < '!' || c > '~' || c == '"' || c == '\\' || c == '\'' || c == ',' || c == ';' ||
          c == '_' || c == '`' || c == '|' || c == '~')
        throw std::invalid_argument("genes: a character outside Z85's alphabet in gene " +
                                    std::to_string(at / kCharsPerGene + 1));
      group[i] = c;
    }
    group[kCharsPerGene] = '\0';
    zmq_z85_decode(bytes, group);
    // Exactly one text encodes each 8 bytes: one that does not re-encode to itself overflowed.
    zmq_z85_encode(again, bytes, sizeof bytes);
    if (std::string_view(again, kCharsPerGene) != std::string_view(group, kCharsPerGene))
      throw std::invalid_argument("genes: gene " + std::to_string(at / kCharsPerGene + 1) +
                                  " is not a Z85 encoding of 8 bytes (a group over 2^32 - 1)");
    std::uint64_t bits = 0;
    for (const std::uint8_t b : bytes) bits = bits << 8 | b;
    const double gene = std::bit_cast<double>(bits);
    if (!std::isfinite(gene))
      throw std::invalid_argument("genes: gene " + std::to_string(at / kCharsPerGene + 1) +
                                  " is not a finite number");
    genes.push_back(gene);
  }
  return genes;
}

}  // namespace gripfarm
