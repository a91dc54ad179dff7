// `gripfarm robustness RUN_DIR` end to end: real processes, results checked against the theory
// (zero deviations: every design is the nominal) and against simulate_gripper called here.

#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <future>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../farm/farm_harness.hpp"
#include "../progress/capture.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::test {
namespace {

const std::string kCylinder = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json";
/// The bundled cylinder with a coarser time step and a shorter pull: about 3 times quicker to
/// simulate, and the example design still lifts (fitness 0.086).
// The farm's part of `gripfarm robustness` is what these tests check, so the verdict is the one
// that a threshold among the corners' fitnesses can split (the thesis kind: fitness <=
// lift_threshold) and the deviations are the absolute column that corners_of applies. The
// strain limit is lifted and the start is 5 mm higher (same lowest position): the solid model's
// cylinder best sits on both limits, so a 1 um build error would cross them.
const std::vector<std::string> kQuick{"simulation.time_step_s=0.02", "pullout.travel_mm=10",
                                      "fitness.kind=thesis", "robustness.mode=absolute",
                                      "material.max_strain=1", "environment.pos_ground_mm=95",
                                      "environment.descent_mm=35"};

/// A run directory as a finished run leaves it, as far as robustness reads it: the scenario
/// snapshot and result.json with the best genes (here: the cylinder's example design).
void make_finished_run(const std::string& dir) {
  std::filesystem::create_directories(dir);
  const Scenario s = load_scenario(kCylinder, kQuick);
  write_file(dir + "/scenario.json", s.source_json().dump(2) + "\n");
  write_file(dir + "/result.json",
             nlohmann::json{{"best_genes", genes_to_json(*s.example_genes)}}.dump());
}

/// The 256 corners, written out here from MODEL.md §8 (not with the code under test): gene i at
/// nominal - deviation, or + deviation when bit i of the corner number is set, kept inside
/// the genes' physical ranges.
std::vector<Genes> corners_of(const Genes& nominal, const std::array<double, kGeneCount>& dev) {
  std::vector<Genes> out;
  const auto base = nominal.to_array();
  for (int k = 0; k < 256; ++k) {
    std::array<double, kGeneCount> g = base;
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      g[i] += ((k >> i) & 1) ? dev[i] : -dev[i];
      g[i] = std::clamp(g[i], kGeneRanges[i].min, kGeneRanges[i].max);
    }
    out.push_back(Genes::from_array(g));
  }
  return out;
}

/// `--set robustness.deviations.GENE=value` for every gene.
std::vector<std::string> every_deviation(const std::string& value) {
  std::vector<std::string> out;
  for (std::string_view gene : kGeneNames) {
    out.push_back("--set");
    out.push_back("robustness.deviations." + std::string(gene) + "=" + value);
  }
  return out;
}

