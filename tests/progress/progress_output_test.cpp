// Progress output of real `gripfarm run` processes: a live line redrawn in place on a
// pseudo-terminal, one line per generation through a pipe, JSON objects with --json-progress,
// and --quiet.

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "capture.hpp"

namespace gripfarm::test {
namespace {

using namespace std::chrono_literals;

constexpr int kGenerations = 6;

class ProgressOutput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gripfarm-progress-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    // Rastrigin never reaches fitness 0 within this budget, so every generation runs.
    std::ofstream(dir_ / "s.json") << R"({"name": "progress", "objective": "rastrigin",
      "dimension": 4, "ga": {"population_size": 20, "generations": )"
                                   << kGenerations << R"(, "fitness_limit": -1}})";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::vector<std::string> run_args(const std::string& run) const {
    return {"run", "--scenario", (dir_ / "s.json").string(), "--workers",
            "2",   "--run-dir",  (dir_ / run).string()};
  }
  std::size_t history_lines(const std::string& run) const {
    std::ifstream in(dir_ / run / "history.jsonl");
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) n += line.empty() ? 0 : 1;
    return n;
  }
  std::filesystem::path dir_;
};

const char* const kFields[] = {" best ",     " (so far ", " mean ",    " evals ", "/s) workers ",
                               " timeouts ", " crashed ", " elapsed ", " eta "};

TEST_F(ProgressOutput, OnATerminalOneLineIsRedrawnInPlace) {
  Captured c;
  try {
    c = run_gripfarm(run_args("tty"), 120s, /*terminal=*/true);
  } catch (const NoPseudoTerminal& e) {
    GTEST_SKIP() << e.what();
  }
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  std::string text = std::regex_replace(c.err, std::regex("\r\n"), "\n");  // the tty's ONLCR
  // Every generation end redraws the line: carriage return, the line, clear to end of line.
  const std::regex redraw("\rgen (\\d+)/" + std::to_string(kGenerations) + " [^\r\n]*\x1b\\[K");
  std::set<int> redrawn;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), redraw);
       it != std::sregex_iterator(); ++it)
    redrawn.insert(std::stoi((*it)[1]));
  for (int g = 0; g < kGenerations; ++g)
    EXPECT_TRUE(redrawn.contains(g)) << "generation " << g << "\n" << text;
  // Exactly one newline ends a progress line (the final one); every log line printed while the
  // live line was shown cleared it first, so no line holds progress text followed by more text.
  std::size_t ended_on_progress = 0;
  std::string last_progress;
  for (const std::string& line : split_lines(text)) {
    const std::string tail =
        line.substr(line.rfind('\r') == std::string::npos ? 0 : line.rfind('\r') + 1);
    if (tail.rfind("gen ", 0) == 0) {
      ++ended_on_progress;
      last_progress = tail;
    }
    for (std::size_t at = line.find("gen "); at != std::string::npos;
         at = line.find("gen ", at + 1)) {
      const std::size_t clear = line.find("\x1b[K", at);
      const std::size_t next = line.find('\r', at);
      if (clear != std::string::npos && (next == std::string::npos || clear < next)) {
        EXPECT_TRUE(next == std::string::npos || next == clear + 3)
            << "text after a live line without a carriage return: " << line;
      }
    }
  }
  EXPECT_EQ(ended_on_progress, 1u) << text;
  EXPECT_EQ(last_progress.rfind("gen " + std::to_string(kGenerations - 1) + "/", 0), 0u)
      << last_progress;
  for (const char* field : kFields)
    EXPECT_NE(last_progress.find(field), std::string::npos) << field;
  EXPECT_TRUE(text.ends_with("\n")) << "no final newline";
  EXPECT_NE(text.find("gripfarm coordinator: done: generations"), std::string::npos) << text;
}

