#include "dem/ml_solver.h"

#include <stdexcept>

#ifdef DEMFEM_HAVE_TRILINOS_ML
// The C API only (the OpenMPI C++ bindings are not linked).
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <Epetra_CrsMatrix.h>
#include <Epetra_Import.h>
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

// The communicator of the spring matrix. ML (built with MPI) takes only an Epetra_MpiComm. A
// serial solve (a sweep's case, a run on one rank) keeps the matrix on this rank: MPI_COMM_SELF;
// a distributed one spreads it over MPI_COMM_WORLD. The library's own callers (tests,
// benchmarks) may not have started MPI: start it then, and finish it at exit.
std::unique_ptr<Epetra_MpiComm> spring_comm(bool across_ranks) {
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
  return std::make_unique<Epetra_MpiComm>(across_ranks ? MPI_COMM_WORLD : MPI_COMM_SELF);
}

// The inner product of the CG vectors when each rank holds its share: summed over the ranks, so
// that every rank sees the same scalars and takes the same steps.
struct SummedInnerProduct {
  const Epetra_MpiComm* comm;
  double dot(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    double local = a.dot(b), global = 0;
    comm->SumAll(&local, &global, 1);
    return global;
  }
  double norm(const Eigen::VectorXd& a) const { return std::sqrt(dot(a, a)); }
};

// The rank owning each sphere's rows: the caller's, or equal runs of sphere index.
std::vector<int> owner_of_spheres(const MlOptions& options, long spheres, int ranks) {
  if (!options.sphere_rank.empty()) {
    if (long(options.sphere_rank.size()) != spheres)
      throw std::invalid_argument("ml: sphere_rank has " +
                                  std::to_string(options.sphere_rank.size()) + " entries for " +
                                  std::to_string(spheres) + " spheres");
    for (int r : options.sphere_rank)
      if (r < 0 || r >= ranks)
        throw std::invalid_argument("ml: sphere_rank names rank " + std::to_string(r) + " of " +
                                    std::to_string(ranks));
    return options.sphere_rank;
  }
  std::vector<int> owner(static_cast<std::size_t>(spheres));
  for (long s = 0; s < spheres; ++s) owner[std::size_t(s)] = int((s * ranks) / spheres);
  return owner;
}

}  // namespace

struct MlSpringSolver::Impl {
  std::unique_ptr<Epetra_MpiComm> comm;
  std::unique_ptr<Epetra_Map> rows;  // ML's rows (3 a sphere) this rank owns
  std::unique_ptr<Epetra_CrsMatrix> matrix;
  std::unique_ptr<ML_Epetra::MultiLevelPreconditioner> ml;
  // This rank's share of the free unknowns (ascending) and the local ML row of each.
  std::vector<long> owned_free;
  std::vector<int> owned_row;
  long free_unknowns = 0;
  // Several ranks: the whole solution on every rank, imported from the owners.
  std::unique_ptr<Epetra_Map> all_rows;
  std::unique_ptr<Epetra_Import> to_all;
  std::vector<long> node_dof;
  mutable Eigen::VectorXd full, image;  // this rank's ML rows (the supports stay at zero)

  // This rank's share `v` of the free unknowns into its ML rows (zero on the supports).
  void scatter(const Eigen::VectorXd& v) const {
    for (std::size_t k = 0; k < owned_row.size(); ++k) full(owned_row[k]) = v(Eigen::Index(k));
  }
  void gather(Eigen::VectorXd& v) const {
    v.resize(Eigen::Index(owned_row.size()));
    for (std::size_t k = 0; k < owned_row.size(); ++k) v(Eigen::Index(k)) = image(owned_row[k]);
  }
};

bool MlSpringSolver::available() {
  return true;
}

