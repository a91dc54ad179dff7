// write_file_atomically with two writers of one path, as when a live run refreshes its report
// while `gripfarm report` writes the same report.html: neither fails, the file always holds one
// writer's whole text, and no temporary file is left behind.

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <latch>
#include <string>
#include <thread>

#include "coordinator/run/run_record.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(AtomicWrite, TwoWritersOfOnePathNeitherFailsNorTearsTheFile) {
  TempDir dir;
  const std::string path = dir.path("report.html");
  // Large enough that one write takes several system calls' time.
  const std::string a(256 * 1024, 'a'), b(256 * 1024, 'b');
  std::atomic<int> failures{0}, torn{0};
  std::latch start(2);
  const auto writer = [&](const std::string& text) {
    start.arrive_and_wait();
    for (int i = 0; i < 50; ++i) {
      try {
        write_file_atomically(path, text);
      } catch (const std::exception&) {
        ++failures;
      }
      const std::string now = read_all(path);
      if (now != a && now != b) ++torn;
    }
  };
  std::thread first(writer, a), second(writer, b);
  first.join();
  second.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(torn.load(), 0);
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "report.html");
    ++files;
  }
  EXPECT_EQ(files, 1u);
  EXPECT_EQ(std::filesystem::status(path).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                std::filesystem::perms::group_read | std::filesystem::perms::others_read);
}

}  // namespace
}  // namespace gripfarm::test
