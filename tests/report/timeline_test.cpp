// The worker timeline and the reason table from a journal written by hand: without time stamps
// each worker's evaluations lie end to end; with a "t" on the result lines they lie where the
// stamps put them.

#include <gtest/gtest.h>

#include <memory>

#include <nlohmann/json.hpp>

#include "cli/report/report.hpp"
#include "cli/report/run_data.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/run_record.hpp"
#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

struct Segment {
  std::string worker, kind;
  double from, to;
};

std::vector<Segment> segments(const std::string& html, bool& stamped) {
  std::vector<Segment> out;
  std::string worker;
  const auto start = html.find("id=\"plot-timeline\"");
  const std::string plot = html.substr(start, html.find("</svg>", start) - start);
  for (const Tag& t : tags(plot)) {
    if (t.name == "g" && t.attr.count("data-stamped")) stamped = t.attr.at("data-stamped") == "1";
    if (t.name == "g" && t.attr.count("data-worker")) worker = t.attr.at("data-worker");
    if (t.name == "rect" && t.has_class("gf-seg")) {
      std::string kind;
      for (const char* k : {"ok", "penalty", "timeout", "crashed"})
        if (t.has_class(std::string("gf-") + k)) kind = k;
      out.push_back({worker, kind, t.num("data-from-s"), t.num("data-to-s")});
    }
  }
  return out;
}

/// A run directory with two workers' results: w1 job 1 (ok, 0.2 s), w2 job 2 (tip_crossing,
/// 0.1 s) and w2 job 3 (ok, 0.3 s); `stamps` adds "t" to the result lines.
std::unique_ptr<ScratchDir> write_run(const std::string& tag, bool stamps) {
  auto scratch = std::make_unique<ScratchDir>(tag);
  const std::string& dir = scratch->path();
  const RunPaths paths{dir};
  const Scenario s = load_scenario(scenario_path("cylinder"));
  const std::string crc = write_scenario_snapshot(paths, s);
  const auto genes = s.example_genes->to_array();
  auto shifted = [&](double shift) {
    std::vector<double> g(genes.begin(), genes.end());
    g[7] += shift;
    return g;
  };
  const std::vector<double> g1 = shifted(0), g2 = shifted(1), g3 = shifted(2);
  std::string text = Journal::start_line("r1", scenario_hash(s), crc, s.seed, false);
  text += Journal::dispatch_line("r1", "w1", {{1, g1, 1, true}});
  text += Journal::dispatch_line("r1", "w2", {{2, g2, 1, true}, {3, g3, 1, true}});
  auto result = [&](const std::string& worker, const std::string& entry, double t) {
    std::string body = R"({"type":"result","worker":")" + worker + "\"";
    if (stamps) body += ",\"t\":" + nlohmann::json(t).dump();
    return Journal::seal("r1", body + ",\"results\":[" + entry + "]");
  };
  text += result("w1", "[1,0.5,0.2]", 1000.2);
  text += result("w2", R"([2,370,0.1,"tip_crossing"])", 1000.5);
  text += result("w2", "[3,0.7,0.3]", 1001.0);
  std::ofstream(paths.journal(), std::ios::binary) << text;
  return scratch;
}

TEST(Timeline, WithoutTimeStampsEachWorkersEvaluationsLieEndToEnd) {
  const auto scratch = write_run("unstamped", false);
  const std::string& dir = scratch->path();
  report::write_report(dir);
  const std::string html = read_file(dir + "/report.html");
  bool stamped = true;
  const auto seg = segments(html, stamped);
  EXPECT_FALSE(stamped);
  ASSERT_EQ(seg.size(), 3u);
  EXPECT_EQ(seg[0].worker, "w1");
  EXPECT_EQ(seg[0].kind, "ok");
  EXPECT_NEAR(seg[0].from, 0.0, 1e-9);
  EXPECT_NEAR(seg[0].to, 0.2, 1e-9);
  EXPECT_EQ(seg[1].worker, "w2");
  EXPECT_EQ(seg[1].kind, "penalty");
  EXPECT_NEAR(seg[1].from, 0.0, 1e-9);
  EXPECT_NEAR(seg[1].to, 0.1, 1e-9);
  EXPECT_EQ(seg[2].kind, "ok");
  EXPECT_NEAR(seg[2].from, 0.1, 1e-9);  // right after the worker's previous one
  EXPECT_NEAR(seg[2].to, 0.4, 1e-9);
  // The reason table and the best design (job 1, fitness 0.5: the lowest).
  EXPECT_NE(html.find(R"(data-reason="tip_crossing" data-count="1")"), std::string::npos);
  EXPECT_NE(html.find(R"x(data-reason="(ok)" data-count="2")x"), std::string::npos);
  EXPECT_NE(html.find("in progress"), std::string::npos);
  const nlohmann::json sheet = nlohmann::json::parse(read_file(dir + "/build.json"));
  const Scenario s = load_scenario(scenario_path("cylinder"));
  EXPECT_EQ(sheet.at("genes"), genes_to_json(*s.example_genes));
}

TEST(Timeline, TimeStampsPlaceEachEvaluationWhereItRan) {
  const auto scratch = write_run("stamped", true);
  const std::string& dir = scratch->path();
  report::write_report(dir);
  bool stamped = false;
  const auto seg = segments(read_file(dir + "/report.html"), stamped);
  EXPECT_TRUE(stamped);
  ASSERT_EQ(seg.size(), 3u);
  // t0 = the earliest start, 1000.2 − 0.2 = 1000.0; each from t − wall_time_s to t.
  EXPECT_NEAR(seg[0].from, 0.0, 1e-6);
  EXPECT_NEAR(seg[0].to, 0.2, 1e-6);
  EXPECT_NEAR(seg[1].from, 0.4, 1e-6);
  EXPECT_NEAR(seg[1].to, 0.5, 1e-6);
  EXPECT_NEAR(seg[2].from, 0.7, 1e-6);  // a gap of 0.2 s after the previous one
  EXPECT_NEAR(seg[2].to, 1.0, 1e-6);
  EXPECT_EQ(report::time_stamp_seconds(nlohmann::json("1970-01-01T00:16:40.25Z")), 1000.25);
  EXPECT_FALSE(report::time_stamp_seconds(nlohmann::json("yesterday")).has_value());
}

}  // namespace
}  // namespace gripfarm::report_test
