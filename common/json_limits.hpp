#pragma once
// Depth-limited JSON reading for every document GripFarm reads: scenario files, `--set` values
// and network messages. nlohmann's parser and destructor are iterative, but copying a value and
// dump() recurse once per level: 100,000 nested brackets overflow
// the stack there. Text nesting deeper than kMaxJsonDepth is refused before it is parsed.

#include <cstddef>
#include <string>
#include <string_view>

namespace gripfarm {

/// Deepest nesting of arrays and objects accepted. A scenario nests 4 deep (the document,
/// object, points_mm, one point), the farm's messages fewer than 10: 64 leaves a wide margin.
inline constexpr std::size_t kMaxJsonDepth = 64;

/// True when `text` opens more than `max_depth` arrays/objects at once. One non-recursive pass
/// over the bytes; brackets inside strings (escapes included) do not count. Malformed text is
/// left to the parser: this only measures the depth.
bool json_nests_deeper_than(std::string_view text, std::size_t max_depth = kMaxJsonDepth);

/// "nests deeper than 64 levels": the message for a text json_nests_deeper_than refuses.
std::string json_depth_problem(std::size_t max_depth = kMaxJsonDepth);

}  // namespace gripfarm
