#include "dem/ml_solver.h"

#include <stdexcept>

#ifdef DEMFEM_HAVE_TRILINOS_ML
// The C API only (the OpenMPI C++ bindings are not linked).
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdlib>

#include <Epetra_CrsMatrix.h>
#include <Epetra_Map.h>
#include <Epetra_MpiComm.h>
#include <Epetra_Vector.h>
#include <ml_MultiLevelPreconditioner.h>
#include <ml_struct.h>
#include <Teuchos_ParameterList.hpp>

#endif

namespace demfem::dem {

#ifdef DEMFEM_HAVE_TRILINOS_ML

namespace {

// The communicator of the spring matrix. ML (built with MPI) takes only an Epetra_MpiComm. Today
// every rank solves a scene of its own (sweeps), so the matrix lives on one rank:
// MPI_COMM_SELF; a distributed solve would pass MPI_COMM_WORLD and give each rank a block of the
// (global) row ids below. The library's own callers (tests, benchmarks) may not have started
// MPI: start it then, and finish it at exit.
std::unique_ptr<Epetra_Comm> spring_comm() {
  int started = 0;
  MPI_Initialized(&started);
  if (!started) {
    MPI_Init(nullptr, nullptr);
    std::atexit([] {
      int finished = 0;
      MPI_Finalized(&finished);
      if (!finished) MPI_Finalize();
    });
  }
  return std::make_unique<Epetra_MpiComm>(MPI_COMM_SELF);
}

}  // namespace

struct MlSpringSolver::Impl {
  std::unique_ptr<Epetra_Comm> comm;
  std::unique_ptr<Epetra_Map> rows;
  std::unique_ptr<Epetra_CrsMatrix> matrix;
  std::unique_ptr<ML_Epetra::MultiLevelPreconditioner> ml;
  std::vector<long> node_dof;           // free unknown → ML row
  mutable Eigen::VectorXd full, image;  // vectors of ML's rows (the supports stay at zero)

  // Free-unknown vector `v` into ML's rows (zero on the supports).
  void scatter(const Eigen::VectorXd& v) const {
    for (std::size_t d = 0; d < node_dof.size(); ++d) full(node_dof[d]) = v(Eigen::Index(d));
  }
  void gather(Eigen::VectorXd& v) const {
    v.resize(Eigen::Index(node_dof.size()));
    for (std::size_t d = 0; d < node_dof.size(); ++d) v(Eigen::Index(d)) = image(node_dof[d]);
  }
};

bool MlSpringSolver::available() {
  return true;
}

MlSpringSolver::MlSpringSolver(Eigen::SparseMatrix<double> lower, const std::vector<long>& node_dof,
                               long spheres, const MlOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const long n = 3 * spheres;
  if (lower.rows() != lower.cols() || Eigen::Index(node_dof.size()) != lower.rows())
    throw std::invalid_argument("ml: matrix and unknown numbering disagree in size");
  m.node_dof = node_dof;
  std::vector<long> free_of(std::size_t(n), -1);  // ML row → free unknown, −1 on a support
  for (std::size_t d = 0; d < node_dof.size(); ++d) {
    if (node_dof[d] < 0 || node_dof[d] >= n || free_of[std::size_t(node_dof[d])] >= 0)
      throw std::invalid_argument("ml: the unknown numbering is not one-to-one");
    free_of[std::size_t(node_dof[d])] = long(d);
  }
  m.comm = spring_comm();
  // Global row ids, so that the map could be split across ranks: this rank owns them all.
  m.rows = std::make_unique<Epetra_Map>(int(n), int(n), 0, *m.comm);
  // Full row d of K: row d of the lower triangle (columns <= d) and column d of it (rows > d).
  Eigen::SparseMatrix<double, Eigen::RowMajor> lower_rows = lower;
  std::vector<int> lengths(std::size_t(n), 1);  // a support: one diagonal entry
  for (Eigen::Index d = 0; d < lower.rows(); ++d)
    lengths[std::size_t(node_dof[d])] =
        int(lower_rows.outerIndexPtr()[d + 1] - lower_rows.outerIndexPtr()[d] +
            lower.outerIndexPtr()[d + 1] - lower.outerIndexPtr()[d] - 1);
  m.matrix = std::make_unique<Epetra_CrsMatrix>(Copy, *m.rows, lengths.data(), true);
  // A support's Dirichlet row: the mean diagonal, so that its scale is the network's.
  const double support_diagonal = lower.rows() > 0 ? lower.diagonal().mean() : 1.0;
  std::vector<int> columns;
  std::vector<double> values;
  for (long row = 0; row < n; ++row) {
    columns.clear();
    values.clear();
    const long d = free_of[std::size_t(row)];
    if (d < 0) {
      columns.push_back(int(row));
      values.push_back(support_diagonal);
    } else {
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(lower_rows, d); it;
           ++it) {
        columns.push_back(int(node_dof[std::size_t(it.col())]));
        values.push_back(it.value());
      }
      for (Eigen::SparseMatrix<double>::InnerIterator it(lower, d); it; ++it)
        if (it.row() != d) {
          columns.push_back(int(node_dof[std::size_t(it.row())]));
          values.push_back(it.value());
        }
    }
    if (m.matrix->InsertGlobalValues(int(row), int(columns.size()), values.data(), columns.data()) <
        0)
      throw std::runtime_error("ml: Epetra refused a row of the spring matrix");
  }
  lower = Eigen::SparseMatrix<double>();  // the Epetra matrix replaces both
  lower_rows = Eigen::SparseMatrix<double, Eigen::RowMajor>();
  m.matrix->FillComplete();
  m.matrix->OptimizeStorage();

