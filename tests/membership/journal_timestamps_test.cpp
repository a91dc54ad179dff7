// Journal lines carry their wall-clock time `t` (unix seconds, milliseconds), non-decreasing; a
// journal whose lines have no time (`t` is optional when read) still resumes to the
// uninterrupted result, bit for bit (docs/journal.md).

#include <gtest/gtest.h>

#include "coordinator/run/crc32c.hpp"
#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

/// The line without its "t" field, sealed again for `run_id` with the checksum of the new body.
std::string without_time(const std::string& line, const std::string& run_id) {
  const std::regex t(R"(,"t":[0-9.]+)");
  std::string body = std::regex_replace(line.substr(0, line.size() - 18), t, "");
  const std::string crc = crc32c_hex(crc32c(body, crc32c(run_id)));
  return body + R"(,"crc":")" + crc + "\"}";
}

TEST(JournalTime, EveryLineHasANonDecreasingTimeWithinTheRun) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(8, 10, 0.002).dump());
  const double before = unix_now();
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                   dir.path("run"), "--quiet"});
  ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  const double after = unix_now();
  std::istringstream in(read_file(dir.path("run/journal.jsonl")));
  std::map<std::string, double> last_per_worker;
  double last = 0;
  std::size_t results = 0;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    ASSERT_TRUE(j.contains("t") && j["t"].is_number()) << line;
    const double t = j["t"].get<double>();
    EXPECT_GE(t, before - 0.01) << line;
    EXPECT_LE(t, after + 0.01) << line;
    EXPECT_GE(t, last) << line;  // one coordinator writes them in order
    last = t;
    if (j["type"] == "result") {
      ++results;
      for (const auto& name : j.at("workers")) {  // every worker with results in the line
        double& w = last_per_worker[name.get<std::string>()];
        EXPECT_GE(t, w) << line;
        w = t;
      }
    }
  }
  EXPECT_GT(results, 0u);
}

TEST(JournalTime, AJournalWithoutTimesResumesBitIdentically) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(10, 12, 0.001).dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                         dir.path("ref"), "--quiet", "--checkpoint-s", "0"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();

  // The first half of the reference's journal without any "t".
  std::filesystem::create_directories(dir.path("old"));
  std::filesystem::copy_file(dir.path("ref/scenario.json"), dir.path("old/scenario.json"));
  std::vector<std::string> lines;
  std::istringstream in(read_file(dir.path("ref/journal.jsonl")));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_GT(lines.size(), 8u);
  const std::string run_id = nlohmann::json::parse(lines[0]).at("run_id").get<std::string>();
  std::string old;
  for (std::size_t i = 0; i < lines.size() / 2; ++i) {
    const std::string plain = without_time(lines[i], run_id);
    ASSERT_EQ(plain.find(R"("t":)"), std::string::npos) << plain;
    old += plain + "\n";
  }
  write_file(dir.path("old/journal.jsonl"), old);

  FarmProcess resumed({"run", "--resume", dir.path("old"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("damaged line \\(|checksum mismatch"), 0u) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("results read from the journal, 0 damaged lines skipped"), 1u)
      << resumed.all_output();
  const auto expected = read_json(dir.path("ref/result.json"));
  const auto actual = read_json(dir.path("old/result.json"));
  EXPECT_EQ(actual.at("best_genes"), expected.at("best_genes"));
  EXPECT_EQ(actual.at("best_fitness"), expected.at("best_fitness"));
  EXPECT_EQ(actual.at("evaluations"), expected.at("evaluations"));
  EXPECT_EQ(actual.at("simulated"), expected.at("simulated"));  // the whole run's
  EXPECT_LT(actual.at("this_session").at("simulated").get<long long>(),
            expected.at("simulated").get<long long>())
      << "the journaled half was replayed, not simulated again";
}

}  // namespace
}  // namespace gripfarm::test
