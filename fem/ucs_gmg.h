// Internal to fem/ (not part of the interface, fem/ucs_fem.h): the matrix-free geometric multigrid
// solver behind `solver = "gmg"`. Its own translation unit, fem/ucs_gmg.cc, because the
// matrix-free and multigrid templates are the slowest deal.II code to compile: the two files build
// in parallel and a change to one does not recompile the other.
#pragma once

#include <deal.II/base/types.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/mapping.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/trilinos_vector.h>
#include <mpi.h>

#include <array>
#include <functional>
#include <memory>
#include <vector>

namespace demfem::fem::gmg {

constexpr int dim = 3;

// A Dirichlet condition, as seen by the correction problem (homogeneous): the flagged components
// on the faces with this boundary id.
struct ZeroBoundary {
  dealii::types::boundary_id id = 0;
  std::array<bool, dim> components{true, true, true};
};

struct Settings {
  MPI_Comm comm = MPI_COMM_WORLD;
  int degree = 1;  // 1 or 2
  double lambda = 0, mu = 0;
  std::vector<ZeroBoundary> boundaries;  // must be the Dirichlet DoFs of the given constraints
  double tolerance = 1e-12;              // relative to the norm of the right-hand side
  int max_iterations = 2000;
  const volatile int* stop = nullptr;                 // see FemParameters::stop
  std::function<void(unsigned int)> on_cg_iteration;  // see FemParameters::on_cg_iteration
};

struct SolveReport {
  int iterations = 0;
  double residual = 0;          // final relative residual
  double mg_setup_seconds = 0;  // level operators, diagonals, transfer, smoothers' eigenvalues
};

// Linear elasticity, lambda tr(eps) I + 2 mu eps, on a uniform (not locally refined) mesh whose
// DoFHandler has level DoFs (distribute_mg_dofs). The inhomogeneous Dirichlet values are lifted:
// CG solves A du = -A u_D with homogeneous constraints, u = du + u_D.
class Solver {
 public:
  virtual ~Solver() = default;
  // The active level's matrix-free operator. The constraints (hanging nodes and the Dirichlet
  // values, inhomogeneous) must outlive the solver.
  virtual void setup(const dealii::DoFHandler<dim>& dof_handler,
                     const dealii::Mapping<dim>& mapping,
                     const dealii::AffineConstraints<double>& constraints) = 0;
  // rhs = -A u_D, u_D the constraints' inhomogeneities (zero elsewhere).
  virtual void assemble_rhs() = 0;
  // Builds the multigrid hierarchy and runs CG. Writes du into the owned entries of `solution`
  // (same DoF numbering); the caller distributes the constraints (which adds u_D). Throws
  // demfem::SolverError when CG does not converge.
  virtual SolveReport solve(dealii::TrilinosWrappers::MPI::Vector& solution) = 0;
};

std::unique_ptr<Solver> make_solver(const Settings& settings);

}  // namespace demfem::fem::gmg