MlSpringSolver::MlSpringSolver(Eigen::SparseMatrix<double>&& lower,
                               const std::vector<long>& node_dof, long spheres,
                               const MlOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const long n = 3 * spheres;
  if (lower.rows() != lower.cols() || Eigen::Index(node_dof.size()) != lower.rows())
    throw std::invalid_argument("ml: matrix and unknown numbering disagree in size");
  if (n > long(std::numeric_limits<int>::max()))
    throw std::invalid_argument("ml: " + std::to_string(n) + " rows exceed Epetra's int ids");
  m.node_dof = node_dof;
  m.free_unknowns = long(node_dof.size());
  std::vector<long> free_of(std::size_t(n), -1);  // ML row → free unknown, −1 on a support
  for (std::size_t d = 0; d < node_dof.size(); ++d) {
    if (node_dof[d] < 0 || node_dof[d] >= n || free_of[std::size_t(node_dof[d])] >= 0)
      throw std::invalid_argument("ml: the unknown numbering is not one-to-one");
    free_of[std::size_t(node_dof[d])] = long(d);
  }
  m.comm = spring_comm(options.across_ranks);
  const int rank = m.comm->MyPID(), ranks = m.comm->NumProc();
  const std::vector<int> owner = owner_of_spheres(options, spheres, ranks);
  // This rank's rows, ascending: on one rank all of them, the linear map.
  std::vector<int> my_rows;
  for (long row = 0; row < n; ++row)
    if (owner[std::size_t(row / 3)] == rank) my_rows.push_back(int(row));
  m.rows = std::make_unique<Epetra_Map>(int(n), int(my_rows.size()), my_rows.data(), 0, *m.comm);
  // Row d of K: column d of the lower triangle (rows >= d) and, by symmetry, the entries (d, c)
  // of the columns c < d. Filled column by column, so that no row-major copy of K is held
  // (Epetra sorts each row's columns when the matrix is completed).
  std::vector<int> lengths(my_rows.size(), 1);  // a support: one diagonal entry
  {
    std::vector<int> below_diagonal(std::size_t(lower.rows()), 0);  // entries (d, c < d)
    for (Eigen::Index c = 0; c < lower.cols(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(lower, c); it; ++it)
        if (it.row() != c) ++below_diagonal[std::size_t(it.row())];
    for (std::size_t k = 0; k < my_rows.size(); ++k) {
      const long d = free_of[std::size_t(my_rows[k])];
      if (d >= 0)
        lengths[k] = int(lower.outerIndexPtr()[d + 1] - lower.outerIndexPtr()[d]) +
                     below_diagonal[std::size_t(d)];
    }
  }
  // This rank's free unknowns in ascending order (on one rank: all, in the caller's order).
  for (std::size_t d = 0; d < node_dof.size(); ++d)
    if (owner[std::size_t(node_dof[d] / 3)] == rank) {
      m.owned_free.push_back(long(d));
      m.owned_row.push_back(m.rows->LID(int(node_dof[d])));
    }
  m.matrix = std::make_unique<Epetra_CrsMatrix>(Copy, *m.rows, lengths.data(), true);
  auto owned = [&](long ml_row) { return owner[std::size_t(ml_row / 3)] == rank; };
  auto insert = [&](long row, int count, const double* values, const int* columns) {
    if (m.matrix->InsertGlobalValues(int(row), count, values, columns) < 0)
      throw std::runtime_error("ml: Epetra refused a row of the spring matrix");
  };
  // A support's Dirichlet row: the mean diagonal, so that its scale is the network's.
  const double support_diagonal = lower.rows() > 0 ? lower.diagonal().mean() : 1.0;
  for (const int row : my_rows)
    if (free_of[std::size_t(row)] < 0) insert(row, 1, &support_diagonal, &row);
  std::vector<int> columns;
  std::vector<double> values;
  for (Eigen::Index c = 0; c < lower.cols(); ++c) {
    const long column_row = node_dof[std::size_t(c)];
    const int column = int(column_row);
    columns.clear();
    values.clear();
    for (Eigen::SparseMatrix<double>::InnerIterator it(lower, c); it; ++it) {
      const long row = node_dof[std::size_t(it.row())];
      columns.push_back(int(row));
      values.push_back(it.value());
      if (it.row() != c && owned(row)) insert(row, 1, &values.back(), &column);
    }
    if (owned(column_row)) insert(column_row, int(columns.size()), values.data(), columns.data());
  }
  // The Epetra matrix replaces it; swapped out, since assigning an empty matrix keeps the
  // storage.
  Eigen::SparseMatrix<double>().swap(lower);
  m.matrix->FillComplete();
  m.matrix->OptimizeStorage();
  if (ranks > 1) {
    // Every rank holds every row of the whole solution: an importer from the owners.
    std::vector<int> every_row(static_cast<std::size_t>(n));
    for (long row = 0; row < n; ++row) every_row[std::size_t(row)] = int(row);
    m.all_rows = std::make_unique<Epetra_Map>(-1, int(n), every_row.data(), 0, *m.comm);
    m.to_all = std::make_unique<Epetra_Import>(*m.all_rows, *m.rows);
  }

  Teuchos::ParameterList list;
  ML_Epetra::SetDefaults("SA", list);
  list.set("ML output", 0);
  list.set("PDE equations", 3);  // default near null space: the three translations
  list.set("max levels", options.max_levels);
  list.set("coarse: max size", int(options.coarsest_unknowns));
  list.set("smoother: sweeps", options.smoother_sweeps);
  list.set("aggregation: threshold", options.threshold);
  m.ml = std::make_unique<ML_Epetra::MultiLevelPreconditioner>(*m.matrix, list, true);
  m.full = Eigen::VectorXd::Zero(Eigen::Index(my_rows.size()));
  m.image = Eigen::VectorXd::Zero(Eigen::Index(my_rows.size()));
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
  if (!m.to_all) return preconditioned_cg(multiply, precondition, b, x, tolerance, max_iterations);

  // This rank's share of b and of the initial guess, CG on the shares, the whole x imported.
  if (x.size() != b.size()) x.setZero(b.size());
  Eigen::VectorXd my_b(Eigen::Index(m.owned_free.size())), my_x(my_b.size());
  for (std::size_t k = 0; k < m.owned_free.size(); ++k) {
    my_b(Eigen::Index(k)) = b(m.owned_free[k]);
    my_x(Eigen::Index(k)) = x(m.owned_free[k]);
  }
  const CgOutcome o = preconditioned_cg(multiply, precondition, my_b, my_x, tolerance,
                                        max_iterations, SummedInnerProduct{m.comm.get()});
  m.image.setZero();
  for (std::size_t k = 0; k < m.owned_row.size(); ++k)
    m.image(m.owned_row[k]) = my_x(Eigen::Index(k));
  Epetra_Vector whole(*m.all_rows);
  if (whole.Import(out, *m.to_all, Insert) != 0)
    throw std::runtime_error("ml: Epetra could not gather the spring solution");
  for (std::size_t d = 0; d < m.node_dof.size(); ++d)
    x(Eigen::Index(d)) = whole[int(m.node_dof[d])];
  return o;
}

int MlSpringSolver::levels() const {
  return impl_->ml->GetML()->ML_num_actual_levels;
}

int MlSpringSolver::ranks() const {
  return impl_->comm->NumProc();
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

MlSpringSolver::MlSpringSolver(Eigen::SparseMatrix<double>&&, const std::vector<long>&, long,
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
int MlSpringSolver::ranks() const {
  return 1;
}
double MlSpringSolver::operator_complexity() const {
  return 0;
}

#endif

MlSpringSolver::MlSpringSolver(const Eigen::SparseMatrix<double>& lower,
                               const std::vector<long>& node_dof, long spheres,
                               const MlOptions& options)
    : MlSpringSolver(Eigen::SparseMatrix<double>(lower), node_dof, spheres, options) {}

}  // namespace demfem::dem
