#include "common/strict_json.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <vector>

#include "common/errors.h"

namespace demfem {
namespace {

using nlohmann::json;

// A SAX pass over the text that keeps the key path of every value.
class StrictSax : public json::json_sax_t {
 public:
  explicit StrictSax(std::string path) : path_(std::move(path)) {}

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(true); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(false); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    Level& level = stack_.back();
    if (!level.keys.insert(k).second)
      throw InputError(key_path(k), "duplicate key (each key may appear once in an object)");
    level.key = k;
    return true;
  }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const json::exception& e) override {
    const std::string where = current_path();
    if (e.id == 406)  // number overflow: the lexer read a number a double cannot hold
      throw InputError(where.empty() ? path_ : where,
                       "number " + last_token + " is outside the range of a double");
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n') c = ' ';
    throw InputError("", path_ + ": malformed JSON at byte " + std::to_string(position) +
                             (where.empty() ? "" : " (in " + where + ")") + ": " + what);
  }

 private:
  struct Level {
    bool object = false;
    std::string key;
    std::size_t index = 0;
    std::set<std::string> keys;
  };
  bool value() {
    if (!stack_.empty() && !stack_.back().object) ++stack_.back().index;
    return true;
  }
  bool open(bool object) {
    std::string where = current_path();
    if (where.size() > 100) where = where.substr(0, 100) + "...";
    value();
    if (int(stack_.size()) >= max_json_depth)
      throw InputError(where.empty() ? path_ : where,
                       "nested deeper than " + std::to_string(max_json_depth) + " levels");
    stack_.push_back({object, {}, 0, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }
  // "dem.alpha.min_faces", "specimen.size[1]": the value about to be read (its array slot not
  // yet counted). With `last_key`, the innermost object's key is left out.
  std::string current_path(bool last_key = true) const {
    std::string p;
    for (std::size_t n = 0; n < stack_.size(); ++n) {
      const Level& l = stack_[n];
      const bool innermost = n + 1 == stack_.size();
      if (l.object) {
        if (l.key.empty() || (innermost && !last_key)) continue;
        p += (p.empty() ? "" : ".") + l.key;
      } else {
        p += "[" + std::to_string(innermost ? l.index : l.index - 1) + "]";
      }
    }
    return p;
  }
  std::string key_path(const std::string& k) const {
    const std::string p = current_path(false);
    return p.empty() ? k : p + "." + k;
  }
  std::string path_;
  std::vector<Level> stack_;
};

}  // namespace

std::string read_json_text(const std::string& path, const char* what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw FileError(path + ": cannot open " + what + ": " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw FileError(path + ": is a directory, not a " + what);
  if (!S_ISREG(st.st_mode)) throw FileError(path + ": is not a regular file (a " + what + ")");
  if (std::size_t(st.st_size) > max_json_bytes)
    throw FileError(path + ": " + std::to_string(st.st_size) + " bytes: larger than a " + what +
                    " can be (" + std::to_string(max_json_bytes) + " bytes)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path + ": cannot open " + what);
  std::string text(std::size_t(st.st_size) + 1, '\0');
  in.read(text.data(), std::streamsize(text.size()));
  text.resize(std::size_t(in.gcount()));
  if (in.bad()) throw FileError(path + ": cannot read " + what);
  if (text.size() > max_json_bytes)
    throw FileError(path + ": larger than a " + std::string(what) + " can be (" +
                    std::to_string(max_json_bytes) + " bytes)");
  return text;
}

void check_json_text(const std::string& text, const std::string& path) {
  StrictSax sax(path);
  json::sax_parse(text, &sax);
}

}  // namespace demfem
