#include "coordinator/progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "coordinator/optimizers/algorithms.hpp"

namespace gripfarm {

namespace {

constexpr std::chrono::milliseconds kLiveRedraw{250};

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

std::string number(double v) { return std::isfinite(v) ? six_digits(v) : "-"; }

}  // namespace

ProgressBudget progress_budget(const GaOptions& options) {
  const long long evaluations =
      options.max_evaluations > 0
          ? options.max_evaluations
          : static_cast<long long>(options.population_size) * options.generations;
  const Budget budget = algorithm_named(options.algorithm).budget;
  if (budget == Budget::kGenerations) return ProgressBudget{options.generations, 0};
  if (budget == Budget::kEvaluations) return ProgressBudget{0, evaluations};
  // kPopulations: one generation record per population_size results.
  const long long pop = std::max(options.population_size, 1);
  return ProgressBudget{static_cast<int>((evaluations + pop - 1) / pop), evaluations};
}

double evaluation_rate(const ProgressState& s) {
  if (!(s.elapsed_s > 0)) return 0;
  return static_cast<double>(std::max<long long>(s.figures.told - s.evaluations_at_start, 0)) /
         s.elapsed_s;
}

std::optional<double> eta_seconds(const ProgressState& s) {
  if (!(s.elapsed_s > 0)) return std::nullopt;
  if (s.budget.generations > 0) {
    const int done = s.generations_done - s.generations_at_start;
    if (s.generations_done >= s.budget.generations) return 0.0;
    if (done <= 0) return std::nullopt;
    return static_cast<double>(s.budget.generations - s.generations_done) * s.elapsed_s /
           static_cast<double>(done);
  }
  if (s.budget.evaluations > 0) {
    if (s.figures.told >= s.budget.evaluations) return 0.0;
    const double rate = evaluation_rate(s);
    if (!(rate > 0)) return std::nullopt;
    return static_cast<double>(s.budget.evaluations - s.figures.told) / rate;
  }
  return std::nullopt;
}

std::string six_digits(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string format_duration(std::optional<double> seconds) {
  if (!seconds || !std::isfinite(*seconds) || *seconds < 0) return "-";
  char buf[48];
  if (*seconds < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", *seconds);
    return buf;
  }
  const long long whole = std::llround(*seconds);
  if (whole < 3600) {
    std::snprintf(buf, sizeof buf, "%lldm%02llds", whole / 60, whole % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", whole / 3600, (whole % 3600) / 60);
  }
  return buf;
}

std::string progress_line(const ProgressState& s) {
  std::string line = "gen ";
  line += s.generations_done > 0 ? std::to_string(s.generations_done - 1) : std::string("-");
  line += '/';  // always there: scripts and tests match "gen 5/"
  line += s.budget.generations > 0 ? std::to_string(s.budget.generations) : std::string("?");
  line += " best ";
  line += number(s.best);
  line += " (so far ";
  line += number(s.best_so_far);
  line += ") mean ";
  line += number(s.mean);
  line += " evals ";
  line += std::to_string(s.figures.told);
  if (s.budget.generations <= 0 && s.budget.evaluations > 0) {
    line += '/';
    line += std::to_string(s.budget.evaluations);
  }
  char rest[160];
  std::snprintf(rest, sizeof rest, " (%.0f/s) workers %zu timeouts %lld crashed %lld elapsed ",
                evaluation_rate(s), s.workers, s.figures.timeouts, s.figures.crashes);
  line += rest;
  line += format_duration(s.elapsed_s);
  line += " eta ";
  line += format_duration(eta_seconds(s));
  return line;
}

nlohmann::json progress_json(const ProgressState& s) {
  const auto eta = eta_seconds(s);
  return nlohmann::json{
      {"event", "generation"},
      {"generation", std::max(s.generations_done - 1, 0)},
      {"generations",
       s.budget.generations > 0 ? nlohmann::json(s.budget.generations) : nlohmann::json(nullptr)},
      {"best", number_or_null(s.best)},
      {"best_so_far", number_or_null(s.best_so_far)},
      {"mean", number_or_null(s.mean)},
      {"evaluations", s.figures.told},
      {"max_evaluations",
       s.budget.evaluations > 0 ? nlohmann::json(s.budget.evaluations) : nlohmann::json(nullptr)},
      {"simulated", s.figures.simulated},
      {"evals_per_s", evaluation_rate(s)},
      {"workers", s.workers},
      {"timeouts", s.figures.timeouts},
      {"crashes", s.figures.crashes},
      {"elapsed_s", s.elapsed_s},
      {"eta_s", eta ? nlohmann::json(*eta) : nlohmann::json(nullptr)},
  };
}

ProgressMode default_progress_mode() {
  return ::isatty(2) == 1 ? ProgressMode::kLive : ProgressMode::kLines;
}

ConsoleSink::ConsoleSink(ProgressMode mode, int err_fd, int out_fd)
    : mode_(mode), err_fd_(err_fd), out_fd_(out_fd) {}

namespace {
void write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // a closed stderr must not stop the run
    done += static_cast<std::size_t>(n);
  }
}
}  // namespace

void ConsoleSink::write_err(const std::string& text) { write_all(err_fd_, text); }

void ConsoleSink::log(const std::string& line) {
  if (live_.empty()) {
    write_err(line + "\n");
    return;
  }
  // Clear the live line, print the log line in its place, redraw the live line below it.
  write_err("\r\033[K" + line + "\n" + live_ + "\033[K");
}

void ConsoleSink::info(const std::string& line) {
  if (!quiet_) log(line);
}

void ConsoleSink::draw(const ProgressState& state) {
  std::string line = progress_line(state);
  winsize ws{};
  // A line wider than the terminal would wrap, and "\r" would return only to its last row.
  if (::ioctl(err_fd_, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 1 && line.size() >= ws.ws_col)
    line.resize(ws.ws_col - 1);
  live_ = line;
  write_err("\r" + live_ + "\033[K");
  last_draw_ = std::chrono::steady_clock::now();
}

void ConsoleSink::generation(const ProgressState& state) {
  switch (mode_) {
    case ProgressMode::kLines:
      write_err(progress_line(state) + "\n");
      break;
    case ProgressMode::kLive:
      draw(state);
      break;
    case ProgressMode::kJson:
      write_all(out_fd_, progress_json(state).dump() + "\n");
      break;
    case ProgressMode::kNone:
      break;
  }
}

bool ConsoleSink::tick_due() const {
  return mode_ == ProgressMode::kLive &&
         std::chrono::steady_clock::now() - last_draw_ >= kLiveRedraw;
}

void ConsoleSink::tick(const ProgressState& state) {
  if (tick_due()) draw(state);
}

void ConsoleSink::finish() {
  if (live_.empty()) return;
  write_err("\n");
  live_.clear();
}

void ConsoleSink::output(const std::string& line) { write_all(out_fd_, line + "\n"); }

ConsoleSink& console() {
  static ConsoleSink sink;
  return sink;
}

}  // namespace gripfarm