  Teuchos::ParameterList list;
  ML_Epetra::SetDefaults("SA", list);
  list.set("ML output", 0);
  list.set("PDE equations", 3);  // default near null space: the three translations
  list.set("max levels", options.max_levels);
  list.set("coarse: max size", int(options.coarsest_unknowns));
  list.set("smoother: sweeps", options.smoother_sweeps);
  list.set("aggregation: threshold", options.threshold);
  m.ml = std::make_unique<ML_Epetra::MultiLevelPreconditioner>(*m.matrix, list, true);
  m.full = Eigen::VectorXd::Zero(n);
  m.image = Eigen::VectorXd::Zero(n);
}

MlSpringSolver::~MlSpringSolver() = default;

CgOutcome MlSpringSolver::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                                int max_iterations) const {
  const Impl& m = *impl_;
  Epetra_Vector in(View, *m.rows, m.full.data()), out(View, *m.rows, m.image.data());
  auto multiply = [&](const Eigen::VectorXd& p, Eigen::VectorXd& q) {
    m.scatter(p);
    m.matrix->Multiply(false, in, out);
    m.gather(q);
  };
  auto precondition = [&](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
    m.scatter(r);
    m.ml->ApplyInverse(in, out);
    m.gather(z);
  };
  return preconditioned_cg(multiply, precondition, b, x, tolerance, max_iterations);
}

int MlSpringSolver::levels() const {
  return impl_->ml->GetML()->ML_num_actual_levels;
}

double MlSpringSolver::operator_complexity() const {
  double complexity = 0, fine = 0;
  impl_->ml->Complexities(complexity, fine);
  return complexity;
}

#else  // built without Trilinos ML

struct MlSpringSolver::Impl {};

bool MlSpringSolver::available() {
  return false;
}

MlSpringSolver::MlSpringSolver(Eigen::SparseMatrix<double>, const std::vector<long>&, long,
                               const MlOptions&) {
  throw std::invalid_argument(
      "the spring solver \"ml\" needs Trilinos ML, which this build was configured without");
}

MlSpringSolver::~MlSpringSolver() = default;

CgOutcome MlSpringSolver::solve(const Eigen::VectorXd&, Eigen::VectorXd&, double, int) const {
  return {};
}
int MlSpringSolver::levels() const {
  return 0;
}
double MlSpringSolver::operator_complexity() const {
  return 0;
}

#endif

}  // namespace demfem::dem
