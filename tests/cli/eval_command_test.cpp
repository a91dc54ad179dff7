// `gripfarm eval` as a user runs it: a real process, its stdout, stderr and exit status.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/scenario.hpp"

namespace {

struct Outcome {
  int exit_code{-1};
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

Outcome run(const std::string& args) {
  // Tests run in parallel processes: one stderr file per process and call.
  static int calls = 0;
  const std::string err_path = ::testing::TempDir() + "/gripfarm_eval_stderr_" +
                               std::to_string(getpid()) + "_" + std::to_string(++calls) + ".txt";
  const std::string command = std::string(GRIPFARM_BINARY) + " " + args + " 2>" + err_path;
  Outcome o;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return o;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) o.out += buf.data();
  const int status = pclose(pipe);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  {
    std::ifstream err(err_path);
    o.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  }
  std::remove(err_path.c_str());
  return o;
}

std::string scenario(const std::string& name) {
  // Appended piece by piece: GCC 12 warns (wrongly) about the same expression written with +.
  std::string path = GRIPFARM_SOURCE_DIR;
  path.append("/scenarios/").append(name).append(".json");
  return path;
}

TEST(EvalCommand, PrintsOneJsonObjectWithEveryDocumentedField) {
  const Outcome o = run("eval --scenario " + scenario("box"));
  ASSERT_EQ(o.exit_code, 0) << o.out;
  const auto j = nlohmann::json::parse(o.out);
  for (const char* key :
       {"status", "reason", "fitness", "f_weight_n", "f_support_n", "thesis_fitness", "f_hold_n",
        "safety_factor", "holds_2d", "lift", "pullout", "contacts", "tips_mm", "beam_ends_mm",
        "drive_force_n", "steps", "sim_time_s", "wall_time_s", "phase_wall_s"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["reason"].is_null());
  ASSERT_FALSE(j["contacts"].empty());
  EXPECT_TRUE(j["contacts"][0].contains("normal_force_n"));
}

TEST(EvalCommand, APenaltyIsACompletedEvaluationAndExitsZero) {
  const Outcome o = run("eval --scenario " + scenario("cylinder") + " --genes 2,3,10,3,6,3,0,0");
  ASSERT_EQ(o.exit_code, 0) << o.out;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["status"], "penalty");
  // The tips cross at rest: tip end x = 5·2/2 + 0 − 3·6 = −13 mm, so the gap between the tips'
  // inner edges is 2·(−13 − 1.5) = −29 mm, 30 mm short of build.min_gap_mm (1): the graded
  // penalty 370 + 30 / (30 + R), R = 23.6 (the cylinder's half-width).
  EXPECT_EQ(j["reason"], "tip_gap");
  EXPECT_NEAR(j["fitness"].get<double>(), 370 + 30 / (30 + 23.6), 1e-9);
  EXPECT_TRUE(o.err.empty()) << o.err;  // these genes lie inside the bounds
}

TEST(EvalCommand, GenesOutsideTheBoundsAreRefusedNamingGeneValueAndBounds) {
  // Cylinder R = 23.6, 5 top elements: l1 in [0.2R/5, 2R/5] = [0.944, 9.44] (docs/scenario.md).
  const Outcome o = run("eval --scenario " + scenario("cylinder") + " --genes 9.5,3,9,3,5,3,5,35");
  EXPECT_EQ(o.exit_code, 2) << o.err;
  EXPECT_NE(o.err.find("--genes: l1 = 9.5 lies outside the scenario bounds [0.944, 9.44]"),
            std::string::npos)
      << o.err;
  EXPECT_TRUE(o.out.empty());
  // Just inside the upper bound it is evaluated.
  const Outcome inside =
      run("eval --scenario " + scenario("cylinder") + " --genes 9.4,3,9,3,5,3,5,35");
  EXPECT_EQ(inside.exit_code, 0) << inside.err;
  EXPECT_NO_THROW(nlohmann::json::parse(inside.out));
}

/// The cylinder's example design as --genes text, at full precision.
std::string example_csv() {
  const auto a = gripfarm::load_scenario(scenario("cylinder")).example_genes->to_array();
  std::string csv;
  for (double v : a) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    if (!csv.empty()) csv += ',';
    csv += buf;
  }
  return csv;
}

