// Fuzzes journal replay (coordinator/run/journal.*): the input is written to a file and read back
// with read_journal, as a resumed run does, with and without --repair. Oracle: only a
// JournalError escapes (damage refused, another format); a journal read has valid_bytes up to
// its last complete line, as many cached designs as results counted, no more lines counted than
// it has, and skips lines only under --repair. Its complaints are silenced.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

#include "coordinator/run/journal.hpp"
#include "coordinator/run/result_cache.hpp"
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

/// Reads the journal at `path` as a resume does (with or without --repair). Only a
/// JournalError (a damaged line, another format) may escape: anything else is a bug.
bool replay_journal(const std::string& path, bool repair, gripfarm::ResultCache& cache,
                    gripfarm::JournalReplay& replay) {
  gripfarm::JournalReadOptions options;
  options.repair = repair;
  try {
    gripfarm::read_journal(path, options, cache, replay);
    return true;
  } catch (const gripfarm::JournalError&) {
    return false;
  }
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = journal_path();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    check(static_cast<bool>(out), "cannot write the journal file");
  }
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t last_newline = text.rfind('\n');
  const std::uint64_t complete = last_newline == std::string_view::npos ? 0 : last_newline + 1;
  const auto lines = static_cast<long long>(std::count(text.begin(), text.end(), '\n'));
  for (const bool repair : {false, true}) {
    gripfarm::ResultCache cache(1000000);
    gripfarm::JournalReplay replay;
    if (!replay_journal(path, repair, cache, replay)) continue;
    check(replay.valid_bytes == complete,
          "valid_bytes is not the length up to the last complete line");
    check(static_cast<long long>(cache.size()) == replay.results,
          "the cache does not hold the results counted");
    check(replay.dispatch_lines + replay.result_lines + replay.repaired_lines <= lines,
          "more lines counted than the journal has");
    check(repair || replay.repaired_lines == 0, "lines skipped without --repair");
  }
  return 0;
}
