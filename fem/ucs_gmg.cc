// The matrix-free geometric multigrid solver of fem/ucs_gmg.h (step-37 / step-66 shape): a
// MatrixFree elasticity operator in double on the active mesh for CG, float copies of it on every
// multigrid level, Chebyshev smoothing with the inverse diagonal, Chebyshev as the coarse solver,
// MGTransferMatrixFree between the levels.
#include "fem/ucs_gmg.h"

#include <deal.II/base/index_set.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/component_mask.h>
#include <deal.II/lac/diagonal_matrix.h>
#include <deal.II/lac/la_parallel_vector.h>
#include <deal.II/lac/precondition.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/matrix_free/fe_evaluation.h>
#include <deal.II/matrix_free/matrix_free.h>
#include <deal.II/matrix_free/operators.h>
#include <deal.II/matrix_free/tools.h>
#include <deal.II/multigrid/mg_coarse.h>
#include <deal.II/multigrid/mg_constrained_dofs.h>
#include <deal.II/multigrid/mg_matrix.h>
#include <deal.II/multigrid/mg_smoother.h>
#include <deal.II/multigrid/mg_tools.h>
#include <deal.II/multigrid/mg_transfer_matrix_free.h>
#include <deal.II/multigrid/multigrid.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "common/errors.h"
#include "fem/stop_control.h"

