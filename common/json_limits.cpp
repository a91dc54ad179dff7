#include "common/json_limits.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace gripfarm {

bool json_nests_deeper_than(std::string_view text, std::size_t max_depth) {
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) return true;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return false;
}

std::string json_depth_problem(std::size_t max_depth) {
  return "nests deeper than " + std::to_string(max_depth) + " levels";
}

std::string read_capped_file(const std::string& path, std::size_t max_bytes,
                             const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileLimitError(path + ": cannot open " + what + " (" + std::strerror(errno) + ")");
  // Read one byte past the limit, never more (a path such as /dev/zero has no end), in pieces:
  // a buffer of the whole limit would be cleared and faulted in page by page for a small file.
  std::string text;
  constexpr std::size_t kPiece = 64 * 1024;
  while (in && text.size() <= max_bytes) {
    const std::size_t at = text.size();
    text.resize(std::min(max_bytes + 1, at + kPiece));
    in.read(text.data() + at, static_cast<std::streamsize>(text.size() - at));
    text.resize(at + static_cast<std::size_t>(in.gcount()));
  }
  if (text.size() > max_bytes) {
    throw FileLimitError(path + ": larger than the " + std::to_string(max_bytes) +
                         " bytes allowed for " + what);
  }
  return text;
}

}  // namespace gripfarm
