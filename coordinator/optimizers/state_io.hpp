#pragma once
// The text an optimiser's checkpoint() writes and restore() reads: whitespace-separated tokens,
// doubles in hexadecimal floating point (%a, exact to the bit, inf/nan included), strings with
// a length prefix, engines in the standard library's << / >> form. Any mismatch on reading
// throws std::runtime_error, so a wrong or damaged state is never half restored silently.

#include <cerrno>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

class StateWriter {
 public:
  /// A label, checked on reading: a misaligned state fails at the next tag.
  void tag(const char* name) { token(name); }
  void put(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%a", v);
    token(buf);
  }
  void put_int(long long v) { token(std::to_string(v)); }
  void put_uint(std::uint64_t v) { token(std::to_string(v)); }
  void put_bool(bool v) { token(v ? "1" : "0"); }
  void put_string(const std::string& s) { token(std::to_string(s.size()) + ":" + s); }
  void put(const std::vector<double>& v) {
    put_uint(v.size());
    for (double x : v) put(x);
  }
  void put(const std::optional<double>& v) {
    put_bool(v.has_value());
    if (v) put(*v);
  }
  void put(const Engine& engine) {
    std::ostringstream s;
    s << engine;
    text_ += s.str();
    text_ += '\n';
  }
  void put(const GenerationRecord& r) {
    put_int(r.generation);
    put(r.best_fitness);
    put(r.mean_fitness);
    put(r.worst_fitness);
    put(r.best_genes);
    put(r.best_so_far);
    put_int(r.evaluations);
  }
  void put(const std::vector<GenerationRecord>& h) {
    put_uint(h.size());
    for (const auto& r : h) put(r);
  }
  const std::string& text() const { return text_; }

 private:
  void token(const std::string& t) {
    text_ += t;
    text_ += ' ';
  }
  std::string text_;
};

class StateReader {
 public:
  explicit StateReader(std::string text) : text_(std::move(text)) {}

  void tag(const char* name) {
    const std::string t = token();
    if (t != name) fail(std::string("expected '") + name + "', found '" + t + "'");
  }
  double get_double() {
    const std::string t = token();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') fail("not a number: '" + t + "'");
    return v;
  }
  long long get_int() {
    const std::string t = token();
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0' || errno == ERANGE) fail("not an integer: '" + t + "'");
    return v;
  }
  std::uint64_t get_uint() {
    const std::string t = token();
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(t.c_str(), &end, 10);
    if (t.empty() || t[0] == '-' || end == t.c_str() || *end != '\0' || errno == ERANGE) {
      fail("not a count: '" + t + "'");
    }
    return v;
  }
  /// A count that must not exceed what is left of the text (guards allocations).
  std::size_t get_size() {
    const std::uint64_t n = get_uint();
    if (n > text_.size()) fail("count " + std::to_string(n) + " larger than the state");
    return static_cast<std::size_t>(n);
  }
  bool get_bool() {
    const long long v = get_int();
    if (v != 0 && v != 1) fail("not a flag");
    return v == 1;
  }
  std::string get_string() {
    skip_space();
    const std::size_t colon = text_.find(':', pos_);
    if (colon == std::string::npos) fail("string without length");
    const std::string len_text = text_.substr(pos_, colon - pos_);
    char* end = nullptr;
    const unsigned long long len = std::strtoull(len_text.c_str(), &end, 10);
    if (len_text.empty() || *end != '\0' || len > text_.size() - colon - 1)
      fail("bad string length");
    std::string s = text_.substr(colon + 1, static_cast<std::size_t>(len));
    pos_ = colon + 1 + static_cast<std::size_t>(len);
    return s;
  }
  std::vector<double> get_vector() {
    std::vector<double> v(get_size());
    for (double& x : v) x = get_double();
    return v;
  }
  std::optional<double> get_optional() {
    if (!get_bool()) return std::nullopt;
    return get_double();
  }
  void get(Engine& engine) {
    std::istringstream s(text_.substr(pos_));
    s >> engine;
    if (!s) fail("bad engine state");
    pos_ += static_cast<std::size_t>(s.tellg() < 0 ? text_.size() - pos_
                                                   : static_cast<std::size_t>(s.tellg()));
  }
  GenerationRecord get_record() {
    GenerationRecord r;
    r.generation = static_cast<int>(get_int());
    r.best_fitness = get_double();
    r.mean_fitness = get_double();
    r.worst_fitness = get_double();
    r.best_genes = get_vector();
    r.best_so_far = get_double();
    r.evaluations = get_int();
    return r;
  }
  std::vector<GenerationRecord> get_history() {
    std::vector<GenerationRecord> h(get_size());
    for (auto& r : h) r = get_record();
    return h;
  }
  /// Throws unless everything was read.
  void finish() {
    skip_space();
    if (pos_ != text_.size()) fail("unexpected trailing data");
  }

 private:
  void skip_space() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\n')) ++pos_;
  }
  std::string token() {
    skip_space();
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != ' ' && text_[pos_] != '\n') ++pos_;
    if (start == pos_) fail("state ends early");
    return text_.substr(start, pos_ - start);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("optimiser state: " + what + " (at byte " + std::to_string(pos_) +
                             ")");
  }
  std::string text_;
  std::size_t pos_{0};
};

}  // namespace gripfarm
