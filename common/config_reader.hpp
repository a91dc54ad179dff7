#pragma once
// Strict, typed reading of one JSON object: every key read is checked and every key left unread
// is reported, so a typo in a scenario file is an error and never a silently used default.

#include <initializer_list>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/physical_range.hpp"

namespace gripfarm {

/// A scenario or message field that is missing, mistyped, unknown or out of range.
/// The message starts with the dotted key path, e.g. "object.mass_g = -3: must be > 0".
class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class ConfigReader {
 public:
  /// `path` is the dotted prefix used in messages ("" for the top level).
  ConfigReader(const nlohmann::json& object, std::string path);

  bool has(const std::string& key) const;
  std::string key_path(const std::string& key) const;

  /// A finite number; `min`/`max` are inclusive unless `exclusive_min` is set.
  double number(const std::string& key, std::optional<double> fallback,
                std::optional<double> min = std::nullopt, std::optional<double> max = std::nullopt,
                bool exclusive_min = false);
  /// A finite number within `range`; the message names the value, the range and its unit.
  double number_in(const std::string& key, std::optional<double> fallback,
                   const PhysicalRange& range);
  long long integer(const std::string& key, std::optional<long long> fallback, long long min,
                    long long max);
  bool boolean(const std::string& key, std::optional<bool> fallback);
  std::string text(const std::string& key, std::optional<std::string> fallback);
  std::string choice(const std::string& key, std::optional<std::string> fallback,
                     std::initializer_list<const char*> allowed);
  /// The same, for a list kept elsewhere (e.g. kAlgorithmNames).
  std::string choice(const std::string& key, std::optional<std::string> fallback,
                     std::span<const std::string_view> allowed);
  /// The raw JSON value (marks the key read); throws if missing.
  const nlohmann::json& raw(const std::string& key);
  /// A nested object; an absent key gives an empty object (all defaults).
  ConfigReader child(const std::string& key);

  /// Throws for the first key that was never read.
  void reject_unknown() const;

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;

 private:
  const nlohmann::json* find(const std::string& key);

  nlohmann::json object_;
  std::string path_;
  std::set<std::string> read_;
};

}  // namespace gripfarm
