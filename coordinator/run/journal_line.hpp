#pragma once
// What the journal's writer and its reader share about a line (docs/journal.md): the checksum
// field that seals it, bound to the run id, the withdrawal line's start, and when a result entry
// carries its holding figures.

#include <cstddef>
#include <string>
#include <string_view>

namespace gripfarm {

struct EvalResult;

namespace journal_line {

inline constexpr std::string_view kCrcField = R"(,"crc":")";
inline constexpr std::size_t kSealLength = kCrcField.size() + 8 + 2;  // ,"crc":"xxxxxxxx"}
inline constexpr std::string_view kWithdrawalStart = R"({"type":"withdrawal",)";

/// A line's checksum: CRC-32C over the run id, then the body (format 3), so a line copied from
/// another run's journal fails it. The run id's part is the same for every line of a run.
std::string line_crc(std::string_view run_id, std::string_view body);

/// The thesis figure an entry without figures stands for: a penalty's is the penalty, an
/// analytic objective has none.
inline double default_thesis_fitness(bool penalised, double fitness) {
  return penalised ? fitness : 0.0;
}

/// True when a result carries more than its fitness and reason for the cache: the holding
/// figures of a simulated gripper design (docs/journal.md, "Result entries").
bool has_holding_figures(const EvalResult& e);

}  // namespace journal_line
}  // namespace gripfarm
