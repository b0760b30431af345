// MPI (and p4est) initialisation for the whole program. With the FEM built this is deal.II's
// MPI_InitFinalize; without it, plain MPI (HDF5 is the OpenMPI build).
#pragma once

#include <memory>

namespace demfem {

class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Rank 0's value on every rank.
  long broadcast(long value) const;
  // Ends every rank of the job with `status` (MPI_Abort).
  [[noreturn]] void abort(int status) const;
  void barrier() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, size_ = 1;
};

}  // namespace demfem
