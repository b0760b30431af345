#include "common/json_reader.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace demfem {
namespace {

const nlohmann::json& empty_object() {
  static const nlohmann::json empty = nlohmann::json::object();
  return empty;
}

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of two
// neighbouring letters ("dme" is one edit from "dem").
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] =
          std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] != b[j - 1])});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

std::string type_name(const nlohmann::json& v) {
  return v.type_name();
}

}  // namespace

std::string format_value(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string nearest_key(const std::string& key, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, key.size() / 3) + 1;
  for (const auto& k : known) {
    const std::size_t d = edit_distance(key, k);
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  return best;
}

JsonReader::JsonReader(const nlohmann::json& object, std::string path)
    : object_(&object), path_(std::move(path)) {
  if (!object.is_object()) throw InputError(path_, "expected an object, got " + type_name(object));
}

bool JsonReader::has(const std::string& key) const {
  return object_->contains(key);
}

const nlohmann::json& JsonReader::get(const std::string& key) {
  read_.push_back(key);
  return object_->at(key);
}

void JsonReader::require(bool ok, const std::string& key_path, const std::string& what) {
  if (!ok) throw InputError(key_path, what);
}

double JsonReader::number(const std::string& key, double fallback) {
  if (!has(key)) {
    read_.push_back(key);
    return fallback;
  }
  const auto& v = get(key);
  if (!v.is_number())
    throw InputError(key_path(key), "expected a number, got " + type_name(v) + " " + v.dump());
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw InputError(key_path(key), "must be finite");
  return x;
}

double JsonReader::required_number(const std::string& key) {
  if (!has(key)) throw InputError(key_path(key), "required key is missing");
  return number(key, 0.0);
}

long JsonReader::integer(const std::string& key, long fallback) {
  if (!has(key)) {
    read_.push_back(key);
    return fallback;
  }
  const auto& v = get(key);
  if (!v.is_number_integer() &&
      !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
    throw InputError(key_path(key), "expected an integer, got " + v.dump());
  // Beyond ±2^63 a cast to long is undefined: refuse instead (found by fuzz_scene).
  constexpr double limit = 9223372036854775807.0;
  const bool in_range = v.is_number_unsigned()
                            ? v.get<unsigned long long>() <= 9223372036854775807ULL
                        : v.is_number_integer() ? true
                                                : std::abs(v.get<double>()) < limit;
  if (!in_range) throw InputError(key_path(key), "integer out of range, got " + v.dump());
  return v.is_number_integer() ? v.get<long>() : long(v.get<double>());
}

bool JsonReader::boolean(const std::string& key, bool fallback) {
  if (!has(key)) {
    read_.push_back(key);
    return fallback;
  }
  const auto& v = get(key);
  if (!v.is_boolean()) throw InputError(key_path(key), "expected true or false, got " + v.dump());
  return v.get<bool>();
}

std::string JsonReader::text(const std::string& key, const std::string& fallback) {
  if (!has(key)) {
    read_.push_back(key);
    return fallback;
  }
  const auto& v = get(key);
  if (!v.is_string()) throw InputError(key_path(key), "expected a string, got " + v.dump());
  return v.get<std::string>();
}

std::string JsonReader::required_text(const std::string& key) {
  if (!has(key)) throw InputError(key_path(key), "required key is missing");
  return text(key, "");
}

std::string JsonReader::choice(const std::string& key, const std::vector<std::string>& choices,
                               const std::string& fallback) {
  const std::string value = text(key, fallback);
  if (std::find(choices.begin(), choices.end(), value) != choices.end()) return value;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  const std::string near = nearest_key(value, choices);
  throw InputError(key_path(key), "\"" + value + "\" is not one of " + list +
                                      (near.empty() ? "" : " (did you mean \"" + near + "\"?)"));
}

std::vector<double> JsonReader::numbers(const std::string& key, std::size_t count) {
  if (!has(key)) throw InputError(key_path(key), "required key is missing");
  const auto& v = get(key);
  if (!v.is_array() || v.size() != count)
    throw InputError(key_path(key),
                     "expected an array of " + std::to_string(count) + " numbers, got " + v.dump());
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) throw InputError(key_path(key), "expected numbers, got " + v.dump());
    out.push_back(x.get<double>());
  }
  return out;
}

JsonReader JsonReader::child(const std::string& key) {
  if (!has(key)) {
    read_.push_back(key);
    return JsonReader(empty_object(), key_path(key));
  }
  return JsonReader(get(key), key_path(key));
}

const nlohmann::json& JsonReader::raw(const std::string& key) {
  if (!has(key)) {
    read_.push_back(key);
    return empty_object();
  }
  return get(key);
}

void JsonReader::finish(const std::vector<std::string>& also_known) {
  std::vector<std::string> known = read_;
  known.insert(known.end(), also_known.begin(), also_known.end());
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    if (std::find(known.begin(), known.end(), it.key()) != known.end()) continue;
    const std::string near = nearest_key(it.key(), known);
    throw InputError(key_path(it.key()),
                     "unknown key" + (near.empty() ? "" : " (did you mean \"" + near + "\"?)"));
  }
}

}  // namespace demfem