namespace demfem::fem::gmg {
namespace {

using namespace dealii;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// a(u, v) = (lambda tr(eps(u)) I + 2 mu eps(u)) : eps(v), vector-valued (dim components).
//
// Two kernels. The general one is sum factorisation at the quadrature points (FEEvaluation,
// symmetric gradients). On a level whose cells are all the same axis-aligned cuboid (every level
// of the uniform meshes this solver is for) each cell has the same stiffness matrix: it is
// computed once from the general kernel, and a cell's work is then one dense product with it.
// This is several times faster where deal.II is built without SIMD vectorisation (Debian's
// 9.4: DEAL_II_VECTORIZATION_WIDTH_IN_BITS 0, one cell per batch), where the quadrature-point
// arithmetic is scalar but the dense product still vectorises.
template <int degree, typename Number>
class ElasticityOperator
    : public MatrixFreeOperators::Base<dim, LinearAlgebra::distributed::Vector<Number>> {
 public:
  using VectorType = LinearAlgebra::distributed::Vector<Number>;
  using Evaluation = FEEvaluation<dim, degree, degree + 1, dim, Number>;
  static constexpr unsigned int n_dofs = dim * Utilities::pow(degree + 1, dim);

  // After initialize(): the material, and the cell matrix where all cells are alike.
  void set_material(double lambda, double mu) {
    lambda_ = static_cast<Number>(lambda);
    two_mu_ = static_cast<Number>(2 * mu);
    dense_ = identical_cells() && std::getenv("DEMFEM_GMG_SUMFAC") == nullptr;
    if (!dense_ || this->data->n_cell_batches() == 0) return;
    Evaluation phi(*this->data);
    phi.reinit(0);
    cell_matrix_.assign(n_dofs * n_dofs, Number(0));
    for (unsigned int j = 0; j < n_dofs; ++j) {
      for (unsigned int i = 0; i < n_dofs; ++i) phi.begin_dof_values()[i] = Number(i == j);
      cell_operation(phi);
      for (unsigned int i = 0; i < n_dofs; ++i)
        cell_matrix_[j * n_dofs + i] = phi.begin_dof_values()[i][0];  // column j
    }
  }

  bool dense() const { return dense_; }

  // The cell integral on the values in phi (in place).
  void cell_operation(Evaluation& phi) const {
    phi.evaluate(EvaluationFlags::gradients);
    const VectorizedArray<Number> lambda(lambda_), two_mu(two_mu_);
    for (const unsigned int q : phi.quadrature_point_indices()) {
      const SymmetricTensor<2, dim, VectorizedArray<Number>> eps = phi.get_symmetric_gradient(q);
      SymmetricTensor<2, dim, VectorizedArray<Number>> sigma = two_mu * eps;
      const VectorizedArray<Number> volumetric = lambda * trace(eps);
      for (int d = 0; d < dim; ++d) sigma[d][d] += volumetric;
      phi.submit_symmetric_gradient(sigma, q);
    }
    phi.integrate(EvaluationFlags::gradients);
  }

  void compute_diagonal() override {
    this->inverse_diagonal_entries = std::make_shared<DiagonalMatrix<VectorType>>();
    VectorType& diagonal = this->inverse_diagonal_entries->get_vector();
    this->data->initialize_dof_vector(diagonal);
    if (dense_) {
      Evaluation phi(*this->data);
      for (unsigned int cell = 0; cell < this->data->n_cell_batches(); ++cell) {
        phi.reinit(cell);
        for (unsigned int i = 0; i < n_dofs; ++i)
          phi.begin_dof_values()[i] = cell_matrix_[i * n_dofs + i];
        phi.distribute_local_to_global(diagonal);
      }
      diagonal.compress(VectorOperation::add);
    } else {
      MatrixFreeTools::compute_diagonal(*this->data, diagonal, &ElasticityOperator::cell_operation,
                                        this);
    }
    this->set_constrained_entries_to_one(diagonal);
    for (auto& entry : diagonal)
      entry = std::abs(entry) > Number(0) ? Number(1) / entry : Number(1);
  }

  // dst += A src over the unconstrained rows, reading src as it is (constrained entries
  // included): with src = u_D this is the lifting of the Dirichlet values.
  void add_plain(VectorType& dst, const VectorType& src) const {
    this->data->cell_loop(&ElasticityOperator::local_apply<true>, this, dst, src);
  }

 private:
  void apply_add(VectorType& dst, const VectorType& src) const override {
    this->data->cell_loop(&ElasticityOperator::local_apply<false>, this, dst, src);
  }

  // The cell's values times the cell matrix (column-major: the inner loop is an axpy).
  void dense_product(Evaluation& phi) const {
    VectorizedArray<Number>* values = phi.begin_dof_values();
    VectorizedArray<Number> out[n_dofs] = {};
    for (unsigned int j = 0; j < n_dofs; ++j) {
      const VectorizedArray<Number> v = values[j];
      const Number* column = cell_matrix_.data() + j * n_dofs;
      for (unsigned int i = 0; i < n_dofs; ++i) out[i] += column[i] * v;
    }
    for (unsigned int i = 0; i < n_dofs; ++i) values[i] = out[i];
  }

  // dst += A src cell by cell; `plain` reads src as it is, constrained entries included.
  template <bool plain>
  void local_apply(const MatrixFree<dim, Number>& data, VectorType& dst, const VectorType& src,
                   const std::pair<unsigned int, unsigned int>& range) const {
    Evaluation phi(data);
    for (unsigned int cell = range.first; cell < range.second; ++cell) {
      phi.reinit(cell);
      if constexpr (plain)
        phi.read_dof_values_plain(src);
      else
        phi.read_dof_values(src);
      if (dense_)
        dense_product(phi);
      else
        cell_operation(phi);
      phi.distribute_local_to_global(dst);
    }
  }

  // Whether every locally owned cell is the same axis-parallel box as the first, equally
  // oriented (edge vectors from vertex 0 agree).
  bool identical_cells() const {
    const MatrixFree<dim, Number>& data = *this->data;
    if (data.n_cell_batches() == 0) return true;
    auto edges = [](const auto& cell) {
      std::array<Tensor<1, dim>, dim> e;
      for (int d = 0; d < dim; ++d) e[d] = cell->vertex(1u << d) - cell->vertex(0);
      return e;
    };
    const auto reference = edges(data.get_cell_iterator(0, 0));
    const double tolerance = 1e-10 * reference[0].norm();
    for (unsigned int d = 0; d < dim; ++d)
      for (unsigned int k = 0; k < dim; ++k)
        if (k != d && std::abs(reference[d][k]) > tolerance) return false;
    for (unsigned int batch = 0; batch < data.n_cell_batches(); ++batch)
      for (unsigned int lane = 0; lane < data.n_active_entries_per_cell_batch(batch); ++lane) {
        const auto e = edges(data.get_cell_iterator(batch, lane));
        for (int d = 0; d < dim; ++d)
          if ((e[d] - reference[d]).norm() > tolerance) return false;
      }
    return true;
  }

  Number lambda_ = 0, two_mu_ = 0;
  bool dense_ = false;
  std::vector<Number> cell_matrix_;  // n_dofs x n_dofs, column-major, in FEEvaluation's order
};

template <int degree>
class MultigridSolver final : public Solver {
 public:
  explicit MultigridSolver(const Settings& settings) : s_(settings) {}