TEST(EvalCommand, AStartHeightGeneIsTheNinthValueAndDefaultsToTheEnvironment) {
  const std::string extra =
      " --set 'extra_genes=[{\"key\":\"environment.pos_ground_mm\",\"lower\":70,\"upper\":110}]'";
  const std::string base = "eval --scenario " + scenario("cylinder");
  const auto f_hold = [](const Outcome& o) {
    return nlohmann::json::parse(o.out).at("f_hold_n").get<double>();
  };
  const Outcome chosen = run(base + extra + " --genes " + example_csv() + ",96");
  ASSERT_EQ(chosen.exit_code, 0) << chosen.err;
  const Outcome fixed =
      run(base + " --set environment.pos_ground_mm=96 --genes " + example_csv());
  ASSERT_EQ(fixed.exit_code, 0) << fixed.err;
  EXPECT_EQ(f_hold(chosen), f_hold(fixed));
  // Eight values: the environment's own start height (90 mm).
  const Outcome nominal = run(base + extra + " --genes " + example_csv());
  ASSERT_EQ(nominal.exit_code, 0) << nominal.err;
  const Outcome plain = run(base + " --genes " + example_csv());
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(f_hold(nominal), f_hold(plain));
  EXPECT_NE(f_hold(nominal), f_hold(chosen));
  // Outside the extra gene's bounds, on either side, or one value too many: refused.
  Outcome o = run(base + extra + " --genes " + example_csv() + ",110.5");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.err.find("--genes: pos_ground_mm = 110.5 lies outside the scenario bounds [70, 110]"),
            std::string::npos)
      << o.err;
  o = run(base + extra + " --genes " + example_csv() + ",69.5");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.err.find("pos_ground_mm = 69.5 lies outside"), std::string::npos) << o.err;
  EXPECT_EQ(run(base + extra + " --genes " + example_csv() + ",110").exit_code, 0);
  o = run(base + extra + " --genes " + example_csv() + ",96,1");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.err.find("or 9 with the scenario's extra genes, got 10"), std::string::npos) << o.err;
  o = run(base + extra + " --genes " + example_csv() + ",high");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.err.find("genes: pos_ground_mm = 'high' is not a finite number"), std::string::npos)
      << o.err;
}

TEST(EvalCommand, AnExampleGeneOutsideTheBoundsIsNamedAsTheScenarioKey) {
  const Outcome zero = run("eval --scenario " + scenario("cylinder") + " --set example_genes.l3=0");
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_NE(zero.err.find("example_genes.l3 = 0: must be in [0.1, 500] mm"), std::string::npos)
      << zero.err;
  const Outcome outside =
      run("eval --scenario " + scenario("cylinder") + " --set example_genes.l3=7");
  EXPECT_EQ(outside.exit_code, 2);
  EXPECT_NE(outside.err.find("example_genes: l3 = 7 lies outside the scenario bounds [3, 6]"),
            std::string::npos)
      << outside.err;
}

TEST(EvalCommand, TheReportedAbortingValuesAreRefusedWithExitTwo) {
  const std::string cyl = "eval --scenario " + scenario("cylinder");
  const std::vector<std::pair<std::string, std::string>> cases{
      {cyl + " --genes 9,3,1e29,3,5,3,5,35", "genes.l2 = 1e+29: must be in [0.1, 500] mm"},
      {cyl + " --genes 9,3,9,3,1e-300,3,5,35", "genes.l3 = 1e-300: must be in [0.1, 500] mm"},
      {cyl + " --set material.density_kg_m3=1e308", "material.density_kg_m3 = 1e+308"},
      {cyl + " --set material.density_kg_m3=1e-300", "must be in [10, 100000] kg/m^3"},
      {cyl + " --set material.thickness_mm=1e-300", "material.thickness_mm = 1e-300"},
      {cyl + " --set simulation.time_step_s=1e-300", "must be in [1e-06, 0.1] s"},
  };
  for (const auto& [args, message] : cases) {
    const Outcome o = run(args);
    EXPECT_EQ(o.exit_code, 2) << args << "\n" << o.err;
    EXPECT_NE(o.err.find(message), std::string::npos) << args << "\n" << o.err;
    EXPECT_TRUE(o.out.empty()) << args;
  }
}