class Robustness : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Scenario s = load_scenario(kCylinder, kQuick);
    nominal_fitness_ = simulate_gripper(s, *s.example_genes).fitness;
  }
  /// The cylinder's corners under the thesis deviations, simulated here (two threads), and a
  /// lift threshold among them. Only the tests that need it pay for it: ctest runs every test
  /// in a process of its own.
  static void simulate_corners() {
    const Scenario s = load_scenario(kCylinder, kQuick);
    const auto corners = corners_of(*s.example_genes, RobustnessSpec{}.deviations);
    corner_fitness_.resize(corners.size());
    corner_penalised_.resize(corners.size());
    auto half = [&](std::size_t from, std::size_t to) {
      for (std::size_t k = from; k < to; ++k) {
        const EvalResult r = simulate_gripper(s, corners[k]);
        corner_fitness_[k] = r.fitness;
        corner_penalised_[k] = r.penalised;
      }
    };
    auto other = std::async(std::launch::async, half, 0, 128);
    half(128, 256);
    other.get();
    // A lift threshold between two neighbouring fitnesses of the corners that are not
    // penalised (a penalised design never lifts), near their median, with a gap, so some
    // corners fail and some lift, none of them at the threshold.
    std::vector<double> sorted;
    for (std::size_t k = 0; k < corners.size(); ++k)
      if (!corner_penalised_[k]) sorted.push_back(corner_fitness_[k]);
    std::sort(sorted.begin(), sorted.end());
    ASSERT_GE(sorted.size(), 8u) << "too few corners simulate without a penalty";
    std::size_t best = sorted.size() / 4;
    for (std::size_t m = best + 1; m < 3 * sorted.size() / 4; ++m) {
      if (sorted[m] - sorted[m - 1] > sorted[best] - sorted[best - 1]) best = m;
    }
    threshold_ = (sorted[best - 1] + sorted[best]) / 2;
    expected_lifting_ = static_cast<int>(best);
  }
  /// The documented verdict of the thesis kind: not penalised and fitness <= lift_threshold.
  static bool corner_lifts(std::size_t k) {
    return !corner_penalised_[k] && corner_fitness_[k] <= threshold_;
  }
  static std::string threshold_text() {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", threshold_);
    return buf;
  }
  /// Checks a robustness.json of the thesis box at threshold_, --samples 0, design by design.
  static void expect_matches_direct_simulation(const nlohmann::json& r) {
    EXPECT_EQ(r["corners"], 256);
    EXPECT_EQ(r["samples"], 0);
    EXPECT_EQ(r["checked"], 256);
    EXPECT_EQ(r["lifting"], expected_lifting_);
    EXPECT_DOUBLE_EQ(r["share_meeting_verdict"].get<double>(), expected_lifting_ / 256.0);
    EXPECT_EQ(r["nominal"]["fitness"].get<double>(), nominal_fitness_);
    ASSERT_EQ(r["per_design"].size(), 257u);
    for (int k = 0; k < 256; ++k) {
      const nlohmann::json& d = r["per_design"][1 + k];
      EXPECT_EQ(d["kind"], "corner");
      EXPECT_EQ(d["index"], k);
      EXPECT_EQ(d["fitness"].get<double>(), corner_fitness_[k]) << "corner " << k;
      EXPECT_EQ(d["lift"].get<bool>(), corner_lifts(k)) << "corner " << k;
    }
    const double worst = *std::max_element(corner_fitness_.begin(), corner_fitness_.end());
    EXPECT_EQ(r["worst"]["fitness"].get<double>(), worst);
  }
  std::vector<std::string> args(const std::string& run, std::vector<std::string> extra = {}) const {
    std::vector<std::string> a{
        "robustness", run, "--workers", "2",
        "--samples",  "0", "--set",     "lift_threshold=" + threshold_text()};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  TempDir dir_;
  static inline double nominal_fitness_{0};
  static inline std::vector<double> corner_fitness_;
  static inline std::vector<bool> corner_penalised_;
  static inline double threshold_{0};
  static inline int expected_lifting_{0};
};

TEST_F(Robustness, NearTheThresholdTheCountMatchesDirectSimulation) {
  simulate_corners();
  ASSERT_GT(expected_lifting_, 0);
  ASSERT_LT(expected_lifting_, 256);
  make_finished_run(dir_.path("run"));
  const Captured c = run_gripfarm(args(dir_.path("run")), std::chrono::seconds(180));
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  expect_matches_direct_simulation(read_json(dir_.path("run/robustness.json")));
  // The summary names the count and the file; the run's own files are untouched.
  EXPECT_NE(c.out.find(std::to_string(expected_lifting_) + " of 256 designs lift"),
            std::string::npos)
      << c.out;
  EXPECT_NE(c.out.find(dir_.path("run/robustness.json")), std::string::npos) << c.out;
  EXPECT_FALSE(std::filesystem::exists(dir_.path("run/journal.jsonl")));
  EXPECT_TRUE(std::filesystem::exists(dir_.path("run/robustness/journal.jsonl")));
  // Asked again: the finished check is read back, not simulated again.
  const Captured again = run_gripfarm(args(dir_.path("run")), std::chrono::seconds(60));
  ASSERT_EQ(again.exit_code, std::optional<int>(0)) << again.err;
  EXPECT_EQ(again.err.find("listening on"), std::string::npos) << again.err;
  expect_matches_direct_simulation(read_json(dir_.path("run/robustness.json")));
}