  void setup(const DoFHandler<dim>& dof_handler, const Mapping<dim>& mapping,
             const AffineConstraints<double>& constraints) override {
    dof_handler_ = &dof_handler;
    mapping_ = &mapping;
    constraints_ = &constraints;
    // The operator's constraints: the same lines, homogeneous.
    homogeneous_.clear();
    homogeneous_.reinit(constraints.get_local_lines());
    for (const auto& line : constraints.get_lines()) {
      homogeneous_.add_line(line.index);
      homogeneous_.add_entries(line.index, line.entries);
    }
    homogeneous_.close();

    typename MatrixFree<dim, double>::AdditionalData data;
    data.tasks_parallel_scheme = MatrixFree<dim, double>::AdditionalData::none;
    data.mapping_update_flags = update_gradients | update_JxW_values;
    auto matrix_free = std::make_shared<MatrixFree<dim, double>>();
    matrix_free->reinit(mapping, dof_handler, homogeneous_, QGauss<1>(degree + 1), data);
    system_.clear();
    system_.initialize(matrix_free);
    system_.set_material(s_.lambda, s_.mu);
  }

  void assemble_rhs() override {
    LinearAlgebra::distributed::Vector<double> lifting;
    system_.initialize_dof_vector(lifting);
    system_.initialize_dof_vector(rhs_);
    for (const auto& line : constraints_->get_lines())
      if (lifting.in_local_range(line.index)) lifting(line.index) = line.inhomogeneity;
    system_.add_plain(rhs_, lifting);  // the loop imports the ghost values itself
    rhs_ *= -1.0;
  }

