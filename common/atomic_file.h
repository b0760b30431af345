// Atomic output: every result file is written under a temporary name in the same directory and
// renamed into place when complete, so a run killed at any moment leaves either the previous
// complete file or none, never a half-written file that looks valid.
#pragma once

#include <string>

namespace demfem {

class AtomicPath {
 public:
  explicit AtomicPath(std::string final_path);
  ~AtomicPath();  // removes the temporary file unless commit() succeeded
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  const std::string& temporary() const { return temporary_; }
  const std::string& final_path() const { return final_; }
  void commit();  // fsync + rename(temporary, final); throws std::runtime_error on failure

 private:
  std::string final_;
  std::string temporary_;
  bool committed_ = false;
};

// Removes the temporary files of `final_path` ("FINAL.tmp.PID") left by processes that died.
void remove_stale_temporaries(const std::string& final_path);

// Writes `text` to `path` atomically.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace demfem
