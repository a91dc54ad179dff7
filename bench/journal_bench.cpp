// The journal at scale: a Rastrigin run of about 950,000 evaluations through `gripfarm run`
// (local workers), then
//  1. journal bytes per unique design;
//  2. `--resume` of the finished run (everything answered from the journal / checkpoint):
//     wall time and peak resident memory (getrusage of the child), median of 3, by this binary
//     and by every --resume-with binary on the same run directory, side by side;
//  3. a run SIGKILLed at 60 % of its time (default checkpoint settings), resumed to the end:
//     how long the resume takes to load (until it listens), its wall time to the end and peak
//     memory, and whether its result is bit-identical to the uninterrupted run's.
// Usage: journal_bench [--generations N] [--no-kill] [--resume-with BINARY]... [GRIPFARM_BINARY]
// (default: this build's binary, 9,600 generations: about 500,000 unique designs; 19,000 make
// about a million). The run is made by GRIPFARM_BINARY: give an older build's binary for
// before/after figures, and this build's as --resume-with to resume that run with both.

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/child_process.hpp"

extern char** environ;

namespace {

using gripfarm::ChildEnds;
using gripfarm::ChildOptions;
using gripfarm::ChildProcess;
using Clock = std::chrono::steady_clock;
std::string g_binary = GRIPFARM_BINARY;

struct Outcome {
  int status{-1};
  double wall_s{0};
  double max_rss_mb{0};
};

ChildProcess spawn(std::vector<std::string> args, bool quiet_stderr,
                   const char* stderr_path = "/dev/null") {
  args.insert(args.begin(), g_binary);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return ChildProcess(ChildOptions{}, [&](const ChildEnds&) {
    if (quiet_stderr) {
      std::FILE* sink = std::freopen(stderr_path, "w", stderr);
      (void)sink;
    }
    ::execv(argv[0], argv.data());
    return 127;
  });
}

Outcome wait_for(ChildProcess child, Clock::time_point start) {
  Outcome o;
  rusage usage{};
  const int status = child.wait(&usage);
  o.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  o.status = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  o.max_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
  return o;
}

Outcome run(const std::vector<std::string>& args) {
  const auto start = Clock::now();
  return wait_for(spawn(args, true), start);
}

nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

bool supports_checkpoints() {
  const std::string out = "/tmp/journal_bench_help.txt";
  const std::string cmd = g_binary + " run --help > " + out + " 2>&1";
  if (std::system(cmd.c_str()) != 0) return false;
  std::ifstream in(out);
  std::stringstream s;
  s << in.rdbuf();
  return s.str().find("--checkpoint-s") != std::string::npos;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Resumes the finished run in `dir` with `binary` three times: median wall time and peak RSS.
struct ResumeFigures {
  std::vector<double> walls, rss;
  bool same{true};
};

ResumeFigures resume_finished(const std::string& binary, const std::filesystem::path& dir,
                              const nlohmann::json& result) {
  const std::string saved = g_binary;
  g_binary = binary;
  ResumeFigures f;
  for (int i = 0; i < 3; ++i) {
    const Outcome r = run({"run", "--resume", dir.string(), "--workers", "2", "--quiet"});
    f.walls.push_back(r.wall_s);
    f.rss.push_back(r.max_rss_mb);
    const auto again = read_json(dir / "result.json");
    f.same = f.same && r.status == 0 && again.at("best_fitness") == result.at("best_fitness") &&
             again.at("best_genes") == result.at("best_genes");
  }
  g_binary = saved;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  int generations = 9600;
  bool kill_part = true;
  std::vector<std::string> resume_with;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--generations" && i + 1 < argc) {
      generations = std::stoi(argv[++i]);
    } else if (a == "--no-kill") {
      kill_part = false;
    } else if (a == "--resume-with" && i + 1 < argc) {
      resume_with.emplace_back(argv[++i]);
    } else {
      g_binary = a;
    }
  }
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("journal_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const nlohmann::json scenario{{"name", "journal-bench"},
                                {"objective", "rastrigin"},
                                {"dimension", 8},
                                {"seed", 3},
                                {"timeout_s", 5},
                                {"ga",
                                 {{"population_size", 100},
                                  {"generations", generations},
                                  {"fitness_limit", -1},
                                  {"stall_generations", 100000}}}};
  std::ofstream(dir / "s.json") << scenario.dump();
  const bool checkpoints = supports_checkpoints();
  std::printf("binary %s (checkpoints: %s)\n", g_binary.c_str(), checkpoints ? "yes" : "no");

