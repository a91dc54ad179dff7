#pragma once
// Depth- and size-limited JSON reading for every document GripFarm reads: scenario files,
// `--set` values, network messages, and the small files it reads whole (result.json,
// status.json, key files, the allow-list). nlohmann's parser and destructor are iterative, but
// copying a value and dump() recurse once per level: 100,000 nested brackets overflow the stack
// there. Text nesting deeper than kMaxJsonDepth is refused before it is parsed; a file larger
// than its cap is refused after reading one byte past the cap (never all of /dev/zero).

#include <cstddef>
#include <stdexcept>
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

/// Largest small file read whole (result.json, status.json, a key file, an allow-list of about
/// 20,000 keys): 1 MiB, hundreds of times what GripFarm writes.
inline constexpr std::size_t kMaxSmallFileBytes = std::size_t{1} << 20;

/// A file that cannot be read, or is larger than its cap.
class FileLimitError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The content of `path`, read up to `max_bytes` + 1 bytes. Throws FileLimitError "PATH: cannot
/// open WHAT (reason)" or "PATH: larger than the MAX bytes allowed for WHAT" (`what` e.g. "the
/// scenario file"); a non-regular file (/dev/zero, a pipe) is read the same way, never whole.
std::string read_capped_file(const std::string& path, std::size_t max_bytes,
                             const std::string& what);

}  // namespace gripfarm
