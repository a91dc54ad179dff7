// `gripfarm robustness` sends each corner as a job whose scenario document is the check's
// snapshot: a worker written from docs/protocol.md runs `gripfarm eval` on that document, which
// refuses genes outside its bounds. The check's bounds hold every corner, so such a worker
// scores every design as the C++ worker did, bit for bit.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/genes.hpp"
#include "common/scenario.hpp"

namespace {

struct Outcome {
  int exit_code{-1};
  std::string out;
};

/// `gripfarm ARGS`: its stdout and exit code (stderr appended to `log`).
Outcome gripfarm(const std::string& args, const std::string& log) {
  const std::string command = std::string(GRIPFARM_BINARY) + " " + args + " 2>>" + log;
  Outcome o;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return o;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) o.out += buf.data();
  const int status = pclose(pipe);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The genes of a robustness.json design as `--genes` text, in gene order, round-trip exact.
std::string genes_argument(const nlohmann::json& by_name) {
  std::string out;
  for (std::string_view name : gripfarm::kGeneNames) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", by_name.at(std::string(name)).get<double>());
    out += (out.empty() ? "" : ",") + std::string(text);
  }
  return out;
}

TEST(RobustnessJobs, AProtocolDocWorkerRunningGripfarmEvalScoresEveryCornerAsTheCppWorkerDid) {
  const std::string dir = ::testing::TempDir() + "/robustness_jobs_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/run");
  const std::string log = dir + "/stderr.txt";
  // A finished cylinder run as robustness reads it (snapshot and best genes), quick physics.
  std::string path = GRIPFARM_SOURCE_DIR;
  path.append("/scenarios/cylinder.json");
  const gripfarm::Scenario s =
      gripfarm::load_scenario(path, {"simulation.time_step_s=0.02", "pullout.travel_mm=10"});
  {
    std::ofstream(dir + "/run/scenario.json") << s.source_json().dump(2) << "\n";
    std::ofstream(dir + "/run/result.json")
        << nlohmann::json{{"best_genes", gripfarm::genes_to_json(*s.example_genes)}}.dump();
  }
  const Outcome check = gripfarm("robustness " + dir + "/run --samples 0 --workers 2 --quiet", log);
  ASSERT_EQ(check.exit_code, 0) << read_text(log);
  const auto report = nlohmann::json::parse(read_text(dir + "/run/robustness.json"));
  const std::string jobs_scenario = dir + "/run/robustness/scenario.json";  // what jobs carry
  ASSERT_EQ(report.at("per_design").size(), 257u);

  int outside = 0, compared = 0;
  for (const auto& d : report.at("per_design")) {
    const auto genes = gripfarm::genes_from_json(d.at("genes"), "genes").to_array();
    bool out_of_run_bounds = false;
    for (std::size_t i = 0; i < gripfarm::kGeneCount; ++i)
      out_of_run_bounds =
          out_of_run_bounds || genes[i] < s.bounds.lower[i] || genes[i] > s.bounds.upper[i];
    if (!out_of_run_bounds && d.at("kind") != "nominal") continue;
    outside += out_of_run_bounds ? 1 : 0;
    if (compared >= 9) continue;  // the nominal and 8 corners outside: enough, and quick
    ++compared;
    const std::string genes_text = genes_argument(d.at("genes"));
    const Outcome eval =
        gripfarm("eval --scenario " + jobs_scenario + " --genes " + genes_text, log);
    ASSERT_EQ(eval.exit_code, 0) << d.dump() << "\n" << read_text(log);
    const auto result = nlohmann::json::parse(eval.out);
    EXPECT_EQ(result.at("fitness").get<double>(), d.at("fitness").get<double>()) << d.dump();
    EXPECT_EQ(result.at("status"), d.at("status")) << d.dump();
    EXPECT_EQ(result.at("reason"), d.at("reason")) << d.dump();
    if (out_of_run_bounds && compared == 2) {
      // The run's own scenario refuses the same genes: the check's bounds are what admits them.
      const Outcome refused =
          gripfarm("eval --scenario " + dir + "/run/scenario.json --genes " + genes_text, log);
      EXPECT_EQ(refused.exit_code, 2);
      EXPECT_NE(read_text(log).find("outside the scenario bounds"), std::string::npos);
    }
  }
  EXPECT_GT(outside, 0) << "the corners of the cylinder's example design leave the run's bounds";
  EXPECT_EQ(compared, 9);
  std::filesystem::remove_all(dir);
}

}  // namespace
