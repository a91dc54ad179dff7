#include "coordinator/run/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

#include "coordinator/run/crc32c.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm {

namespace {

constexpr std::string_view kMagic = "gripfarm checkpoint ";
constexpr std::size_t kTrailer = 13;  // "crc xxxxxxxx\n"

std::vector<double> genes_of_key(const GeneKey& key) {
  std::vector<double> genes(key.size() / sizeof(double));
  if (!genes.empty()) std::memcpy(genes.data(), key.data(), genes.size() * sizeof(double));
  return genes;
}

}  // namespace

void write_checkpoint(const std::string& path, const CheckpointState& state,
                      const ResultCache& cache) {
  StateWriter w;
  w.put_string(state.run_id);
  w.put_string(state.scenario_hash);
  w.put_uint(state.journal_offset);
  w.put_uint(state.next_job_id);
  w.put_int(state.figures.told);
  w.put_int(state.figures.timeouts);
  w.put_int(state.figures.crashes);
  w.put_int(state.figures.lost);
  w.put_int(state.figures.unique_designs);
  w.put_uint(state.open_jobs.size());
  for (const auto& [id, key] : state.open_jobs) {
    w.put_uint(id);
    w.put(genes_of_key(key));
  }
  w.put_uint(state.crash_attempts.size());
  for (const auto& [key, attempts] : state.crash_attempts) {
    w.put(genes_of_key(key));
    w.put_int(attempts);
  }
  w.put_string(state.optimizer_state);
  w.put_int(state.figures.simulated_before);
  w.put(state.earlier_sessions_s);
  w.put(state.session_start_t);
  w.put(state.session_s);
  std::string out(kMagic);
  out += std::to_string(kCheckpointFormat);
  out += '\n';
  out += std::to_string(w.text().size());
  out += '\n';
  out += w.text();
  out += '\n';
  cache.write(out);
  out += "crc " + crc32c_hex(crc32c(out)) + "\n";
  write_file_atomically(path, out);
}

bool read_checkpoint(const std::string& path, CheckpointState& state, ResultCache& cache) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  const auto damaged = [&](const std::string& what) {
    return JournalError(path + ": damaged checkpoint (" + what +
                        "); resume with --repair to ignore it and replay the whole journal");
  };
  if (data.size() < kMagic.size() + kTrailer || data.compare(0, kMagic.size(), kMagic) != 0) {
    throw damaged("not a gripfarm checkpoint");
  }
  const std::string_view sealed(data.data(), data.size() - kTrailer);
  const std::string trailer = data.substr(data.size() - kTrailer);
  const std::string expected = "crc " + crc32c_hex(crc32c(sealed)) + "\n";
  if (trailer != expected) throw damaged("checksum mismatch");
  std::string_view rest = sealed.substr(kMagic.size());
  try {
    const std::size_t eol = rest.find('\n');
    const std::string format(rest.substr(0, std::min(eol, rest.size())));
    if (eol == std::string_view::npos ||
        (format != "1" && format != std::to_string(kCheckpointFormat))) {
      throw std::runtime_error("checkpoint format " +
                               std::string(rest.substr(0, std::min<std::size_t>(eol, 8))) +
                               ", this gripfarm reads format " + std::to_string(kCheckpointFormat));
    }
    rest.remove_prefix(eol + 1);
    const std::size_t eol2 = rest.find('\n');
    const std::size_t length = std::stoull(std::string(rest.substr(0, eol2)));
    rest.remove_prefix(eol2 + 1);
    if (length + 1 > rest.size()) throw std::runtime_error("state longer than the file");
    StateReader r(std::string(rest.substr(0, length)));
    rest.remove_prefix(length + 1);
    state.run_id = r.get_string();
    state.scenario_hash = r.get_string();
    state.journal_offset = r.get_uint();
    state.next_job_id = r.get_uint();
    state.figures.told = r.get_int();
    state.figures.timeouts = r.get_int();
    state.figures.crashes = r.get_int();
    state.figures.lost = r.get_int();
    state.figures.unique_designs = r.get_int();
    state.open_jobs.clear();
    for (std::size_t i = 0, n = r.get_size(); i < n; ++i) {
      const std::uint64_t id = r.get_uint();
      state.open_jobs[id] = gene_key(r.get_vector());
    }
    state.crash_attempts.clear();
    for (std::size_t i = 0, n = r.get_size(); i < n; ++i) {
      GeneKey key = gene_key(r.get_vector());
      state.crash_attempts[std::move(key)] = static_cast<int>(r.get_int());
    }
    state.optimizer_state = r.get_string();
    if (format != "1") {
      state.figures.simulated_before = r.get_int();
      state.earlier_sessions_s = r.get_double();
      state.session_start_t = r.get_double();
      state.session_s = r.get_double();
    }
    r.finish();
    cache.read(rest);
    if (!rest.empty()) throw std::runtime_error("trailing data after the cache");
  } catch (const std::exception& e) {
    throw damaged(e.what());
  }
  return true;
}

}  // namespace gripfarm
