// The report in a real browser: headless Chromium renders it without console errors, every
// inline SVG parses as XML on its own, and a screenshot is saved under the build directory.
// Skipped (with a message) where Chromium is not installed; deploy/setup.sh installs it.

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <regex>

#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

namespace fs = std::filesystem;

std::string chromium_binary() {
  for (const char* path : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (::access(path, X_OK) == 0) return path;
  }
  return "";
}

/// Headless Chromium with the flags this machine needs (no network, a fresh profile), `extra`
/// flags and the page. Chromium writes console messages as ":CONSOLE:" log lines on stderr.
Outcome chromium(const std::string& extra, const std::string& page, const std::string& scratch) {
  static int profile = 0;
  const std::string user_data = scratch + "/profile-" + std::to_string(++profile);
  return run_shell("timeout 120 " + chromium_binary() +
                       " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                       "--disable-background-networking --disable-component-update --disable-sync "
                       "--user-data-dir=" +
                       user_data + " --enable-logging=stderr --v=0 " + extra + " file://" + page,
                   scratch);
}

std::vector<std::string> console_lines(const std::string& err) {
  std::vector<std::string> lines;
  std::stringstream s(err);
  for (std::string line; std::getline(s, line);)
    if (line.find(":CONSOLE") != std::string::npos) lines.push_back(line);
  return lines;
}

class ReportInChromium : public ::testing::Test {
 protected:
  void SetUp() override {
    if (chromium_binary().empty())
      GTEST_SKIP() << "chromium is not installed (deploy/setup.sh installs Debian's chromium)";
    scratch_ = std::make_unique<ScratchDir>("chromium");
    dir_ = scratch_->path();
    run_ = dir_ + "/run";
    Outcome o = gripfarm("run --scenario " + scenario_path("box") +
                             " --set ga.population_size=10 --set ga.generations=5 --workers 2 "
                             "--quiet --run-dir " +
                             run_,
                         dir_);
    ASSERT_EQ(o.code, 0) << o.err;
    o = gripfarm("report " + run_, dir_);
    ASSERT_EQ(o.code, 0) << o.err;
  }
  std::unique_ptr<ScratchDir> scratch_;  ///< removed with the fixture, passed or not
  std::string dir_, run_;
};

TEST_F(ReportInChromium, RendersWithoutConsoleMessagesAndSavesAScreenshot) {
  // The method first: a page that does log is seen to log.
  {
    const std::string probe = dir_ + "/probe.html";
    std::ofstream(probe) << "<!DOCTYPE html><p>x</p><script>console.error('gf-probe')</script>";
    const Outcome o = chromium("--dump-dom", probe, dir_);
    ASSERT_EQ(o.code, 0) << o.err;
    ASSERT_EQ(console_lines(o.err).size(), 1u) << o.err;
    ASSERT_NE(console_lines(o.err)[0].find("gf-probe"), std::string::npos);
  }
  const std::string page = run_ + "/report.html";
  const Outcome o = chromium("--dump-dom", page, dir_);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(console_lines(o.err).empty()) << o.err;
  // The DOM Chromium built holds the plots and the drawing.
  std::map<std::string, int> ids;
  std::size_t elements = 0, forces = 0, svgs = 0;
  for (const Tag& t : tags(o.out)) {
    if (t.attr.count("id")) ++ids[t.attr.at("id")];
    if (t.name == "svg") ++svgs;
    if (t.has_class("gf-element")) ++elements;
    if (t.has_class("gf-force")) ++forces;
  }
  for (const char* id :
       {"plot-fitness", "plot-genes", "plot-walltime", "plot-timeline", "design", "panel-rest",
        "panel-held", "state-last", "table-reasons", "build-centre-line"}) {
    EXPECT_EQ(ids[id], 1) << id;
  }
  for (const auto& [id, count] : ids) EXPECT_EQ(count, 1) << "duplicate id " << id;
  EXPECT_EQ(svgs, 5u);
  EXPECT_GT(elements, 21u);  // 21 rigid elements per drawn state
  EXPECT_GE(forces, 1u);

  // Every inline SVG is well-formed XML: all of them in one standalone SVG document, which
  // Chromium's XML parser would replace with a <parsererror> page.
  {
    const std::string html = read_file(page);
    std::string doc = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"800\" height=\"800\">";
    for (auto at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1))
      doc += html.substr(at, html.find("</svg>", at) + 6 - at);
    doc += "</svg>";
    const std::string path = dir_ + "/all.svg";
    std::ofstream(path) << doc;
    const Outcome x = chromium("--dump-dom", path, dir_);
    ASSERT_EQ(x.code, 0) << x.err;
    EXPECT_EQ(x.out.find("parsererror"), std::string::npos) << x.out.substr(0, 2000);
    EXPECT_NE(x.out.find("gf-element"), std::string::npos);
  }

  // The screenshot, kept under the build directory.
  const std::string png =
      (fs::path(GRIPFARM_BINARY).parent_path().parent_path() / "report-screenshot.png").string();
  fs::remove(png);
  const Outcome shot =
      chromium("--hide-scrollbars --window-size=1100,3200 --screenshot=" + png, page, dir_);
  ASSERT_EQ(shot.code, 0) << shot.err;
  const std::string bytes = read_file(png);
  ASSERT_GT(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(bytes[at]) << 24) |
           (static_cast<unsigned char>(bytes[at + 1]) << 16) |
           (static_cast<unsigned char>(bytes[at + 2]) << 8) |
           static_cast<unsigned char>(bytes[at + 3]);
  };
  EXPECT_EQ(be32(16), 1100u);  // IHDR width and height: the window asked for
  EXPECT_EQ(be32(20), 3200u);
  EXPECT_GT(bytes.size(), 50'000u);  // drawn, not a blank page
}

TEST_F(ReportInChromium, EvalSvgParsesAsXml) {
  const std::string svg = dir_ + "/d.svg";
  const Outcome e = gripfarm("eval --scenario " + scenario_path("box") + " --svg " + svg, dir_);
  ASSERT_EQ(e.code, 0) << e.err;
  const Outcome o = chromium("--dump-dom", svg, dir_);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out.find("parsererror"), std::string::npos) << o.out.substr(0, 2000);
  EXPECT_NE(o.out.find("id=\"panel-held\""), std::string::npos);
  EXPECT_TRUE(console_lines(o.err).empty()) << o.err;
}

}  // namespace
}  // namespace gripfarm::report_test
