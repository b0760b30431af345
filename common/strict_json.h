// Reading a JSON input file without surprises: a size cap (a device such as /dev/zero or a huge
// file is refused, not read into memory), directories and other non-files refused by name,
// nesting capped (deep nesting would overflow the stack in recursive code further on), duplicate
// keys refused (the last one would silently win), and numbers beyond a double's range refused
// naming their key instead of failing as malformed JSON.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

namespace demfem {

inline constexpr std::size_t max_json_bytes = 64u << 20;
inline constexpr int max_json_depth = 64;

// The file's text; FileError if it cannot be read, is a directory or not a regular file, or is
// larger than max_json_bytes. `what` names the kind of file ("scene file").
std::string read_json_text(const std::string& path, const char* what);

// Throws InputError (naming the key path) for duplicate keys, nesting deeper than
// max_json_depth, numbers out of a double's range, and malformed JSON (with the byte offset).
void check_json_text(const std::string& text, const std::string& path);

// read_json_text + check_json_text + parse.
template <class Json = nlohmann::json>
Json read_json_file_strictly(const std::string& path, const char* what) {
  const std::string text = read_json_text(path, what);
  check_json_text(text, path);
  return Json::parse(text);
}

}  // namespace demfem
