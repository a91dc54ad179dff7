#include "coordinator/run/run_record.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "common/config_reader.hpp"
#include "common/extra_genes.hpp"
#include "coordinator/run/crc32c.hpp"
#include "coordinator/run/journal.hpp"

namespace gripfarm {

namespace {

std::string read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read (" + std::strerror(errno) + ")");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::FILE* open_truncated(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error(path + ": cannot open for writing");
  return f;
}

}  // namespace

void write_file_atomically(const std::string& path, const std::string& text) {
  // A temporary name of its own: two writers of one file (a live run refreshing its report
  // while `gripfarm report` runs) must not truncate or rename each other's temporary file.
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = ::mkostemp(tmp.data(), O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(tmp + ": cannot write (" + std::strerror(errno) + ")");
  const auto fail = [&](const std::string& what) {
    const int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error(tmp + ": " + what + " (" + std::strerror(err) + ")");
  };
  if (::fchmod(fd, 0644) != 0) fail("cannot set permissions");
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail("write failed");
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync failed");
  ::close(fd);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot replace (" + ec.message() + ")");
  }
}

void prepare_fresh_run_dir(const RunPaths& paths) {
  std::error_code ec;
  std::filesystem::create_directories(paths.dir, ec);
  if (ec)
    throw std::runtime_error(paths.dir + ": cannot create run directory (" + ec.message() + ")");
  if (std::filesystem::exists(paths.journal()) && std::filesystem::file_size(paths.journal()) > 0) {
    throw std::runtime_error(paths.dir +
                             ": already holds a run (journal.jsonl); resume it with --resume or "
                             "choose another --run-dir");
  }
}

std::string write_scenario_snapshot(const RunPaths& paths, const Scenario& scenario) {
  const std::string text = scenario.source_json().dump(2) + "\n";
  write_file_atomically(paths.scenario(), text);
  return crc32c_hex(crc32c(text));
}

std::string scenario_snapshot_crc(const RunPaths& paths) {
  return crc32c_hex(crc32c(read_whole_file(paths.scenario())));
}

Scenario load_scenario_snapshot(const RunPaths& paths) {
  if (!std::filesystem::exists(paths.scenario())) {
    throw std::runtime_error(paths.dir + ": not a run directory (no scenario.json to resume from)");
  }
  const std::string recorded = journal_head(paths.journal()).scenario_crc;
  if (!recorded.empty()) {
    const std::string actual = scenario_snapshot_crc(paths);
    if (actual != recorded) {
      throw JournalError(paths.scenario() + ": checksum mismatch (recorded " + recorded + " in " +
                         paths.journal() + ", computed " + actual +
                         "): the snapshot was changed or damaged since the run started; restore it "
                         "or start a new run");
    }
  }
  return load_scenario(paths.scenario());
}

std::vector<std::string> gene_names(const Scenario& scenario) {
  std::vector<std::string> names;
  if (scenario.is_gripper()) {
    for (auto n : kGeneNames) names.emplace_back(n);
    for (const ExtraGene& gene : scenario.extra_genes) names.push_back(extra_gene_name(gene));
  } else {
    for (int i = 0; i < scenario.dimension; ++i) {
      std::string name = "x";
      name += std::to_string(i);
      names.push_back(std::move(name));
    }
  }
  return names;
}

HistoryWriter::HistoryWriter(const RunPaths& paths, const Scenario& scenario)
    : names_(gene_names(scenario)) {
  jsonl_ = open_truncated(paths.history_jsonl());
  csv_ = open_truncated(paths.history_csv());
  std::fprintf(csv_,
               "generation,best,mean,worst,best_so_far,evaluations,timeouts,crashes,elapsed_s");
  for (const auto& n : names_) std::fprintf(csv_, ",%s", n.c_str());
  std::fprintf(csv_, "\n");
  std::fflush(csv_);
}

HistoryWriter::~HistoryWriter() {
  if (jsonl_ != nullptr) std::fclose(jsonl_);
  if (csv_ != nullptr) std::fclose(csv_);
}

void HistoryWriter::write(const GenerationRecord& r, long long timeouts, long long crashes,
                          double elapsed_s, long long simulated) {
  nlohmann::json genes = nlohmann::json::object();
  for (std::size_t i = 0; i < r.best_genes.size() && i < names_.size(); ++i)
    genes[names_[i]] = r.best_genes[i];
  const nlohmann::json row{{"generation", r.generation},   {"best", r.best_fitness},
                           {"mean", r.mean_fitness},       {"worst", r.worst_fitness},
                           {"best_so_far", r.best_so_far}, {"best_genes", genes},
                           {"evaluations", r.evaluations}, {"timeouts", timeouts},
                           {"crashes", crashes},           {"elapsed_s", elapsed_s}};
  nlohmann::json full = row;
  if (simulated >= 0) full["simulated"] = simulated;
  std::fprintf(jsonl_, "%s\n", full.dump().c_str());
  std::fflush(jsonl_);
  std::fprintf(csv_, "%d,%.17g,%.17g,%.17g,%.17g,%lld,%lld,%lld,%.3f", r.generation, r.best_fitness,
               r.mean_fitness, r.worst_fitness, r.best_so_far, r.evaluations, timeouts, crashes,
               elapsed_s);
  for (double g : r.best_genes) std::fprintf(csv_, ",%.17g", g);
  std::fprintf(csv_, "\n");
  std::fflush(csv_);
}

void write_result(const RunPaths& paths, const nlohmann::json& result) {
  write_file_atomically(paths.result(), result.dump(2) + "\n");
}

}  // namespace gripfarm
