// Smoothed-aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996) as the preconditioner
// of conjugate gradients, for the static solver's spring stiffness K when a direct factor costs
// more than the whole answer: the factor of a 3D network grows as N^2 in flops (the cartesian
// 0.5 m cube: 1.9e11), one multigrid solve as N.
//
// The "unknown" approach of SA for systems: aggregates never mix displacement components, and the
// near null space of each component is the constant (the springs resist rigid rotations, so the
// translations are the only near-kernel). Chebyshev smoothing with the inverse diagonal, V-cycle,
// a direct solve on the coarsest level. Every operation is a row-wise product or a serial
// reduction, so the result does not depend on the thread count.
#pragma once

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <deque>
#include <vector>

#include "dem/pcg.h"

namespace demfem::dem {

struct MultigridOptions {
  // |a_ij| >= strength sqrt(a_ii a_jj): a strong connection. 0 (every same-component neighbour)
  // measured best on the cartesian cube's spring matrix: 20 CG iterations to 1e-12 against 42
  // at 0.08; at 0.25 the aggregates become lines along the stiff springs and the setup 6x dearer.
  double strength = 0.0;
  int smoothing_degree = 2;  // Chebyshev polynomial degree, before and after the coarse correction
  double smoothing_range = 30;    // smoothed part of the spectrum: [λmax / range, λmax]
  long coarsest_unknowns = 2000;  // solved directly
  // The Galerkin product forms A P this many fine rows at a time (at least an eighth of a
  // level's): memory against the rows two blocks share, which are formed twice.
  long galerkin_block_rows = 65536;
  int max_levels = 25;
};

class MultigridSolver {
 public:
  // `lower`: the lower triangle of a symmetric positive definite matrix; `component[d]` the
  // displacement component (0, 1, 2) of unknown d. Handed over (std::move), `lower` is emptied
  // once the first level is built: Eigen 3.4's sparse matrices have no move constructor, so a
  // by-value parameter would hold a second copy of K through the setup.
  MultigridSolver(Eigen::SparseMatrix<double>&& lower, const std::vector<int>& component,
                  const MultigridOptions& options = {});
  MultigridSolver(const Eigen::SparseMatrix<double>& lower, const std::vector<int>& component,
                  const MultigridOptions& options = {});

  // Preconditioned CG from the initial guess in x, to ||b - K x|| <= tolerance ||b||.
  CgOutcome solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                  int max_iterations) const;

  // z = M r, one V-cycle: the preconditioner itself (symmetric positive definite).
  void precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;

  int levels() const { return int(levels_.size()); }
  long unknowns(int level) const { return levels_[level].A.rows(); }
  // Level `level`'s operator and its prolongation from the next level (empty on the last one).
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& level_operator(int level) const {
    return levels_[level].A;
  }
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& prolongation(int level) const {
    return levels_[level].P;
  }
  // Σ nonzeros over the levels / nonzeros of K: the memory and work of a V-cycle relative to one
  // product with K.
  double operator_complexity() const;

 private:
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  struct Level {
    RowMatrix A;  // this level's operator (full, symmetric)
    RowMatrix P;  // prolongation from the next level (restriction: its transpose)
    Eigen::VectorXd inverse_diagonal;
    double lambda_max = 0;  // of D^-1 A, estimated
  };

  void vcycle(std::size_t level, const Eigen::VectorXd& b, Eigen::VectorXd& x) const;
  void smooth(const Level& l, const Eigen::VectorXd& b, Eigen::VectorXd& x, bool from_zero) const;

  MultigridOptions options_;
  // A deque: a std::vector would copy every level when it grows (Eigen's sparse matrices are
  // copied, not moved).
  std::deque<Level> levels_;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> coarsest_;
};

}  // namespace demfem::dem
