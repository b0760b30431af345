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
#include <array>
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
  // Given node numbers, keep the first level as 3×3 blocks (SymmetricBlockMatrix); false: as
  // compressed scalar rows (kept to compare).
  bool block_first_level = true;
};

// A symmetric matrix on the free displacements of a network of nodes (3 components each) held
// as 3×3 blocks, one a pair of nodes: a bond's spring block (k_n − k_t) n nᵀ + k_t I and their
// sums are symmetric, so a block keeps 6 values and one column index where compressed scalar
// rows keep 9 values and 9 indices: 52 bytes against 108, and the bytes read bound a product
// with K. Rows are formed node by node, each a fixed sum order, so the product does not depend
// on the thread count. Supported components are zero rows and columns of the blocks.
class SymmetricBlockMatrix {
 public:
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  SymmetricBlockMatrix() = default;
  // `A`: both triangles, on the free unknowns; `node_dof[d]` = 3 × node + component of free
  // unknown d, increasing. Throws std::invalid_argument when a block is not symmetric (to 1e-12 of
  // its largest entry) or the numbering is not increasing.
  SymmetricBlockMatrix(const RowMatrix& A, const std::vector<long>& node_dof);
  // The same matrix from its lower triangle alone (column-major, as the spring matrix is
  // assembled), never holding the full scalar rows: the same blocks to the bit (a mirrored pair
  // is averaged in either order, and addition commutes).
  static SymmetricBlockMatrix from_lower(const Eigen::SparseMatrix<double>& lower,
                                         const std::vector<long>& node_dof);

  // Row d of the scalar matrix, entry by entry in increasing column: visit(column, value). The
  // entries the blocks hold as exact zeros are left out, as the scalar rows leave them out
  // (the diagonal is always visited).
  template <class Visit>
  void for_each_in_row(long d, Visit&& visit) const {
    static constexpr int slot[3][3] = {{0, 5, 4}, {5, 1, 3}, {4, 3, 2}};
    const long node = node_dof_[std::size_t(d)] / 3;
    const int a = int(node_dof_[std::size_t(d)] % 3);
    for (long k = row_start_[std::size_t(node)]; k < row_start_[std::size_t(node) + 1]; ++k) {
      const std::array<double, 6>& v = value_[std::size_t(k)];
      const long base = 3 * long(column_[std::size_t(k)]);
      for (int c = 0; c < 3; ++c) {
        const long column = dof_of_[std::size_t(base + c)];
        if (column < 0) continue;
        const double value = v[std::size_t(slot[a][c])];
        if (value != 0.0 || column == d) visit(column, value);
      }
    }
  }
  double diagonal(long d) const {
    static constexpr int slot[3] = {0, 1, 2};
    const long node = node_dof_[std::size_t(d)] / 3;
    const int a = int(node_dof_[std::size_t(d)] % 3);
    const long* begin = row_start_.data();
    for (long k = begin[node]; k < begin[node + 1]; ++k)
      if (column_[std::size_t(k)] == node) return value_[std::size_t(k)][std::size_t(slot[a])];
    return 0.0;
  }

  // y = A x on the free unknowns.
  void multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y) const;
  long rows() const { return long(node_dof_.size()); }
  long blocks() const { return long(column_.size()); }
  double bytes() const;

 private:
  std::vector<long> row_start_;               // of each node's blocks
  std::vector<int> column_;                   // node of each block
  std::vector<std::array<double, 6>> value_;  // xx yy zz yz xz xy
  void index_dofs();  // dof_of_ and the product's scratch, once node_dof_ is set

  std::vector<long> node_dof_;
  std::vector<long> dof_of_;         // free unknown of 3 × node + component, −1 where supported
  mutable Eigen::VectorXd x3_, y3_;  // 3 a node; supported components stay zero in x3_
};

class MultigridSolver {
 public:
  // `lower`: the lower triangle of a symmetric positive definite matrix; `component[d]` the
  // displacement component (0, 1, 2) of unknown d. Handed over (std::move), `lower` is emptied
  // once the first level is built: Eigen 3.4's sparse matrices have no move constructor, so a
  // by-value parameter would hold a second copy of K through the setup.
  MultigridSolver(Eigen::SparseMatrix<double>&& lower, const std::vector<int>& component,
                  const MultigridOptions& options = {});
  // With `node_dof` (3 × node + component of each unknown, as SymmetricBlockMatrix reads it),
  // the first level is built as 3×3 blocks straight from `lower` and set up on them (its
  // scalar rows are never formed): half the memory and the bytes of the product that dominate
  // a solve (level_operator(0) is then empty).
  MultigridSolver(Eigen::SparseMatrix<double>&& lower, const std::vector<int>& component,
                  const std::vector<long>& node_dof, const MultigridOptions& options = {});
  MultigridSolver(const Eigen::SparseMatrix<double>& lower, const std::vector<int>& component,
                  const MultigridOptions& options = {});

  // Preconditioned CG from the initial guess in x, to ||b - K x|| <= tolerance ||b||.
  CgOutcome solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance,
                  int max_iterations) const;

  // z = M r, one V-cycle: the preconditioner itself (symmetric positive definite).
  void precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;

  int levels() const { return int(levels_.size()); }
  long unknowns(int level) const { return levels_[level].rows; }
  bool blocked_first_level() const { return blocks_.rows() > 0; }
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
  struct Level;
  // One level's setup on its operator A (this level's scalar rows, or the first level's
  // blocks): diagonal, smoother interval, filtered operator, aggregation and P into l, and the
  // next level's operator P^T A P into `next`. False when the aggregation no longer coarsens.
  template <class Rows>
  bool coarsen(const Rows& A, Level& l, std::vector<int>& comp, RowMatrix& next);
  void make_coarsest(const RowMatrix& A);
  void check_options(const MultigridOptions& options) const;
  // The levels from `A` (the operator of level levels_.size()) down.
  void build_levels(RowMatrix& A, std::vector<int> comp);

  struct Level {
    RowMatrix A;                  // this level's operator (full, symmetric)
    RowMatrix P;                  // prolongation from the next level (restriction: its transpose)
    long rows = 0, nonzeros = 0;  // of A (on blocks: the nonzeros of their scalar rows)
    Eigen::VectorXd inverse_diagonal;
    double lambda_max = 0;  // of D^-1 A, estimated
  };

  void vcycle(std::size_t level, const Eigen::VectorXd& b, Eigen::VectorXd& x) const;
  // y = A_level x, from the blocks on the first level when they replace it.
  void multiply(std::size_t level, const Eigen::VectorXd& x, Eigen::VectorXd& y) const;
  void smooth(std::size_t level, const Eigen::VectorXd& b, Eigen::VectorXd& x,
              bool from_zero) const;

  MultigridOptions options_;
  // A deque: a std::vector would copy every level when it grows (Eigen's sparse matrices are
  // copied, not moved).
  std::deque<Level> levels_;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> coarsest_;
  SymmetricBlockMatrix blocks_;  // the first level, when built with node_dof
};

}  // namespace demfem::dem
