// The progress output's pure parts (coordinator/progress.*): budget, rate, ETA, the human line,
// the JSON object, and the console sink writing into pipes instead of a terminal.

#include <fcntl.h>
#include <unistd.h>

#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "coordinator/progress.hpp"

namespace gripfarm {
namespace {

ProgressState generational_state() {
  ProgressState s;
  s.generations_done = 4;
  s.budget = ProgressBudget{10, 0};
  s.best = 1.5;
  s.best_so_far = 1.25;
  s.mean = 2;
  s.figures.told = 40;
  s.figures.simulated = 38;
  s.figures.timeouts = 1;
  s.figures.crashes = 0;
  s.workers = 2;
  s.elapsed_s = 4;
  return s;
}

TEST(ProgressBudget, GenerationalAlgorithmsCountGenerations) {
  GaOptions o;
  o.algorithm = "ga";
  o.generations = 12;
  o.population_size = 10;
  EXPECT_EQ(progress_budget(o).generations, 12);
  EXPECT_EQ(progress_budget(o).evaluations, 0);
  o.algorithm = "ivakpour";
  EXPECT_EQ(progress_budget(o).generations, 12);
}

TEST(ProgressBudget, CmaesCountsEvaluationsOnly) {
  GaOptions o;
  o.algorithm = "cmaes";
  o.generations = 12;
  o.population_size = 10;
  EXPECT_EQ(progress_budget(o).generations, 0);
  EXPECT_EQ(progress_budget(o).evaluations, 120);
  o.max_evaluations = 3000;
  EXPECT_EQ(progress_budget(o).evaluations, 3000);
}

TEST(ProgressBudget, BatchedAlgorithmsCountPopulationSizeBatches) {
  GaOptions o;
  o.algorithm = "steady_state";
  o.population_size = 10;
  o.max_evaluations = 45;  // 4 full batches and a last one of 5
  EXPECT_EQ(progress_budget(o).generations, 5);
  EXPECT_EQ(progress_budget(o).evaluations, 45);
  o.max_evaluations = 40;
  EXPECT_EQ(progress_budget(o).generations, 4);
}

TEST(ProgressEta, FromTheGenerationRateOfThisSession) {
  ProgressState s = generational_state();
  // 4 generations in 4 s, 6 left: 6 s.
  ASSERT_TRUE(eta_seconds(s));
  EXPECT_DOUBLE_EQ(*eta_seconds(s), 6.0);
  // Resumed with 3 generations restored: 1 generation in 4 s, 6 left: 24 s.
  s.generations_at_start = 3;
  EXPECT_DOUBLE_EQ(*eta_seconds(s), 24.0);
  // Nothing done in this session yet: unknown.
  s.generations_at_start = 4;
  EXPECT_FALSE(eta_seconds(s));
}

TEST(ProgressEta, FromTheEvaluationRateWithoutAGenerationBudget) {
  ProgressState s;
  s.budget = ProgressBudget{0, 1000};
  s.figures.told = 250;
  s.elapsed_s = 5;
  EXPECT_DOUBLE_EQ(evaluation_rate(s), 50.0);
  EXPECT_DOUBLE_EQ(*eta_seconds(s), 15.0);  // 750 left at 50/s
  s.evaluations_at_start = 200;             // a resume replayed 200 of them
  EXPECT_DOUBLE_EQ(evaluation_rate(s), 10.0);
  EXPECT_DOUBLE_EQ(*eta_seconds(s), 75.0);
  s.figures.told = 999;
  EXPECT_GT(*eta_seconds(s), 0.0);
  s.figures.told = 1000;
  EXPECT_DOUBLE_EQ(*eta_seconds(s), 0.0);
}

TEST(ProgressEta, UnknownWithoutBudgetOrTime) {
  ProgressState s = generational_state();
  s.budget = ProgressBudget{};
  EXPECT_FALSE(eta_seconds(s));
  s = generational_state();
  s.elapsed_s = 0;
  EXPECT_FALSE(eta_seconds(s));
  EXPECT_DOUBLE_EQ(evaluation_rate(s), 0.0);
}

TEST(ProgressFormat, DurationsSwitchUnitsAtAMinuteAndAnHour) {
  EXPECT_EQ(format_duration(4.24), "4.2s");
  EXPECT_EQ(format_duration(59.94), "59.9s");
  EXPECT_EQ(format_duration(60.0), "1m00s");
  EXPECT_EQ(format_duration(187.0), "3m07s");
  EXPECT_EQ(format_duration(3599.0), "59m59s");
  EXPECT_EQ(format_duration(3600.0), "1h00m");
  EXPECT_EQ(format_duration(7500.0), "2h05m");
  EXPECT_EQ(format_duration(std::nullopt), "-");
}

TEST(ProgressFormat, LineHasEveryField) {
  const std::string line = progress_line(generational_state());
  EXPECT_EQ(line,
            "gen 3/10 best 1.5 (so far 1.25) mean 2 evals 40 (10/s) workers 2 timeouts 1 "
            "crashed 0 elapsed 4.0s eta 6.0s");
}

TEST(ProgressFormat, LineShowsTheEvaluationBudgetWhenThereIsNoGenerationBudget) {
  ProgressState s = generational_state();
  s.budget = ProgressBudget{0, 100};
  const std::string line = progress_line(s);
  EXPECT_EQ(line.rfind("gen 3/? best", 0), 0u) << line;
  EXPECT_NE(line.find("evals 40/100 (10/s)"), std::string::npos) << line;
  EXPECT_NE(line.find("eta 6.0s"), std::string::npos) << line;  // 60 left at 10/s
}

TEST(ProgressFormat, LineBeforeTheFirstGenerationHasNoNumbers) {
  ProgressState s;
  s.budget = ProgressBudget{5, 0};
  const std::string line = progress_line(s);
  EXPECT_EQ(line.rfind("gen -/5 best - (so far -) mean - evals 0", 0), 0u) << line;
}

TEST(ProgressFormat, JsonHasTheSameFieldsUnderDocumentedNames) {
  const nlohmann::json j = progress_json(generational_state());
  EXPECT_EQ(j["event"], "generation");
  EXPECT_EQ(j["generation"], 3);
  EXPECT_EQ(j["generations"], 10);
  EXPECT_TRUE(j["max_evaluations"].is_null());
  EXPECT_EQ(j["best"], 1.5);
  EXPECT_EQ(j["best_so_far"], 1.25);
  EXPECT_EQ(j["mean"], 2.0);
  EXPECT_EQ(j["evaluations"], 40);
  EXPECT_EQ(j["simulated"], 38);
  EXPECT_EQ(j["evals_per_s"], 10.0);
  EXPECT_EQ(j["workers"], 2);
  EXPECT_EQ(j["timeouts"], 1);
  EXPECT_EQ(j["crashes"], 0);
  EXPECT_EQ(j["elapsed_s"], 4.0);
  EXPECT_EQ(j["eta_s"], 6.0);
  ProgressState unknown = generational_state();
  unknown.budget = ProgressBudget{};
  EXPECT_TRUE(progress_json(unknown)["eta_s"].is_null());
  EXPECT_TRUE(progress_json(unknown)["generations"].is_null());
}

/// A console writing into two pipes, read back after each step.
class PipeConsole : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::pipe2(err_, O_NONBLOCK), 0);
    ASSERT_EQ(::pipe2(out_, O_NONBLOCK), 0);
  }
  void TearDown() override {
    for (int fd : {err_[0], err_[1], out_[0], out_[1]}) ::close(fd);
  }
  static std::string drain(int fd) {
    std::string text;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fd, buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
    return text;
  }
  std::string err() { return drain(err_[0]); }
  std::string out() { return drain(out_[0]); }
  int err_[2]{-1, -1}, out_[2]{-1, -1};
};