  const std::vector<std::string> base{"run",       "--scenario", (dir / "s.json").string(),
                                      "--workers", "2",          "--quiet"};
  auto args = base;
  args.insert(args.end(), {"--run-dir", (dir / "full").string()});
  const Outcome full = run(args);
  if (full.status != 0) {
    std::printf("the run failed (status %d)\n", full.status);
    return 1;
  }
  const auto result = read_json(dir / "full" / "result.json");
  const auto unique = result.at("unique_designs").get<long long>();
  const auto journal_bytes = fs::file_size(dir / "full" / "journal.jsonl");
  std::printf("run: %lld evaluations, %lld unique designs, %.2f s, peak RSS %.0f MB\n",
              result.at("evaluations").get<long long>(), unique, full.wall_s, full.max_rss_mb);
  std::printf("journal: %.1f MB, %.0f B per unique design",
              static_cast<double>(journal_bytes) / 1e6,
              static_cast<double>(journal_bytes) / static_cast<double>(unique));
  if (fs::exists(dir / "full" / "checkpoint.bin")) {
    std::printf("; checkpoint %.1f MB",
                static_cast<double>(fs::file_size(dir / "full" / "checkpoint.bin")) / 1e6);
  }
  std::printf("\n");

  std::vector<std::pair<std::string, ResumeFigures>> resumes{
      {g_binary, resume_finished(g_binary, dir / "full", result)}};
  for (const std::string& b : resume_with)
    resumes.emplace_back(b, resume_finished(b, dir / "full", result));
  const ResumeFigures& first = resumes.front().second;
  for (const auto& [binary, f] : resumes) {
    std::printf(
        "resume of the finished run by %s: median %.2f s (%.2f .. %.2f), peak RSS median %.0f MB "
        "(%.0f .. %.0f); x%.2f time, x%.2f memory of the first; result %s\n",
        binary.c_str(), median(f.walls), *std::min_element(f.walls.begin(), f.walls.end()),
        *std::max_element(f.walls.begin(), f.walls.end()), median(f.rss),
        *std::min_element(f.rss.begin(), f.rss.end()), *std::max_element(f.rss.begin(), f.rss.end()),
        median(f.walls) / median(first.walls), median(f.rss) / median(first.rss),
        f.same ? "identical" : "DIFFERS");
  }
  if (!kill_part) {
    fs::remove_all(dir);
    return 0;
  }

  // Killed mid-way, resumed to the end.
  auto killed_args = base;
  killed_args.insert(killed_args.end(), {"--run-dir", (dir / "killed").string()});
  // Default checkpoint settings: the interval (30 s) or 32 MiB of journal, whichever comes first.
  const auto start = Clock::now();
  ChildProcess victim = spawn(killed_args, true);
  std::this_thread::sleep_for(
      std::chrono::duration<double>(full.wall_s * 0.6));  // a bench: a fixed point in the run
  victim.signal(SIGKILL);
  (void)wait_for(std::move(victim), start);
  auto resume_args = std::vector<std::string>{"run",       "--resume", (dir / "killed").string(),
                                              "--workers", "2",        "--quiet"};
  // How long the resume takes to load (checkpoint + journal tail) until it listens for workers.
  const std::string log = (dir / "resume.log").string();
  const auto resume_start = Clock::now();
  ChildProcess resuming = spawn(resume_args, true, log.c_str());
  double load_s = -1;
  while (load_s < 0 && Clock::now() - resume_start < std::chrono::seconds(120)) {
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    if (text.str().find("listening on") != std::string::npos) {
      load_s = std::chrono::duration<double>(Clock::now() - resume_start).count();
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // polling a log: a bench
    }
  }
  const Outcome resumed = wait_for(std::move(resuming), resume_start);
  const auto after = read_json(dir / "killed" / "result.json");
  const bool identical = resumed.status == 0 &&
                         after.at("best_fitness") == result.at("best_fitness") &&
                         after.at("best_genes") == result.at("best_genes") &&
                         after.at("evaluations") == result.at("evaluations");
  std::printf(
      "killed at %.1f s, resumed: loaded in %.2f s, to the end %.2f s, peak RSS %.0f MB, %lld "
      "simulated after resume; result %s\n",
      full.wall_s * 0.6, load_s, resumed.wall_s, resumed.max_rss_mb, after.value("simulated", -1LL),
      identical ? "bit-identical to the uninterrupted run" : "DIFFERS");
  fs::remove_all(dir);
  return 0;
}
