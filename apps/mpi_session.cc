#include "apps/mpi_session.h"

// The C API only: without deal.II nothing links the OpenMPI C++ bindings.
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdlib>

#ifdef DEMFEM_HAVE_FEM
#include <deal.II/base/mpi.h>
#endif

namespace demfem {

struct MpiSession::Impl {
#ifdef DEMFEM_HAVE_FEM
  Impl(int& argc, char**& argv) : init(argc, argv, 1) {}
  dealii::Utilities::MPI::MPI_InitFinalize init;
#else
  Impl(int& argc, char**& argv) {
    MPI_Init(&argc, &argv);
  }
  ~Impl() {
    MPI_Finalize();
  }
#endif
};

MpiSession::MpiSession(int& argc, char**& argv) : impl_(std::make_unique<Impl>(argc, argv)) {
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() = default;

long MpiSession::broadcast(long value) const {
  MPI_Bcast(&value, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  return value;
}

void MpiSession::abort(int status) const {
  MPI_Abort(MPI_COMM_WORLD, status);
  std::_Exit(status);
}

void MpiSession::barrier() const {
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace demfem