/// " --genes ..." with the scenario's example design, or the middle of its bounds when an
/// override moves the bounds away from it ("" when the scenario does not load: the eval says why).
std::string design_inside_bounds(const std::string& file, const std::string& key,
                                 const std::string& value, const std::string& extra) {
  std::vector<std::string> overrides{key + "=" + value};
  std::istringstream more(extra);
  for (std::string word; more >> word;)
    if (word != "--set") overrides.push_back(word);
  try {
    const gripfarm::Scenario s = gripfarm::load_scenario(scenario(file), overrides);
    auto genes = s.example_genes->to_array();
    bool inside = true;
    for (std::size_t i = 0; i < genes.size(); ++i)
      inside = inside && genes[i] >= s.bounds.lower[i] && genes[i] <= s.bounds.upper[i];
    std::ostringstream csv;
    csv.precision(17);
    for (std::size_t i = 0; i < genes.size(); ++i) {
      const double g = inside ? genes[i] : (s.bounds.lower[i] + s.bounds.upper[i]) / 2;
      csv << (i == 0 ? " --genes " : ",") << g;
    }
    return csv.str();
  } catch (const std::exception&) {
    return "";
  }
}

TEST(EvalCommand, EveryScenarioKeyAtEitherEndOfItsRangeEvaluatesWithoutCrashing) {
  // Each end alone, on the object that reads the key, with the bundled example design; a slow
  // end (a 1 us step, a one-hour hold) runs into the timeout, which is a result too.
  std::vector<std::string> crashed;
  int timed_out = 0, evaluated = 0;
  for (const gripfarm::KeyRange& k : gripfarm::scenario_key_ranges()) {
    const std::string key(k.key);
    if (key.starts_with("synthetic.") || key.starts_with("fault.") || key == "timeout_s" ||
        key.starts_with("robustness.") ||  // read by `gripfarm robustness` only
        key == "object.points_mm")
      continue;
    std::string file = "cylinder";
    if (key == "object.height_mm" || key == "object.half_angle_deg") file = "prism30";
    if (key == "object.width_mm" || key == "object.edge_radius_mm") file = "box";
    for (const double end : {k.range.min, k.range.max}) {
      std::ostringstream value;
      value.precision(17);
      value << end;
      std::string extra;
      if (key == "environment.pos_ground_mm" && end < 31)
        extra = " --set environment.descent_mm=0.1";
      if (key == "environment.descent_mm" && end > 89)
        extra = " --set environment.pos_ground_mm=2000";
      if (key == "object.edge_radius_mm" && end > 14)
        extra = " --set object.width_mm=500 --set object.height_mm=500";
      if (key == "object.width_mm" && end < 6) extra = " --set object.edge_radius_mm=0";
      const Outcome o =
          run("eval --scenario " + scenario(file) + " --timeout 2 --set " + key + "=" +
              value.str() + extra + design_inside_bounds(file, key, value.str(), extra));
      if (o.exit_code == 3) ++timed_out;
      if (o.exit_code == 0) ++evaluated;
      if (o.exit_code != 0 && o.exit_code != 3) {
        crashed.push_back(key + "=" + value.str() + " exit " + std::to_string(o.exit_code) + ": " +
                          o.err);
      }
    }
  }
  EXPECT_TRUE(crashed.empty()) << ::testing::PrintToString(crashed);
  EXPECT_GT(evaluated, 50);
  RecordProperty("timed_out", timed_out);
}

TEST(EvalCommand, BadInputExitsNonZeroNamingTheProblem) {
  const std::string cyl = scenario("cylinder");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"eval --scenario " + cyl + " --genes 1,2,3", "expected 8 comma-separated numbers"},
      {"eval --scenario " + cyl + " --genes 9,3,9,3,5,3,5,nan",
       "beta = 'nan' is not a finite number"},
      {"eval --scenario " + cyl + " --genes 9,3,-9,3,5,3,5,35", "genes.l2"},
      {"eval --scenario " + cyl + " --set object.mass_g=-2",
       "object.mass_g = -2: must be in [0.01, 10000] g"},
      {"eval --scenario " + cyl + " --set object.colour=1", "object.colour: unknown key"},
      {"eval --scenario /nonexistent.json", "cannot open the scenario file"},
  };
  for (const auto& [args, message] : cases) {
    const Outcome o = run(args);
    EXPECT_NE(o.exit_code, 0) << args;
    EXPECT_NE(o.err.find(message), std::string::npos) << args << "\n" << o.err;
    EXPECT_TRUE(o.out.empty()) << args;
  }
}

