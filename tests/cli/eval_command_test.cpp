// `gripfarm eval` as a user runs it: a real process, its stdout, stderr and exit status.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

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
  return std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json";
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
  EXPECT_EQ(j["reason"], "tip_crossing");
  EXPECT_EQ(j["fitness"], 370);
  EXPECT_TRUE(o.err.empty()) << o.err;  // these genes lie inside the bounds
}

TEST(EvalCommand, GenesOutsideTheBoundsAreEvaluatedWithAWarning) {
  const Outcome o = run("eval --scenario " + scenario("cylinder") + " --genes 11,3,9,3,5,3,5,35");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_NE(o.err.find("warning: l1 = 11 lies outside the scenario bounds [0.944, 9.44]"),
            std::string::npos)
      << o.err;
  EXPECT_NO_THROW(nlohmann::json::parse(o.out));
}

TEST(EvalCommand, BadInputExitsNonZeroNamingTheProblem) {
  const std::string cyl = scenario("cylinder");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"eval --scenario " + cyl + " --genes 1,2,3", "expected 8 comma-separated numbers"},
      {"eval --scenario " + cyl + " --genes 9,3,9,3,5,3,5,nan",
       "beta = 'nan' is not a finite number"},
      {"eval --scenario " + cyl + " --genes 9,3,-9,3,5,3,5,35", "genes.l2"},
      {"eval --scenario " + cyl + " --set object.mass_g=-2", "object.mass_g = -2: must be > 0"},
      {"eval --scenario " + cyl + " --set object.colour=1", "object.colour: unknown key"},
      {"eval --scenario /nonexistent.json", "cannot open scenario file"},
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

}  // namespace