TEST_F(Robustness, AKilledWorkerAndThenAKilledCheckDoNotChangeTheAnswer) {
  simulate_corners();
  make_finished_run(dir_.path("run"));
  {
    FarmProcess p(args(dir_.path("run"), {"--checkpoint-s", "0.000001"}));
    const auto joined = p.wait_for_line(":[0-9]+ joined", std::chrono::seconds(30));
    ASSERT_TRUE(joined) << p.all_output();
    std::smatch m;
    ASSERT_TRUE(std::regex_search(*joined, m, std::regex(":([0-9]+) joined")));
    const pid_t worker = static_cast<pid_t>(std::stol(m[1]));
    ASSERT_TRUE(p.wait_for_line("^gen 1/", std::chrono::seconds(60))) << p.all_output();
    ASSERT_EQ(::kill(worker, SIGKILL), 0);
    ASSERT_TRUE(
        p.wait_for_line("worker " + std::to_string(worker) + " ended \\(killed by signal 9\\)",
                        std::chrono::seconds(30)))
        << p.all_output();
    // Then the check itself, between two checkpoints: the journal keeps what was done.
    ASSERT_TRUE(p.wait_for_line("^gen [3-7]/", std::chrono::seconds(60))) << p.all_output();
    p.signal(SIGKILL);
    ASSERT_EQ(p.wait_exit(std::chrono::seconds(10)), std::optional<int>(128 + SIGKILL));
  }
  EXPECT_FALSE(std::filesystem::exists(dir_.path("run/robustness.json")));
  FarmProcess resumed(args(dir_.path("run")));
  ASSERT_EQ(resumed.wait_exit(std::chrono::seconds(180)), std::optional<int>(0))
      << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("resuming run"), 1u) << resumed.all_output();
  expect_matches_direct_simulation(read_json(dir_.path("run/robustness.json")));
}

TEST_F(Robustness, ZeroDeviationsMakeEveryDesignTheNominal) {
  // A real (short) run, so the best design is whatever it found.
  std::vector<std::string> run_args{"run",
                                    "--scenario",
                                    kCylinder,
                                    "--workers",
                                    "2",
                                    "--run-dir",
                                    dir_.path("run"),
                                    "--set",
                                    "ga.population_size=6",
                                    "--set",
                                    "ga.generations=2",
                                    "--quiet"};
  for (const std::string& o : kQuick) run_args.insert(run_args.end(), {"--set", o});
  const Captured run = run_gripfarm(run_args, std::chrono::seconds(120));
  ASSERT_EQ(run.exit_code, std::optional<int>(0)) << run.err;
  const nlohmann::json result = read_json(dir_.path("run/result.json"));
  std::vector<std::string> a{"robustness", dir_.path("run"), "--workers", "1", "--samples", "16"};
  for (const std::string& s : every_deviation("0")) a.push_back(s);
  const Captured c = run_gripfarm(a, std::chrono::seconds(120));
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  const nlohmann::json r = read_json(dir_.path("run/robustness.json"));
  const bool lifts = result["best_fitness"].get<double>() <= result["lift_threshold"].get<double>();
  EXPECT_EQ(r["share_meeting_verdict"].get<double>(), lifts ? 1.0 : 0.0);
  EXPECT_EQ(r["checked"], 256 + 16);
  EXPECT_EQ(r["nominal"]["genes"], result["best_genes"]);
  EXPECT_EQ(r["nominal"]["fitness"], result["best_fitness"]);
  for (const nlohmann::json& d : r["per_design"]) {
    EXPECT_EQ(d["genes"], result["best_genes"]);
    EXPECT_EQ(d["fitness"], result["best_fitness"]);
  }
  // One design, so one simulation (the farm's cache answers the other 272).
  EXPECT_EQ(read_json(dir_.path("run/robustness/result.json"))["simulated"], 1);
}

TEST_F(Robustness, ATinyDeviationKeepsADesignFarFromTheThresholdLifting) {
  // The example design holds with fitness 0.086 against lift_threshold 16: 1 um / 0.001 deg
  // cannot move it across.
  ASSERT_LT(nominal_fitness_, 1.0);
  make_finished_run(dir_.path("run"));
  std::vector<std::string> a{"robustness", dir_.path("run"), "--workers", "2", "--samples",
                             "4",          "--quiet"};
  for (const std::string& s : every_deviation("0.001")) a.push_back(s);
  const Captured c = run_gripfarm(a, std::chrono::seconds(180));
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  const nlohmann::json r = read_json(dir_.path("run/robustness.json"));
  EXPECT_EQ(r["share_meeting_verdict"].get<double>(), 1.0);
  EXPECT_EQ(r["lifting"], 260);
  EXPECT_EQ(r["clipped"], 0);
  EXPECT_LT(r["worst"]["fitness"].get<double>(), 1.0);
}