  SolveReport solve(TrilinosWrappers::MPI::Vector& solution) override {
    using LevelMatrix = ElasticityOperator<degree, float>;
    using LevelVector = LinearAlgebra::distributed::Vector<float>;
    SolveReport report;
    MPI_Barrier(s_.comm);
    const double setup_start = now();
    const DoFHandler<dim>& dof_handler = *dof_handler_;

    MGConstrainedDoFs mg_constrained_dofs;
    mg_constrained_dofs.initialize(dof_handler);
    for (const auto& boundary : s_.boundaries)
      mg_constrained_dofs.make_zero_boundary_constraints(
          dof_handler, {boundary.id},
          ComponentMask(std::vector<bool>(boundary.components.begin(), boundary.components.end())));

    const unsigned int n_levels = dof_handler.get_triangulation().n_global_levels();
    MGLevelObject<LevelMatrix> mg_matrices(0, n_levels - 1);
    for (unsigned int level = 0; level < n_levels; ++level) {
      IndexSet relevant;
      DoFTools::extract_locally_relevant_level_dofs(dof_handler, level, relevant);
      AffineConstraints<float> level_constraints;
      level_constraints.reinit(relevant);
      level_constraints.add_lines(mg_constrained_dofs.get_boundary_indices(level));
      level_constraints.close();
      typename MatrixFree<dim, float>::AdditionalData data;
      data.tasks_parallel_scheme = MatrixFree<dim, float>::AdditionalData::none;
      data.mapping_update_flags = update_gradients | update_JxW_values;
      data.mg_level = level;
      auto matrix_free = std::make_shared<MatrixFree<dim, float>>();
      matrix_free->reinit(*mapping_, dof_handler, level_constraints, QGauss<1>(degree + 1), data);
      mg_matrices[level].initialize(matrix_free, mg_constrained_dofs, level);
      mg_matrices[level].set_material(s_.lambda, s_.mu);
      mg_matrices[level].compute_diagonal();
    }

    MGTransferMatrixFree<dim, float> transfer(mg_constrained_dofs);
    transfer.build(dof_handler);

    // Chebyshev smoothing over [max eigenvalue / 15, 1.2 max eigenvalue] of D^-1 A (step-37),
    // degree 3: measured at 986k Q1 DoFs, 7 CG iterations to 1e-8 (degree 5: 5, degree 2: 9),
    // the least time. On the coarse level the same iteration is the solver, to 1e-2 (1e-3 gave
    // the same CG iterations at half again the coarse cost), its degree from the eigenvalues.
    using Smoother = PreconditionChebyshev<LevelMatrix, LevelVector>;
    MGSmootherPrecondition<LevelMatrix, Smoother, LevelVector> smoother;
    MGLevelObject<typename Smoother::AdditionalData> smoother_data(0, n_levels - 1);
    for (unsigned int level = 0; level < n_levels; ++level) {
      if (level > 0) {
        smoother_data[level].smoothing_range = 15.;
        smoother_data[level].degree = 3;
        smoother_data[level].eig_cg_n_iterations = 10;
      } else {
        smoother_data[0].smoothing_range = 1e-2;
        smoother_data[0].degree = numbers::invalid_unsigned_int;
        smoother_data[0].eig_cg_n_iterations =
            std::max<unsigned int>(3, std::min<unsigned int>(mg_matrices[0].m(), 200));
      }
      smoother_data[level].preconditioner = mg_matrices[level].get_matrix_diagonal_inverse();
    }
    smoother.initialize(mg_matrices, smoother_data);
    // The eigenvalue estimates now, not lazily in the first V-cycle: they are setup.
    for (unsigned int level = 0; level < n_levels; ++level) {
      LevelVector v;
      mg_matrices[level].initialize_dof_vector(v);
      smoother.smoothers[level].estimate_eigenvalues(v);
    }
    MGCoarseGridApplySmoother<LevelVector> coarse;
    coarse.initialize(smoother);

    mg::Matrix<LevelVector> mg_matrix(mg_matrices);
    Multigrid<LevelVector> multigrid(mg_matrix, coarse, transfer, smoother, smoother);
    PreconditionMG<dim, LevelVector, MGTransferMatrixFree<dim, float>> preconditioner(
        dof_handler, multigrid, transfer);
    MPI_Barrier(s_.comm);
    report.mg_setup_seconds = now() - setup_start;

    const double rhs_norm = rhs_.l2_norm();
    LinearAlgebra::distributed::Vector<double> du;
    system_.initialize_dof_vector(du);
    StoppableControl control(static_cast<unsigned int>(s_.max_iterations), s_.tolerance * rhs_norm,
                             s_.stop, s_.comm, s_.on_cg_iteration);
    SolverCG<LinearAlgebra::distributed::Vector<double>> cg(control);
    try {
      if (rhs_norm > 0) cg.solve(system_, du, rhs_, preconditioner);
    } catch (const SolverControl::NoConvergence& e) {
      std::ostringstream message;
      message << "FEM: CG (multigrid) did not converge in " << e.last_step
              << " iterations: relative residual " << e.last_residual / rhs_norm
              << " > solver_tolerance " << s_.tolerance;
      throw SolverError(message.str());
    }
    report.iterations = static_cast<int>(control.last_step());
    report.residual = rhs_norm > 0 ? control.last_value() / rhs_norm : 0.0;
    for (const auto i : du.locally_owned_elements()) solution(i) = du(i);
    solution.compress(VectorOperation::insert);
    return report;
  }

 private:
  Settings s_;
  const DoFHandler<dim>* dof_handler_ = nullptr;
  const Mapping<dim>* mapping_ = nullptr;
  const AffineConstraints<double>* constraints_ = nullptr;
  AffineConstraints<double> homogeneous_;
  ElasticityOperator<degree, double> system_;
  LinearAlgebra::distributed::Vector<double> rhs_;
};

}  // namespace

std::unique_ptr<Solver> make_solver(const Settings& settings) {
  if (settings.degree == 1) return std::make_unique<MultigridSolver<1>>(settings);
  if (settings.degree == 2) return std::make_unique<MultigridSolver<2>>(settings);
  throw InputError("fem.degree", "the multigrid solver supports degree 1 and 2 only");
}

}  // namespace demfem::fem::gmg
