#include "coordinator/run/checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <vector>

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

/// The checkpoint's bytes before its trailer, read in order through a buffer while their
/// CRC-32C is summed; the trailer ("crc xxxxxxxx\n") is checked against it at the end.
class SealedReader {
 public:
  SealedReader(std::ifstream& in, std::uint64_t sealed_bytes)
      : in_(in), left_in_file_(sealed_bytes), left_(sealed_bytes), buffer_(kBufferBytes) {}

  /// The next `bytes` bytes; throws std::runtime_error past the sealed part.
  void read(char* into, std::size_t bytes) {
    if (bytes > left_) throw std::runtime_error("data ends early");
    left_ -= bytes;
    while (bytes > 0) {
      if (pos_ == length_) refill();
      const std::size_t n = std::min(bytes, length_ - pos_);
      std::memcpy(into, buffer_.data() + pos_, n);
      pos_ += n;
      into += n;
      bytes -= n;
    }
  }
  /// The text up to the next newline (consumed), at most `max` characters.
  std::string line(std::size_t max) {
    std::string out;
    for (char c = 0;;) {
      read(&c, 1);
      if (c == '\n') return out;
      if (out.size() == max) throw std::runtime_error("a header line too long");
      out += c;
    }
  }
  std::uint64_t left() const { return left_; }
  /// Reads what is left of the sealed part and compares the trailer with the checksum; false
  /// also when the file cannot be read to its end.
  bool whole_crc_matches() {
    try {
      while (left_in_file_ > 0) refill();
    } catch (const std::runtime_error&) {
      return false;
    }
    std::string trailer(kTrailer, '\0');
    in_.read(trailer.data(), static_cast<std::streamsize>(trailer.size()));
    return in_ && trailer == "crc " + crc32c_hex(crc_) + "\n";
  }

 private:
  static constexpr std::size_t kBufferBytes = 1 << 20;

  void refill() {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(kBufferBytes, left_in_file_));
    in_.read(buffer_.data(), static_cast<std::streamsize>(n));
    if (!in_ || n == 0) throw std::runtime_error("cannot read the file");
    crc_ = crc32c(std::string_view(buffer_.data(), n), crc_);
    left_in_file_ -= n;
    pos_ = 0;
    length_ = n;
  }

  std::ifstream& in_;
  std::uint64_t left_in_file_;  ///< sealed bytes not read into the buffer yet
  std::uint64_t left_;          ///< sealed bytes not handed out yet
  std::vector<char> buffer_;
  std::size_t pos_{0}, length_{0};
  std::uint32_t crc_{0};
};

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
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return false;
  const auto size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  const auto damaged = [&](const std::string& what) {
    return JournalError(path + ": damaged checkpoint (" + what +
                        "); resume with --repair to ignore it and replay the whole journal");
  };
  if (size < kMagic.size() + kTrailer) throw damaged("not a gripfarm checkpoint");
  // One pass through the file, summing the checksum as it goes: the cache is rebuilt straight
  // from the stream, never held twice (a damaged file is refused at its end all the same).
  SealedReader sealed(in, size - kTrailer);
  std::string magic(kMagic.size(), '\0');
  sealed.read(magic.data(), magic.size());  // the size was checked: it holds the magic
  if (magic != kMagic) throw damaged("not a gripfarm checkpoint");
  try {
    const std::string format = sealed.line(16);
    if (format != "1" && format != std::to_string(kCheckpointFormat)) {
      throw std::runtime_error("checkpoint format " + format.substr(0, 8) +
                               ", this gripfarm reads format " + std::to_string(kCheckpointFormat));
    }
    const std::size_t length = std::stoull(sealed.line(20));
    if (length + 1 > sealed.left()) throw std::runtime_error("state longer than the file");
    std::string text(length, '\0');
    sealed.read(text.data(), length);
    char end_of_state = 0;
    sealed.read(&end_of_state, 1);
    if (end_of_state != '\n') throw std::runtime_error("no end of the state");
    StateReader r(std::move(text));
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
    cache.read([&sealed](char* into, std::size_t bytes) { sealed.read(into, bytes); });
    if (sealed.left() != 0) throw std::runtime_error("trailing data after the cache");
  } catch (const std::exception& e) {
    // A damaged file fails its checksum; say so rather than what its damage looked like.
    throw damaged(sealed.whole_crc_matches() ? e.what() : "checksum mismatch");
  }
  if (!sealed.whole_crc_matches()) throw damaged("checksum mismatch");
  return true;
}

}  // namespace gripfarm