TEST_F(ProgressOutput, WithoutATerminalOneLinePerGeneration) {
  const Captured c = run_gripfarm(run_args("pipe"), 120s);
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  EXPECT_EQ(c.err.find('\r'), std::string::npos) << "no redraws through a pipe";
  EXPECT_EQ(c.err.find("\x1b"), std::string::npos) << "no terminal escapes through a pipe";
  std::vector<std::string> progress;
  for (const std::string& line : split_lines(c.err)) {
    if (line.rfind("gen ", 0) == 0) progress.push_back(line);
  }
  ASSERT_EQ(progress.size(), static_cast<std::size_t>(kGenerations)) << c.err;
  EXPECT_EQ(progress.size(), history_lines("pipe"));
  for (int g = 0; g < kGenerations; ++g) {
    EXPECT_EQ(progress[g].rfind(
                  "gen " + std::to_string(g) + "/" + std::to_string(kGenerations) + " best ", 0),
              0u)
        << progress[g];
    for (const char* field : kFields)
      EXPECT_NE(progress[g].find(field), std::string::npos) << field;
  }
  EXPECT_NE(progress.back().find(" eta 0.0s"), std::string::npos) << "the budget is reached";
  EXPECT_EQ(c.out, "");
}

TEST_F(ProgressOutput, JsonProgressIsOneObjectPerGenerationOnStdout) {
  auto args = run_args("json");
  args.push_back("--json-progress");
  const Captured c = run_gripfarm(args, 120s);
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  const auto lines = split_lines(c.out);
  ASSERT_GE(lines.size(), 2u) << c.out;
  std::vector<nlohmann::json> generations;
  for (const std::string& line : lines) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << "not JSON: " << line;
    if (j["event"] == "generation") generations.push_back(j);
  }
  EXPECT_EQ(nlohmann::json::parse(lines.back())["event"], "done");
  EXPECT_EQ(nlohmann::json::parse(lines.back())["result"],
            (dir_ / "json" / "result.json").string());
  ASSERT_EQ(generations.size(), history_lines("json"));
  ASSERT_EQ(generations.size(), static_cast<std::size_t>(kGenerations));
  std::ifstream history(dir_ / "json" / "history.jsonl");
  for (std::size_t i = 0; i < generations.size(); ++i) {
    const nlohmann::json& g = generations[i];
    std::string row;
    std::getline(history, row);
    const nlohmann::json h = nlohmann::json::parse(row);
    EXPECT_EQ(g["generation"], i);
    EXPECT_EQ(g["generation"], h["generation"]);
    EXPECT_EQ(g["evaluations"], h["evaluations"]);
    EXPECT_EQ(g["best"], h["best"]);
    EXPECT_EQ(g["best_so_far"], h["best_so_far"]);
    EXPECT_EQ(g["generations"], kGenerations);
    for (const char* key : {"mean", "evals_per_s", "workers", "timeouts", "crashes", "elapsed_s",
                            "eta_s", "simulated"})
      EXPECT_TRUE(g.contains(key)) << key;
    if (i > 0) {
      const nlohmann::json& p = generations[i - 1];
      EXPECT_GT(g["evaluations"].get<long long>(), p["evaluations"].get<long long>());
      EXPECT_GE(g["simulated"].get<long long>(), p["simulated"].get<long long>());
      EXPECT_GE(g["elapsed_s"].get<double>(), p["elapsed_s"].get<double>());
      EXPECT_LE(g["best_so_far"].get<double>(), p["best_so_far"].get<double>());
    }
  }
  EXPECT_EQ(c.err.find("gen "), std::string::npos) << "no human progress besides the JSON";
}

TEST_F(ProgressOutput, QuietLeavesOnlyTheResultPath) {
  auto args = run_args("quiet");
  args.push_back("--quiet");
  const Captured c = run_gripfarm(args, 120s);
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  EXPECT_EQ(c.out, (dir_ / "quiet" / "result.json").string() + "\n");
  EXPECT_EQ(c.err.find("gen "), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("joined"), std::string::npos) << "the farm's events stay: " << c.err;
  EXPECT_EQ(c.err.find("done:"), std::string::npos) << c.err;
  EXPECT_TRUE(std::filesystem::exists(dir_ / "quiet" / "result.json"));
}

}  // namespace
}  // namespace gripfarm::test