TEST_F(Robustness, BadInputIsRefusedWithExit2AndAReason) {
  auto refused = [](const std::vector<std::string>& a, const std::string& reason) {
    const Captured c = run_gripfarm(a, std::chrono::seconds(30));
    EXPECT_EQ(c.exit_code, std::optional<int>(2)) << c.err;
    EXPECT_NE(c.err.find(reason), std::string::npos) << "want: " << reason << "\ngot: " << c.err;
  };
  refused({"robustness", dir_.path("nowhere")}, "no such run directory");
  std::filesystem::create_directories(dir_.path("empty"));
  refused({"robustness", dir_.path("empty")}, "not a run directory");
  // Started but without a best design: a snapshot, no result, no history line.
  make_finished_run(dir_.path("unfinished"));
  std::filesystem::remove(dir_.path("unfinished/result.json"));
  refused({"robustness", dir_.path("unfinished")}, "no best design yet");
  make_finished_run(dir_.path("run"));
  refused({"robustness", dir_.path("run"), "--set", "robustness.deviations.l1=-0.5"},
          "robustness.deviations.l1 = -0.5");
  refused({"robustness", dir_.path("run"), "--set", "robustness.deviations.l1=101"},
          "robustness.deviations.l1 = 101");
  refused({"robustness", dir_.path("run"), "--set", "robustness.deviations.gamma=1"}, "gamma");
  refused({"robustness", dir_.path("run"), "--samples", "-1"}, "--samples");
  write_file(dir_.path("run/result.json"), R"({"best_genes": {"l1": 1}})");
  refused({"robustness", dir_.path("run")}, "result.json");
  // An analytic objective has no gripper to build.
  std::filesystem::create_directories(dir_.path("analytic"));
  write_file(dir_.path("analytic/scenario.json"), R"({"objective": "sphere"})");
  write_file(dir_.path("analytic/result.json"), R"({"best_genes": {"x0": 1}})");
  refused({"robustness", dir_.path("analytic")}, "needs objective gripper");
  EXPECT_FALSE(std::filesystem::exists(dir_.path("run/robustness")));
}

TEST_F(Robustness, AnUnfinishedRunIsCheckedAtItsBestSoFarAndOtherSettingsNeedFresh) {
  make_finished_run(dir_.path("run"));
  const Scenario s = load_scenario(kCylinder, kQuick);
  std::filesystem::remove(dir_.path("run/result.json"));
  write_file(
      dir_.path("run/history.jsonl"),
      nlohmann::json{{"generation", 3}, {"best_genes", genes_to_json(*s.example_genes)}}.dump() +
          "\n");
  std::vector<std::string> zero{"robustness", dir_.path("run"), "--workers", "1", "--samples", "0"};
  for (const std::string& s : every_deviation("0")) zero.push_back(s);
  const Captured c = run_gripfarm(zero, std::chrono::seconds(120));
  ASSERT_EQ(c.exit_code, std::optional<int>(0)) << c.err;
  const nlohmann::json r = read_json(dir_.path("run/robustness.json"));
  EXPECT_EQ(r["nominal"]["fitness"].get<double>(), nominal_fitness_);
  EXPECT_NE(r["design_from"].get<std::string>().find("not finished"), std::string::npos);
  // Other settings on the same robustness dir: refused, unless --fresh.
  auto more = zero;
  more[5] = "3";
  const Captured stale = run_gripfarm(more, std::chrono::seconds(30));
  EXPECT_EQ(stale.exit_code, std::optional<int>(2)) << stale.err;
  EXPECT_NE(stale.err.find("--fresh"), std::string::npos) << stale.err;
  more.push_back("--fresh");
  const Captured fresh = run_gripfarm(more, std::chrono::seconds(120));
  ASSERT_EQ(fresh.exit_code, std::optional<int>(0)) << fresh.err;
  EXPECT_EQ(read_json(dir_.path("run/robustness.json"))["samples"], 3);
}

}  // namespace
}  // namespace gripfarm::test
