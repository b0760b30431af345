// Thin RAII wrapper over the HDF5 C API (the OpenMPI build deal.II links).
// Datasets are row-major: a field of N 3-vectors is written with shape {N, 3}.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace demfem::h5 {

// Any HDF5 failure: the message names the file and the object.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A file written by every rank of `comm` through HDF5's MPI-IO driver: each call is collective,
// every rank passes the whole dataset (the same values), and each rank writes its own block of
// rows, rank r the rows [r n / P, (r + 1) n / P). The file is the one a serial write makes.
struct Parallel {
  MPI_Comm comm = MPI_COMM_WORLD;
  int rank = 0, size = 1;
};

class File {
 public:
  enum class Mode { read, create_truncate, read_write };
  File(const std::string& path, Mode mode);
  // create_truncate through MPI-IO, collectively on `parallel.comm`.
  File(const std::string& path, const Parallel& parallel);
  ~File();
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  const std::string& path() const { return path_; }

  // Creates intermediate groups as needed ("/spheres/displacement").
  void write(const std::string& name, const std::vector<double>& data,
             const std::vector<std::uint64_t>& shape);
  void write(const std::string& name, const std::vector<std::int32_t>& data,
             const std::vector<std::uint64_t>& shape);
  void write(const std::string& name, const std::vector<std::int64_t>& data,
             const std::vector<std::uint64_t>& shape);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::vector<double>& values);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::string& value);

  bool exists(const std::string& name) const;
  std::vector<std::uint64_t> shape(const std::string& name) const;
  std::vector<double> read_doubles(const std::string& name) const;
  std::vector<std::int64_t> read_integers(const std::string& name) const;
  std::vector<double> read_attribute_doubles(const std::string& object,
                                             const std::string& name) const;
  std::string read_attribute_string(const std::string& object, const std::string& name) const;
  bool has_attribute(const std::string& object, const std::string& name) const;

 private:
  void ensure_parent_groups(const std::string& name);
  std::string path_;
  std::int64_t id_ = -1;
  bool parallel_ = false;
  Parallel comm_;
};

}  // namespace demfem::h5
