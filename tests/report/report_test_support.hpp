#pragma once
// Helpers for the report tests: running gripfarm, reading files, and reading SVG back
// (elements by class inside a panel, their attributes, the panel's transform).

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace gripfarm::report_test {

struct Outcome {
  int code{-1};
  std::string out, err;
};

/// A fresh directory under the temporary directory, removed with everything in it when the guard
/// goes, whether the test passed, failed an ASSERT or threw.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag)
      : path_((std::filesystem::temp_directory_path() /
               ("gripfarm-report-" + tag + "-" + std::to_string(::getpid())))
                  .string()) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// A child started in a process group of its own (a shell and the gripfarm processes it
/// starts): SIGKILLed as a group and reaped when the guard goes, unless reaped before.
class ProcessGroupGuard {
 public:
  explicit ProcessGroupGuard(pid_t leader) : leader_(leader) {}
  ~ProcessGroupGuard() {
    if (leader_ > 0) kill_and_reap();
  }
  ProcessGroupGuard(const ProcessGroupGuard&) = delete;
  ProcessGroupGuard& operator=(const ProcessGroupGuard&) = delete;
  /// SIGKILLs the whole group and reaps its leader; returns kill(2)'s result.
  int kill_and_reap() {
    const int killed = ::kill(-leader_, SIGKILL);
    int status = 0;
    ::waitpid(leader_, &status, 0);
    leader_ = -1;
    return killed;
  }

 private:
  pid_t leader_;
};

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs a shell command line; stdout and stderr captured through files.
inline Outcome run_shell(const std::string& command, const std::string& scratch) {
  const std::string out = scratch + "/cmd.out", err = scratch + "/cmd.err";
  const int status = std::system((command + " >" + out + " 2>" + err).c_str());
  Outcome o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = read_file(out);
  o.err = read_file(err);
  return o;
}

inline Outcome gripfarm(const std::string& args, const std::string& scratch) {
  return run_shell(std::string(GRIPFARM_BINARY) + " " + args, scratch);
}

inline std::string scenario_path(const std::string& name) {
  return std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json";
}

/// An SVG/HTML element's opening tag, with its attributes.
struct Tag {
  std::string name;
  std::map<std::string, std::string> attr;
  double num(const std::string& key) const { return std::stod(attr.at(key)); }
  bool has_class(const std::string& cls) const {
    const auto it = attr.find("class");
    if (it == attr.end()) return false;
    std::stringstream s(it->second);
    for (std::string c; s >> c;)
      if (c == cls) return true;
    return false;
  }
};

/// Every opening tag in `text`, in order.
inline std::vector<Tag> tags(const std::string& text) {
  static const std::regex tag_re(
      R"(<([a-zA-Z][a-zA-Z0-9]*)((?:\s+[a-zA-Z_:][-a-zA-Z0-9_:.]*="[^"]*")*)\s*/?>)");
  static const std::regex attr_re(R"(([a-zA-Z_:][-a-zA-Z0-9_:.]*)="([^"]*)\")");
  std::vector<Tag> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), tag_re);
       it != std::sregex_iterator(); ++it) {
    Tag t;
    t.name = (*it)[1];
    const std::string attrs = (*it)[2];
    for (auto a = std::sregex_iterator(attrs.begin(), attrs.end(), attr_re);
         a != std::sregex_iterator(); ++a)
      t.attr[(*a)[1]] = (*a)[2];
    out.push_back(std::move(t));
  }
  return out;
}

/// The text of the panel `<g class="gf-panel" id="ID" ...>` up to the next panel or the end of
/// its figure.
inline std::string panel_text(const std::string& svg, const std::string& id) {
  const auto start = svg.find("<g class=\"gf-panel\" id=\"" + id + "\"");
  if (start == std::string::npos) return "";
  auto end = svg.find("<g class=\"gf-panel\"", start + 1);
  const auto close = svg.find("</svg>", start);
  if (end == std::string::npos || close < end) end = close;
  return svg.substr(start, end - start);
}

/// A panel's transform (docs/report.md): x_px = ox + scale·x_mm, y_px = oy − scale·y_mm.
struct PanelTransform {
  double scale{1}, ox{0}, oy{0};
  double x_mm(double px) const { return (px - ox) / scale; }
  double y_mm(double py) const { return (oy - py) / scale; }
};

inline PanelTransform transform_of(const std::string& panel) {
  const auto t = tags(panel.substr(0, panel.find('>') + 1));
  PanelTransform p;
  p.scale = t.at(0).num("data-scale");
  p.ox = t.at(0).num("data-ox");
  p.oy = t.at(0).num("data-oy");
  return p;
}

/// "x,y x,y ..." as pairs.
inline std::vector<std::pair<double, double>> points_of(const std::string& points) {
  std::vector<std::pair<double, double>> out;
  std::stringstream s(points);
  for (std::string pair; s >> pair;) {
    const auto comma = pair.find(',');
    out.emplace_back(std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1)));
  }
  return out;
}

}  // namespace gripfarm::report_test
