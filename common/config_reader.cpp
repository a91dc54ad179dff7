#include "common/config_reader.hpp"

#include <cmath>
#include <sstream>

namespace gripfarm {

namespace {
std::string format_number(double v) {
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}
}  // namespace

ConfigReader::ConfigReader(const nlohmann::json& object, std::string path)
    : object_(object), path_(std::move(path)) {
  if (!object_.is_object()) {
    throw ConfigError((path_.empty() ? std::string("scenario") : path_) +
                      ": must be a JSON object, got " + object_.type_name());
  }
}

bool ConfigReader::has(const std::string& key) const { return object_.contains(key); }

std::string ConfigReader::key_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void ConfigReader::fail(const std::string& key, const std::string& problem) const {
  const auto it = object_.find(key);
  std::string shown = it == object_.end() ? "" : " = " + it->dump();
  if (shown.size() > 80) shown = shown.substr(0, 77) + "...";
  throw ConfigError(key_path(key) + shown + ": " + problem);
}

const nlohmann::json* ConfigReader::find(const std::string& key) {
  read_.insert(key);
  const auto it = object_.find(key);
  return it == object_.end() ? nullptr : &*it;
}

double ConfigReader::number(const std::string& key, std::optional<double> fallback,
                            std::optional<double> min, std::optional<double> max,
                            bool exclusive_min) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (!fallback) fail(key, "missing (required number)");
    return *fallback;
  }
  if (!v->is_number()) fail(key, "must be a number");
  const double x = v->get<double>();
  if (!std::isfinite(x)) fail(key, "must be finite");
  if (min && (exclusive_min ? !(x > *min) : !(x >= *min))) {
    fail(key, std::string("must be ") + (exclusive_min ? "> " : ">= ") + format_number(*min));
  }
  if (max && !(x <= *max)) fail(key, "must be <= " + format_number(*max));
  return x;
}

double ConfigReader::number_in(const std::string& key, std::optional<double> fallback,
                               const PhysicalRange& range) {
  const double x = number(key, fallback);
  if (has(key) && !range.contains(x)) fail(key, range_rule(range));  // defaults are trusted
  return x;
}

long long ConfigReader::integer(const std::string& key, std::optional<long long> fallback,
                                long long min, long long max) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (!fallback) fail(key, "missing (required integer)");
    return *fallback;
  }
  long long x = 0;
  if (v->is_number_integer()) {
    x = v->get<long long>();
  } else if (v->is_number_float() && std::floor(v->get<double>()) == v->get<double>() &&
             std::abs(v->get<double>()) < 9e15) {
    x = static_cast<long long>(v->get<double>());
  } else {
    fail(key, "must be an integer");
  }
  if (x < min || x > max) {
    fail(key, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return x;
}

bool ConfigReader::boolean(const std::string& key, std::optional<bool> fallback) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (!fallback) fail(key, "missing (required true/false)");
    return *fallback;
  }
  if (!v->is_boolean()) fail(key, "must be true or false");
  return v->get<bool>();
}

std::string ConfigReader::text(const std::string& key, std::optional<std::string> fallback) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (!fallback) fail(key, "missing (required string)");
    return *fallback;
  }
  if (!v->is_string()) fail(key, "must be a string");
  return v->get<std::string>();
}

std::string ConfigReader::choice(const std::string& key, std::optional<std::string> fallback,
                                 std::initializer_list<const char*> allowed) {
  const std::vector<std::string_view> names(allowed.begin(), allowed.end());
  return choice(key, std::move(fallback), names);
}

std::string ConfigReader::choice(const std::string& key, std::optional<std::string> fallback,
                                 std::span<const std::string_view> allowed) {
  const std::string value = text(key, std::move(fallback));
  std::string options;
  for (const std::string_view a : allowed) {
    if (value == a) return value;
    if (!options.empty()) options += '|';
    options += a;
  }
  fail(key, "must be one of " + options);
}

const nlohmann::json& ConfigReader::raw(const std::string& key) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) fail(key, "missing");
  return *v;
}

ConfigReader ConfigReader::child(const std::string& key) {
  const nlohmann::json* v = find(key);
  if (v == nullptr) return ConfigReader(nlohmann::json::object(), key_path(key));
  if (!v->is_object()) fail(key, "must be an object");
  return ConfigReader(*v, key_path(key));
}

void ConfigReader::reject_unknown() const {
  for (const auto& [key, value] : object_.items()) {
    if (!read_.contains(key)) {
      throw ConfigError(key_path(key) + ": unknown key");
    }
  }
}

}  // namespace gripfarm