TEST(EvalCommand, TraceWritesTheElementPosesOverTime) {
  const std::string path =
      ::testing::TempDir() + "/gripfarm_trace_" + std::to_string(getpid()) + ".jsonl";
  const Outcome o =
      run("eval --scenario " + scenario("cylinder") + " --trace " + path + " --trace-every 20");
  ASSERT_EQ(o.exit_code, 0) << o.out;
  std::ifstream in(path);
  std::string line;
  int frames = 0;
  double last_time = -1;
  std::vector<std::string> phases;
  double pull_start_dy = 0, pull_end_dy = 0;
  while (std::getline(in, line)) {
    const auto frame = nlohmann::json::parse(line);
    EXPECT_GT(frame["time_s"].get<double>(), last_time);
    last_time = frame["time_s"];
    // The middle element plus one half of 10 elements (symmetric object).
    EXPECT_EQ(frame["elements"].size(), 11u);
    const std::string phase = frame["phase"];
    if (phases.empty() || phases.back() != phase) {
      phases.push_back(phase);
      if (phase == "pull") pull_start_dy = frame["object"]["dy_mm"];
    }
    if (phase == "pull") pull_end_dy = frame["object"]["dy_mm"];
    ++frames;
  }
  EXPECT_GT(frames, 10);
  // Descent, hold, then the pull-out; the object moves down during the pull.
  EXPECT_EQ(phases, (std::vector<std::string>{"descent", "hold", "lift", "pull"}));
  EXPECT_LT(pull_end_dy, pull_start_dy - 1.0);
}

TEST(EvalCommand, EveryGeneAtEitherEndOfItsPhysicalRangeEvaluatesWithoutCrashing) {
  // The bundled cylinder design with one gene moved to an end, bounds widened to the ranges.
  const std::string bounds =
      " --set bounds.lower=[0.1,0.1,0.1,0.1,0.1,0.1,-90,-180]"
      " --set bounds.upper=[500,100,500,100,500,100,90,180]";
  const gripfarm::Scenario s = gripfarm::load_scenario(scenario("cylinder"));
  for (std::size_t i = 0; i < gripfarm::kGeneCount; ++i) {
    for (const double end : {gripfarm::kGeneRanges[i].min, gripfarm::kGeneRanges[i].max}) {
      auto genes = s.example_genes->to_array();
      genes[i] = end;
      std::ostringstream csv;
      for (std::size_t k = 0; k < genes.size(); ++k) csv << (k == 0 ? "" : ",") << genes[k];
      const Outcome o = run("eval --scenario " + scenario("cylinder") + " --timeout 5" + bounds +
                            " --genes " + csv.str());
      EXPECT_TRUE(o.exit_code == 0 || o.exit_code == 3) << csv.str() << "\n" << o.err;
      EXPECT_NO_THROW(nlohmann::json::parse(o.out)) << csv.str();
    }
  }
}

TEST(EvalCommand, TheScenariosTimeoutStopsASlowEvaluationWithTheTimerPenalty) {
  // A 1 us step makes the 10 s hold alone ten million steps: far longer than the 1 s limit.
  const auto start = std::chrono::steady_clock::now();
  const Outcome o =
      run("eval --scenario " + scenario("cylinder") +
          " --set simulation.time_step_s=1e-6 --set timeout_s=1" + " --set penalties.timeout=33");
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(o.exit_code, 3) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["status"], "penalty");
  EXPECT_EQ(j["reason"], "timeout");
  EXPECT_EQ(j["fitness"], 33);  // the scenario's penalties.timeout
  EXPECT_GE(j["wall_time_s"].get<double>(), 1.0);
  EXPECT_LT(wall, 30.0);  // killed near 1 s; generous for a loaded machine
  EXPECT_NE(o.err.find("exceeded the timeout of 1 s"), std::string::npos) << o.err;
}

