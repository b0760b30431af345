// Validating reader over a JSON object: every key read is recorded, and finish() refuses the
// keys nobody read, suggesting the nearest known one. Errors name the full key path.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/errors.h"

namespace demfem {

class JsonReader {
 public:
  JsonReader(const nlohmann::json& object, std::string path);

  bool has(const std::string& key) const;
  double number(const std::string& key, double fallback);
  double required_number(const std::string& key);
  long integer(const std::string& key, long fallback);
  bool boolean(const std::string& key, bool fallback);
  std::string text(const std::string& key, const std::string& fallback);
  std::string required_text(const std::string& key);
  // One of `choices`; the error lists them.
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     const std::string& fallback);
  std::vector<double> numbers(const std::string& key, std::size_t count);  // required
  JsonReader child(const std::string& key);           // an object (empty if absent)
  const nlohmann::json& raw(const std::string& key);  // marks the key as known
  // Refuses unknown keys among `known` (all read keys plus `also_known`).
  void finish(const std::vector<std::string>& also_known = {});

  std::string key_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  // Range checks that throw InputError naming the key and value.
  static void require(bool ok, const std::string& key_path, const std::string& what);

 private:
  const nlohmann::json& get(const std::string& key);
  const nlohmann::json* object_;
  std::string path_;
  std::vector<std::string> read_;
};

std::string nearest_key(const std::string& key, const std::vector<std::string>& known);
std::string format_value(double v);

}  // namespace demfem
