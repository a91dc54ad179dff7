// The coordinator's ceiling: how many evaluations per second one coordinator process hands out
// and takes back, and its CPU per evaluation, with 100 workers x 8 slots whose evaluations take
// 8 ms (ideal: 800 slots / 8 ms = 100,000 evaluations/s). Not a test. What it measures, and how:
//  * The coordinator is the real `gripfarm coordinator` (steady_state on an 8-gene sphere, so
//    there is no generation barrier, the journal on disk with the --sync given), in its own
//    process; its CPU (user + system, all threads: ZeroMQ's I/O thread too) comes from
//    /proc/PID/stat over the measured span.
//  * The 100 workers are fake ones in this process, one thread, one DEALER each: they speak
//    the protocol (hello, results in the compact wire form, heartbeats), run no evaluation and
//    model 8 slots each: a job starts when it arrives or when a slot frees, and is answered 8 ms
//    later; what a worker finished by a poll turn goes back in one results message, as the real
//    worker sends what its children finished. So the figures are the coordinator's, not the
//    simulation's; the workers' CPU is this process's and printed beside.
//  * The span: from the 10 % to the 90 % mark of the evaluations answered (start-up, the 100
//    hellos and the shutdown are not coordinator throughput), sampled every 50 ms.
// Usage: coordinator_ceiling_bench [--evaluations N] [--sync generation|checkpoint|none]
//        [--runs R] [--workers W] [--slots S] [--eval-ms MS] [--binary GRIPFARM]

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <queue>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "bench/gripfarm_process.hpp"
#include "common/protocol.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  long long evaluations{400'000};
  std::string sync;    ///< --sync for the coordinator; "" passes none (its default)
  std::string binary{GRIPFARM_BINARY};  ///< --binary: e.g. an older build, for "before"
  int runs{3};
  int workers{100};
  int slots{8};
  double eval_ms{8};
};

