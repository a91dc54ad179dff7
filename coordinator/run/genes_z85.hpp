#pragma once
// A design's genes as the journal writes them (format 5, docs/journal.md): the IEEE-754 bits of
// each gene, most significant byte first, in Z85 (ZeroMQ RFC 32, the encoding CURVE keys use):
// 10 characters per gene, exact, and free of the characters JSON strings escape. Eight genes
// take 80 characters where their shortest exact decimals take about 146.

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gripfarm {

/// Appends the Z85 text of `genes` (10 characters per gene) to `out`.
void append_genes_z85(std::string& out, std::span<const double> genes);

/// The genes a Z85 text holds. Throws std::invalid_argument naming the problem for a text that
/// is not exactly what append_genes_z85 writes (length not a multiple of 10, a character outside
/// Z85's alphabet, a group over 2^32 - 1, a gene that is not finite).
std::vector<double> genes_from_z85(std::string_view text);

}  // namespace gripfarm
