#include "common/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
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