TEST_F(PipeConsole, LinesModeWritesOneLinePerGeneration) {
  ConsoleSink sink(ProgressMode::kLines, err_[1], out_[1]);
  sink.generation(generational_state());
  sink.generation(generational_state());
  sink.finish();
  EXPECT_EQ(err(), progress_line(generational_state()) + "\n" +
                       progress_line(generational_state()) + "\n");
  EXPECT_EQ(out(), "");
  EXPECT_FALSE(sink.tick_due());  // only a live line is redrawn between generations
}

TEST_F(PipeConsole, LiveModeRedrawsInPlaceAndClearsItForLogLines) {
  ConsoleSink sink(ProgressMode::kLive, err_[1], out_[1]);
  const std::string line = progress_line(generational_state());
  sink.log("before");
  EXPECT_EQ(err(), "before\n");  // no live line yet: nothing to clear
  sink.generation(generational_state());
  EXPECT_EQ(err(), "\r" + line + "\033[K");
  sink.log("a worker joined");
  EXPECT_EQ(err(), "\r\033[Ka worker joined\n" + line + "\033[K");
  sink.finish();
  EXPECT_EQ(err(), "\n");
  sink.finish();  // once
  sink.log("after");
  EXPECT_EQ(err(), "after\n");
}

TEST_F(PipeConsole, LiveTicksAreRateLimited) {
  ConsoleSink sink(ProgressMode::kLive, err_[1], out_[1]);
  EXPECT_TRUE(sink.tick_due());
  const auto before = std::chrono::steady_clock::now();
  sink.tick(generational_state());
  const bool due = sink.tick_due();
  if (std::chrono::steady_clock::now() - before < std::chrono::milliseconds(200)) {
    EXPECT_FALSE(due) << "redrawn again within 250 ms";
  }
  EXPECT_EQ(err(), "\r" + progress_line(generational_state()) + "\033[K");
}

TEST_F(PipeConsole, JsonModeWritesObjectsToTheOutputDescriptor) {
  ConsoleSink sink(ProgressMode::kJson, err_[1], out_[1]);
  sink.generation(generational_state());
  sink.log("a warning");
  EXPECT_EQ(out(), progress_json(generational_state()).dump() + "\n");
  EXPECT_EQ(err(), "a warning\n");
}

TEST_F(PipeConsole, QuietDropsRoutineLinesButNotWarnings) {
  ConsoleSink sink(ProgressMode::kNone, err_[1], out_[1]);
  sink.set_quiet(true);
  sink.info("joined");
  sink.generation(generational_state());
  sink.log("job 3 passed its deadline");
  sink.output("runs/x/result.json");
  EXPECT_EQ(err(), "job 3 passed its deadline\n");
  EXPECT_EQ(out(), "runs/x/result.json\n");
  sink.set_quiet(false);
  sink.info("joined");
  EXPECT_EQ(err(), "joined\n");
}

}  // namespace
}  // namespace gripfarm
