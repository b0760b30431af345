#include "common/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace demfem {

AtomicPath::AtomicPath(std::string final_path) : final_(std::move(final_path)) {
  temporary_ = final_ + ".tmp." + std::to_string(::getpid());
}

AtomicPath::~AtomicPath() {
  if (!committed_) std::remove(temporary_.c_str());
}

void AtomicPath::commit() {
  int fd = ::open(temporary_.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(temporary_.c_str(), final_.c_str()) != 0)
    throw std::runtime_error(final_ + ": cannot rename into place: " + std::strerror(errno));
  committed_ = true;
}

void remove_stale_temporaries(const std::string& final_path) {
  namespace fs = std::filesystem;
  const fs::path final_file(final_path);
  const fs::path dir = final_file.has_parent_path() ? final_file.parent_path() : ".";
  const std::string prefix = final_file.filename().string() + ".tmp.";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || !e.is_regular_file(ec)) continue;
    const std::string pid_text = name.substr(prefix.size());
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::atol(pid_text.c_str());
    if (pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH) fs::remove(e.path(), ec);
  }
}

void write_file_atomically(const std::string& path, const std::string& text) {
  AtomicPath target(path);
  {
    std::ofstream out(target.temporary(), std::ios::binary);
    if (!out) throw std::runtime_error(path + ": cannot open for writing");
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed");
  }
  target.commit();
}

}  // namespace demfem
