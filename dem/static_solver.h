// Static solver of the UCS test: the small-strain equilibrium of the bond network, solved
// directly instead of by damped dynamics.
//
// The improved law feeds the previous step's sphere stress back into the bond forces (Eqs. 6,
// 18). The paper's Section 3.2 says how an implicit scheme treats it: "step refers to the current
// time step and the term is updated iteratively". One such update is the map
//   u⁺ solves K u⁺ = f(σ, u)   (springs implicit, Poisson and shear terms from σ and u)
//   σ⁺ = Eq. 10 of the forces at u⁺
// whose fixed point is the explicit run's converged state. Iterating it plainly converges only
// when its gain (spectral radius) is below 1, the very condition the explicit scheme needs
// (method notes §6). We solve the fixed point with restarted GMRES instead, which needs only that
// the fixed point exist (1 not an eigenvalue), and report the map's gain, estimated by power
// iteration, to say whether the lagged (explicit) scheme could have reached it.
#pragma once

#include <complex>
#include <string>
#include <vector>

#include "dem/explicit_solver.h"
#include "dem/ml_solver.h"
#include "dem/multigrid.h"
#include "dem/ucs_model.h"

namespace demfem::dem {

// How K u = f is solved: a Cholesky factor (exact, paid once, ~N^2 flops on a 3D network) or
// multigrid-preconditioned CG (~N per solve, to a tolerance). `automatic` takes the factor up to
// `multigrid_above_unknowns` free displacements. `ml`: the same CG preconditioned by Trilinos
// ML's smoothed aggregation (dem/ml_solver.h; refused in a build without Trilinos), which alone
// can spread over MPI ranks (MlOptions::across_ranks; then also `automatic`'s large choice).
enum class SpringSolverKind { automatic, direct, multigrid, ml };
// When the feedback gain is estimated (each power iteration is one sparse solve): `automatic`
// whenever the solves are cheap (the direct factor) and whenever GMRES fails, to say why.
enum class GainEstimate { automatic, always, never };

// The Krylov solver of the fixed point. `flexible`: flexible GMRES on the equilibrium
// equations, preconditioned by a spring solve stopped at `preconditioner_tolerance`, the answer
// judged by the fixed-point residual. `fixed_point`: GMRES on the fixed-point map itself, every
// spring solve converged. `automatic` (default): flexible with an iterative spring solver,
// where converged solves were the whole cost; fixed_point with the factor, whose solves are
// exact and cheap (the flexible one took 47 iterations against 43 on the random exact-cell
// cube).
enum class StaticKrylov { automatic, flexible, fixed_point };

struct StaticOptions {
  double strain = 1e-4;       // imposed compressive strain ε_z (shortening positive)
  double tolerance = 1e-10;   // GMRES: relative residual of the fixed-point equations
  int max_iterations = 2000;  // GMRES iterations in all (each one costs one sparse solve)
  // Krylov vectors kept between restarts; 0: 60 for the fixed-point GMRES, 20 for the flexible
  // one, whose vectors are a third larger (12 numbers a sphere against 9) and which took the
  // same 34 iterations at 20 as at 60 on the 123k-sphere staggered cube (71 at 10).
  int restart = 0;
  StaticKrylov krylov = StaticKrylov::automatic;
  double preconditioner_tolerance = 1e-1;  // flexible: the spring solves' relative tolerance
  // flexible: its Krylov vectors v_k and z_k kept in single precision (half the 2 GB they take
  // at 10^6 spheres). z_k is rounded before A is applied to it, so it is exactly the
  // preconditioned vector; only v_k's rounding perturbs the Arnoldi relation, at 6e-8 of each
  // restart cycle's residual, far below the residual a cycle ends at. The answer is judged as
  // always, by the fixed-point residual recomputed in double.
  bool single_precision_basis = true;
  int gain_iterations = 40;  // power iterations for the gain estimate at most
  GainEstimate gain = GainEstimate::automatic;
  // > 0: the leading eigenvalues of the lagged update (its linear part), by Arnoldi.
  int spectrum = 0;
  SpringSolverKind spring_solver = SpringSolverKind::automatic;
  long multigrid_above_unknowns = 50'000;
  MultigridOptions multigrid;
  MlOptions ml;
};

struct StaticResult {
  DemState state;  // the fixed point, in the fields the explicit solver fills
  bool converged = false;
  int iterations = 0;         // GMRES iterations
  double residual = 0;        // final relative residual
  double feedback_gain = -1;  // spectral radius estimate of the lagged update (−1: not run)
  bool feedback_gain_converged = false;
  // The leading eigenvalues of the lagged update's linear part L (StaticOptions::spectrum), by
  // decreasing modulus, with their relative residuals. The fixed point (I − L) x = b exists and
  // is unique unless 1 is an eigenvalue; the lagged iteration reaches it only if every |λ| < 1.
  std::vector<std::complex<double>> spectrum;
  std::vector<double> spectrum_residual;
  bool spectrum_converged = false;
  double spectrum_seconds = 0;
  double unbalanced_ratio = 0;  // of the final state, as the explicit solver defines it
  long equations = 0;           // unknowns of the fixed point: free displacements + 6 N stresses
  long matrix_nonzeros = 0;     // of the spring stiffness matrix (lower triangle)
  double factor_nonzeros = 0, factor_flops = 0;  // of its Cholesky factor (CHOLMOD; 0 otherwise)
  std::string spring_solver;                     // "direct", "multigrid" or "ml"
  int ranks = 1;  // the MPI ranks the spring solves ran on (ML across ranks; otherwise 1)
  int multigrid_levels = 0;                   // of either multigrid (hand-written or ML)
  double multigrid_complexity = 0;            // Σ level nonzeros / nonzeros of K
  long spring_solves = 0, cg_iterations = 0;  // multigrid: CG iterations over all solves
  // factor_seconds: the spring solver's setup (the factor, or the multigrid hierarchy).
  double factor_seconds = 0, solve_seconds = 0, gain_seconds = 0, wall_seconds = 0;
  std::string failure;  // why it did not converge, empty if it did
};

// The static solver's spring stiffness K (lower triangle on the free displacements) with the
// numberings the two multigrids read: for the spring solvers' benchmark (bench/dem).
struct SpringSystem {
  Eigen::SparseMatrix<double> lower;
  std::vector<int> component;  // displacement component of each free unknown (hand-written AMG)
  std::vector<long> node_dof;  // 3 × sphere + component of each free unknown (ML)
  long spheres = 0;
};
SpringSystem spring_system(const UcsModel& model, double strain);

// Throws std::invalid_argument for models it cannot solve (rotational DOFs, a singular spring
// network: a sphere or a cluster held by nothing).
StaticResult run_ucs_static(const UcsModel& model, const StaticOptions& options);

}  // namespace demfem::dem