TEST(EvalCommand, TimeoutOptionOverridesTheScenariosTimeout) {
  const Outcome slow = run("eval --scenario " + scenario("cylinder") +
                           " --set simulation.time_step_s=1e-6 --timeout 0.5");
  EXPECT_EQ(slow.exit_code, 3) << slow.err;
  EXPECT_EQ(nlohmann::json::parse(slow.out)["fitness"], 40);  // penalties.timeout's default
  // A generous limit lets the bundled design finish as before.
  const Outcome quick = run("eval --scenario " + scenario("cylinder") + " --timeout 60");
  EXPECT_EQ(quick.exit_code, 0) << quick.err;
  EXPECT_EQ(nlohmann::json::parse(quick.out)["status"], "ok");
  for (const char* bad : {"0", "-1", "x"}) {
    const Outcome o = run("eval --scenario " + scenario("cylinder") + " --timeout " + bad);
    EXPECT_EQ(o.exit_code, 2) << bad;
  }
}

/// A scenario file of the analytic objective `synthetic` with `extra` keys, for fault injection.
std::string synthetic_scenario(const std::string& name, const nlohmann::json& extra) {
  nlohmann::json doc = {{"objective", "synthetic"}, {"dimension", 2}};
  doc.update(extra);
  const std::string path =
      ::testing::TempDir() + "/gripfarm_" + name + "_" + std::to_string(getpid()) + ".json";
  std::ofstream(path) << doc.dump();
  return path;
}

TEST(EvalCommand, AnEvaluationThatDiesIsScoredAsCrashed) {
  const std::string path = synthetic_scenario("crash", {{"fault", {{"crash_probability", 1}}}});
  const Outcome o = run("eval --scenario " + path + " --genes 1,2");
  std::remove(path.c_str());
  EXPECT_EQ(o.exit_code, 4) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["reason"], "crashed");
  EXPECT_EQ(j["fitness"], 40);  // penalties.crashed's default (docs/scenario.md)
  EXPECT_NE(o.err.find("evaluation crashed (killed by signal 6)"), std::string::npos) << o.err;
}

TEST(EvalCommand, AHangingEvaluationIsKilledAtTheTimeout) {
  const std::string path = synthetic_scenario("hang", {{"fault", {{"hang_probability", 1}}}});
  const Outcome o = run("eval --scenario " + path + " --genes 1,2 --timeout 0.3");
  std::remove(path.c_str());
  EXPECT_EQ(o.exit_code, 3) << o.err;
  EXPECT_EQ(nlohmann::json::parse(o.out)["reason"], "timeout");
}

std::string deep_scenario_file() {
  const std::string path =
      ::testing::TempDir() + "/gripfarm_deep_" + std::to_string(getpid()) + ".json";
  std::ofstream(path) << R"({"object":{"type":"cylinder","mass_g":10,"mu":0.7,"radius_mm":)"
                      << std::string(100000, '[') << std::string(100000, ']') << "}}";
  return path;
}

TEST(EvalCommand, DeeplyNestedScenarioOrSetValueExitsTwoNamingTheLimit) {
  const std::string deep = deep_scenario_file();
  for (const std::string& command :
       {std::string("eval"),
        "run --workers 1 --run-dir " + ::testing::TempDir() + "/gripfarm_deep_run"}) {
    const Outcome o = run(command + " --scenario " + deep);
    EXPECT_EQ(o.exit_code, 2) << command << "\n" << o.err;
    EXPECT_NE(o.err.find(deep + ": nests deeper than 64 levels"), std::string::npos)
        << command << "\n"
        << o.err;
  }
  std::remove(deep.c_str());
  // 30,000 levels: one command-line argument holds at most 128 KiB on Linux.
  const Outcome set = run("eval --scenario " + scenario("cylinder") +
                          " --set object.mu=" + std::string(30000, '[') + std::string(30000, ']'));
  EXPECT_EQ(set.exit_code, 2);
  EXPECT_NE(set.err.find("--set object.mu: value nests deeper than 64 levels"), std::string::npos)
      << set.err;
}

TEST(GripfarmCommand, EveryUsageOrValidationErrorExitsTwo) {
  for (const std::string& args :
       {std::string("run --scenario /nonexistent/missing.json --run-dir /tmp/x"),
        std::string("eval --scenario " + scenario("cylinder") + " --no-such-option"),
        std::string("eval"), std::string("no-such-command"), std::string(""),
        std::string("eval --scenario " + scenario("cylinder") + " --trace-every 0")}) {
    const Outcome o = run(args);
    EXPECT_EQ(o.exit_code, 2) << args << "\n" << o.err;
    EXPECT_FALSE(o.err.empty()) << args;
  }
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("eval --help").exit_code, 0);
}

}  // namespace
