// libFuzzer target: the packing reader on arbitrary bytes written to a file. Any input must be
// read or refused with FileError / h5::Error; anything else is a finding. (The HDF5 library
// itself is not instrumented; a crash inside it on a corrupt file is reported like ours.)
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "common/errors.h"
#include "common/h5file.h"
#include "dem/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/demfem-fuzz-packing-" + std::to_string(::getpid()) + ".h5";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    demfem::dem::read_packing(path);
  } catch (const demfem::FileError&) {
  } catch (const demfem::h5::Error&) {
  }
  return 0;
}
