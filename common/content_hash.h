// A content hash (64-bit FNV-1a) of arrays and strings, written as 16 hex digits: what a
// checkpoint records of the model it belongs to and of its own arrays, so that --resume can
// tell a checkpoint of another model, or one whose arrays were altered, from its own.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace demfem {

class ContentHash {
 public:
  void add_bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < size; ++k) {
      h_ ^= p[k];
      h_ *= 0x100000001b3ull;
    }
  }
  // The size goes in first: [1, 2] + [3] and [1] + [2, 3] differ.
  template <class T>
  void add(const std::vector<T>& v) {
    add(std::uint64_t(v.size()));
    if (!v.empty()) add_bytes(v.data(), v.size() * sizeof(T));
  }
  void add(const std::string& s) {
    add(std::uint64_t(s.size()));
    add_bytes(s.data(), s.size());
  }
  void add(std::uint64_t x) { add_bytes(&x, sizeof x); }
  void add(double x) { add_bytes(&x, sizeof x); }
  std::string hex() const {
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h_));
    return text;
  }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ull;
};

}  // namespace demfem