/// user + system CPU seconds of `pid` (all its threads), from /proc.
double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = stat.rfind(')');
  if (close == std::string::npos) return 0;
  std::vector<std::string> fields;
  std::size_t pos = close + 2;
  while (pos < stat.size()) {
    const auto end = stat.find(' ', pos);
    fields.push_back(stat.substr(pos, end - pos));
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  if (fields.size() < 13) return 0;  // fields[11], [12]: utime, stime (fields 14, 15 of stat)
  return (std::stod(fields[11]) + std::stod(fields[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double own_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// The jobs of a jobs message and their sphere, by a scan (the coordinator checks the fitness
/// of analytic objectives, docs/security.md): the fake workers must cost far less than the
/// coordinator they measure. The compact form has `"job_id":N,"genes":[x,...]` per job.
void jobs_of(std::string_view payload, std::vector<std::pair<std::uint64_t, double>>& out) {
  static constexpr std::string_view kKey = R"("job_id":)";
  static constexpr std::string_view kGenes = R"("genes":[)";
  const char* end = payload.data() + payload.size();
  for (std::size_t pos = payload.find(kKey); pos != std::string_view::npos;
       pos = payload.find(kKey, pos)) {
    pos += kKey.size();
    std::uint64_t id = 0;
    if (std::from_chars(payload.data() + pos, end, id).ec != std::errc()) continue;
    pos = payload.find(kGenes, pos);
    if (pos == std::string_view::npos) break;
    const char* p = payload.data() + pos + kGenes.size();
    double sphere = 0;
    while (p < end && *p != ']') {
      double x = 0;
      const auto r = std::from_chars(p, end, x);
      if (r.ec != std::errc()) break;
      sphere += x * x;
      p = r.ptr;
      if (p < end && *p == ',') ++p;
    }
    out.emplace_back(id, sphere);
  }
}

/// Starts GRIPFARM_BINARY with `args`, its stderr to `log`.
pid_t spawn_logged(const std::string& binary, std::vector<std::string> args, const std::string& log) {
  args.insert(args.begin(), binary);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

struct FakeWorker {
  zmq::socket_t socket;
  std::string run_id;
  // Slot model: when each slot is next free, and the jobs running or waiting, by finish time.
  std::priority_queue<Clock::time_point, std::vector<Clock::time_point>, std::greater<>> free_at;
  struct Running {
    Clock::time_point finish;
    std::uint64_t job_id;
    double fitness;
  };
  std::deque<Running> finishing;  // in finish order
  Clock::time_point last_sent;
};

struct RunFigures {
  double evals_per_s{0};
  double cpu_us_per_eval{0};
  double evals_per_cpu_s{0};
  double workers_cpu_us_per_eval{0};
  long long answered{0};
};

RunFigures run_once(const Options& o, const std::filesystem::path& dir, int index) {
  const nlohmann::json scenario{
      {"name", "coordinator ceiling"},
      {"objective", "sphere"},
      {"dimension", 8},
      {"seed", 3},
      {"timeout_s", 10},
      {"ga",
       {{"algorithm", "steady_state"},
        {"population_size", 1000},
        {"max_evaluations", o.evaluations},
        {"fitness_limit", -1e300},
        {"stall_generations", 100000000}}}};
  const auto file = dir / "ceiling.json";
  std::ofstream(file) << scenario.dump();
  const std::string endpoint = "ipc://" + (dir / ("ceiling" + std::to_string(index) + ".sock")).string();
  const std::string run_dir = (dir / ("run" + std::to_string(index))).string();
  std::vector<std::string> args{"coordinator", "--scenario", file.string(), "--bind", endpoint,
                                "--run-dir", run_dir, "--quiet"};
  if (!o.sync.empty()) args.insert(args.end(), {"--sync", o.sync});
  const pid_t coordinator = spawn_logged(o.binary, args, run_dir + ".log");
  if (coordinator < 0) throw std::runtime_error("cannot start gripfarm coordinator");

  zmq::context_t context(1);
  std::vector<FakeWorker> workers(static_cast<std::size_t>(o.workers));
  const auto eval = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(o.eval_ms));
  for (int i = 0; i < o.workers; ++i) {
    FakeWorker& w = workers[static_cast<std::size_t>(i)];
    w.socket = zmq::socket_t(context, zmq::socket_type::dealer);
    w.socket.set(zmq::sockopt::linger, 0);
    w.socket.set(zmq::sockopt::reconnect_ivl, 10);
    w.socket.connect(endpoint);
    gripfarm::HelloMsg hello;
    hello.host = std::string("fake").append(std::to_string(i));  // GCC 12 misreads "fake" + ...
    hello.pid = 1000 + i;
    hello.slots = o.slots;
    w.socket.send(zmq::buffer(gripfarm::encode(hello)), zmq::send_flags::none);
    for (int s = 0; s < o.slots; ++s) w.free_at.push(Clock::time_point{});
  }
  std::vector<zmq::pollitem_t> items;
  for (auto& w : workers) items.push_back({static_cast<void*>(w.socket), 0, ZMQ_POLLIN, 0});

  // Samples every 50 ms; the span is chosen afterwards, when the total is known (a budget
  // counts cache hits, which never reach a worker).
  struct Sample {
    Clock::time_point t;
    long long answered;
    double cpu, own_cpu;
  };
  std::vector<Sample> samples;
  long long answered = 0;
  bool finished = false;
  std::vector<std::pair<std::uint64_t, double>> jobs;
  gripfarm::ResultsMsg results;
  const auto give_up = Clock::now() + std::chrono::minutes(10);
  while (!finished && Clock::now() < give_up) {
    zmq::poll(items, std::chrono::milliseconds(1));
    const auto now = Clock::now();
    for (std::size_t i = 0; i < workers.size(); ++i) {
      FakeWorker& w = workers[i];
      if ((items[i].revents & ZMQ_POLLIN) != 0) {
        zmq::message_t msg;
        while (w.socket.recv(msg, zmq::recv_flags::dontwait)) {
          const std::string_view payload = msg.to_string_view();
          if (payload.find(R"("type":"jobs")") != std::string_view::npos) {
            jobs.clear();
            jobs_of(payload, jobs);
            for (const auto& [id, fitness] : jobs) {
              const auto start = std::max(now, w.free_at.top());
              w.free_at.pop();
              w.free_at.push(start + eval);
              w.finishing.push_back(FakeWorker::Running{start + eval, id, fitness});
            }
          } else if (payload.find(R"("type":"welcome")") != std::string_view::npos) {
            w.run_id = std::get<gripfarm::WelcomeMsg>(gripfarm::decode(payload)).run_id;
          } else if (payload.find(R"("type":"finished")") != std::string_view::npos) {
            finished = true;
          }
        }
      }
      // What finished by now, in one message (slots free in start order, so finish order).
      results.run_id = w.run_id;
      results.results.clear();
      while (!w.finishing.empty() && w.finishing.front().finish <= now) {
        gripfarm::EvalResult r;
        r.penalised = false;
        r.reason = gripfarm::Reason::kNone;
        r.fitness = w.finishing.front().fitness;
        r.wall_time_s = o.eval_ms / 1000.0;
        results.results.push_back(gripfarm::JobResult{w.finishing.front().job_id, r});
        w.finishing.pop_front();
      }
      if (!results.results.empty()) {
        w.socket.send(zmq::buffer(gripfarm::encode(results)), zmq::send_flags::none);
        w.last_sent = now;
        answered += static_cast<long long>(results.results.size());
      } else if (now - w.last_sent > std::chrono::milliseconds(300)) {
        w.socket.send(zmq::buffer(gripfarm::encode(gripfarm::HeartbeatMsg{})), zmq::send_flags::none);
        w.last_sent = now;
      }
    }
    if (samples.empty() || now - samples.back().t >= std::chrono::milliseconds(50))
      samples.push_back(Sample{now, answered, cpu_seconds(coordinator), own_cpu_seconds()});
  }
  int status = 0;
  if (!finished) ::kill(coordinator, SIGKILL);
  ::waitpid(coordinator, &status, 0);
  RunFigures f;
  f.answered = answered;
  // From the sample where 10 % were answered to the one where 90 % were.
  const auto at = [&](double share) {
    return *std::find_if(samples.begin(), samples.end(), [&](const Sample& x) {
      return static_cast<double>(x.answered) >= share * static_cast<double>(answered);
    });
  };
  if (samples.size() < 3 || answered == 0) return f;
  const Sample a = at(0.1), b = at(0.9);
  const double evals = static_cast<double>(b.answered - a.answered);
  if (evals <= 0) return f;
  f.evals_per_s = evals / std::chrono::duration<double>(b.t - a.t).count();
  f.cpu_us_per_eval = 1e6 * (b.cpu - a.cpu) / evals;
  f.evals_per_cpu_s = evals / std::max(b.cpu - a.cpu, 1e-9);
  f.workers_cpu_us_per_eval = 1e6 * (b.own_cpu - a.own_cpu) / evals;
  return f;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": needs a value");
      return argv[++i];
    };
    if (a == "--evaluations") o.evaluations = std::stoll(next());
    else if (a == "--sync") o.sync = next();
    else if (a == "--runs") o.runs = std::stoi(next());
    else if (a == "--workers") o.workers = std::stoi(next());
    else if (a == "--slots") o.slots = std::stoi(next());
    else if (a == "--eval-ms") o.eval_ms = std::stod(next());
    else if (a == "--binary") o.binary = next();
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  const auto dir = std::filesystem::temp_directory_path() / ("gripfarm-ceiling-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::printf("coordinator ceiling: %d fake workers x %d slots, %.1f ms evaluations (ideal %.0f/s), "
              "%lld evaluations per run, --sync %s, %s\n",
              o.workers, o.slots, o.eval_ms, o.workers * o.slots * 1000.0 / o.eval_ms,
              o.evaluations, o.sync.empty() ? "(default)" : o.sync.c_str(), o.binary.c_str());
  std::vector<double> rate, cpu, per_cpu, own;
  for (int r = 0; r < o.runs; ++r) {
    const RunFigures f = run_once(o, dir, r);
    std::printf("  run %d: %.0f evaluations/s, coordinator %.2f us CPU per evaluation (%.0f per CPU-second), "
                "fake workers %.2f us per evaluation, %lld answered\n",
                r + 1, f.evals_per_s, f.cpu_us_per_eval, f.evals_per_cpu_s,
                f.workers_cpu_us_per_eval, f.answered);
    std::fflush(stdout);
    rate.push_back(f.evals_per_s);
    cpu.push_back(f.cpu_us_per_eval);
    per_cpu.push_back(f.evals_per_cpu_s);
    own.push_back(f.workers_cpu_us_per_eval);
  }
  std::printf("median: %.0f evaluations/s, coordinator %.2f us CPU per evaluation = %.0f evaluations "
              "per coordinator CPU-second; fake workers %.2f us per evaluation\n",
              median(rate), median(cpu), median(per_cpu), median(own));
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}
