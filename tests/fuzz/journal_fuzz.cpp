// Fuzzes journal replay (coordinator/journal.*): the input is written to a file and read back
// with read_journal, as a resumed run does. Oracle: it never throws for a readable file,
// valid_bytes is the length up to the last complete line, and it counts no more results than
// result lines. Its complaints about unreadable lines are silenced.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

#include "coordinator/journal.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using gripfarm::fuzz::check;

const std::string& journal_path() {
  static const std::string path =
      (std::filesystem::temp_directory_path() /
       ("gripfarm-journal-fuzz-" + std::to_string(::getpid()) + ".jsonl"))
          .string();
  static const bool cleanup = [] {
    std::atexit([] { std::remove(path.c_str()); });
    std::cerr.rdbuf(nullptr);  // read_journal reports every unreadable line
    return true;
  }();
  (void)cleanup;
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = journal_path();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    check(static_cast<bool>(out), "cannot write the journal file");
  }
  const gripfarm::JournalReplay replay = gripfarm::read_journal(path);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t last_newline = text.rfind('\n');
  const std::uint64_t complete = last_newline == std::string_view::npos ? 0 : last_newline + 1;
  check(replay.valid_bytes == complete,
        "valid_bytes is not the length up to the last complete line");
  check(static_cast<long long>(replay.results.size()) <= replay.result_lines,
        "more results than result lines");
  const auto lines = static_cast<long long>(std::count(text.begin(), text.end(), '\n')) +
                     (complete < size ? 1 : 0);
  // A line is a dispatch or a result or neither; an unreadable one may also be counted as skipped.
  check(replay.dispatches + replay.result_lines <= lines && replay.skipped_lines <= lines,
        "more lines counted than the journal has");
  return 0;
}
