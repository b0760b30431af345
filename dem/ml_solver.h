// The spring stiffness K as a Trilinos matrix (Epetra_CrsMatrix) preconditioned by Trilinos ML's
// smoothed aggregation (ML_Epetra::MultiLevelPreconditioner, "SA" defaults), inside the same
// conjugate gradients as the hand-written multigrid (dem/multigrid.h, dem/pcg.h): the two differ
// in the preconditioner only. Optional: without Trilinos at configure time the constructor
// throws std::invalid_argument and available() is false.
//
// ML sees the network as 3 unknowns a sphere (its "PDE equations"), the supported displacement
// components as Dirichlet rows, so that its default near null space is the three translations,
// the near-kernel the hand-written aggregation keeps (the springs resist rigid rotations).
#pragma once

#include <Eigen/Sparse>
#include <memory>
#include <vector>

#include "dem/pcg.h"

namespace demfem::dem {

struct MlOptions {
  int max_levels = 10;           // ML's "max levels"
  long coarsest_unknowns = 128;  // ML's "coarse: max size" (its SA default), solved by KLU
  int smoother_sweeps = 2;       // ML's "smoother: sweeps" (SA default: symmetric Gauss-Seidel)
  double threshold = 0.0;        // ML's "aggregation: threshold" (dropping of weak connections)
  // Spread the matrix over the ranks of MPI_COMM_WORLD (docs/distributed.md): each rank owns the
  // rows of the spheres `sphere_rank` gives it (empty: equal runs of sphere index), ML builds its
  // hierarchy across the ranks, and CG runs on each rank's share with inner products summed over
  // them. Every rank constructs and solves with the same whole matrix and right-hand side, and
  // gets the whole solution. Otherwise the matrix lives on this rank alone (MPI_COMM_SELF).
  bool across_ranks = false;
  std::vector<int> sphere_rank;
};

class MlSpringSolver {
 public:
  // Whether this build has Trilinos ML.
  static bool available();

  // `lower`: the lower triangle of K on the free unknowns; `node_dof[d]` = 3 × sphere +
  // component of free unknown d; `spheres`: the sphere count (3 × spheres rows in ML's matrix).
  // Handed over (std::move), `lower` is emptied once the Epetra matrix holds it (Eigen 3.4's
  // sparse matrices have no move constructor: a by-value parameter would be a second copy).
  MlSpringSolver(Eigen::SparseMatrix<double>&& lower, const std::vector<long>& node_dof,
                 long spheres, const MlOptions& options = {});
  MlSpringSolver(const Eigen::SparseMatrix<double>& lower, const std::vector<long>& node_dof,
                 long spheres, const MlOptions& options = {});
  ~MlSpringSolver();
  MlSpringSolver(const MlSpringSolver&) = delete;
  MlSpringSolver& operator=(const MlSpringSolver&) = delete;

  // Preconditioned CG on the free unknowns from the initial guess in x.
  CgOutcome solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                  int max_iterations) const;

  int levels() const;
  int ranks() const;  // the ranks the matrix is spread over
  // ML's operator complexity (Σ level nonzeros / fine nonzeros).
  double operator_complexity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace demfem::dem
