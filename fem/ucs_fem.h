// The continuum reference: a deal.II linear-elastic model of the specimen box under the same
// uniaxial compression (UCS) load as the DEM, evaluated at the sphere centres.
//
// This header is the whole interface the rest of demfem sees; it deliberately includes no deal.II
// header so that apps/ and compare/ compile without deal.II's (slow) headers. Everything deal.II
// lives in ucs_fem.cc.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace demfem::fem {

struct FemParameters {
  std::array<double, 3> box{1.0, 1.0, 1.0};  // specimen [0,Lx]x[0,Ly]x[0,Lz], metres
  double E = 1.0;                            // Young's modulus, Pa
  double nu = 0.25;                          // Poisson's ratio, -
  double strain = 1e-3;                      // imposed compressive strain (positive = shortening)
  bool bonded_platens = false;  // false: x,y free on the platens; true: x,y fixed on the platens
  int degree = 1;               // 1 = Q1, 2 = Q2
  int initial_refinement = 1;   // global refinements of the coarse box mesh
  bool adaptive = true;         // bonded platens: refine from the Kelly estimate until converged
  double tolerance = 1e-3;      // relative change of E_macro and of u at the points that stops
  int max_cycles = 8;           // cap on adaptive refinement cycles (after the first solve)
  bool octant = false;          // model one octant with symmetry conditions
  double solver_tolerance = 1e-12;  // relative CG residual
  int solver_max_iterations = 2000;
  // Coarse cells per axis before the global refinements; 0 = automatic (near-cubic cells, an even
  // count on x and y so that the centre axis carries mesh vertices for the rollers).
  std::array<int, 3> coarse_cells{0, 0, 0};
  double refine_fraction = 0.3;           // fraction of cells (by count) refined per adaptive cycle
  long long max_dofs = 4'000'000;         // adaptivity stops (not converged) before exceeding this
  bool write_mesh_solution = true;        // fem_mesh.h5 + fem_mesh.xdmf when output_dir is given
  bool verbose = false;                   // one line per cycle on rank 0 (stdout)
  bool amg_smoothed_aggregation = false;  // ML smoothed (true) or plain (false) aggregation
  // "amg": assembled Trilinos matrix, CG + ML AMG (every scene). "gmg": matrix-free geometric
  // multigrid, CG + V-cycle (uniform meshes whose Dirichlet conditions are whole faces: bonded
  // platens without adaptivity, or the octant). "auto": gmg where it applies, else amg.
  std::string solver = "auto";
  // Raised by a SIGINT/SIGTERM handler (null: never): the solve ends with
  // demfem::InterruptedError between CG iterations and between refinement cycles.
  const volatile int* stop = nullptr;
  // Called on every rank at every CG iteration (its number) just before the stop flag is read:
  // the hook through which tests raise the flag at a chosen iteration (tests/fem, Interrupt.*).
  std::function<void(unsigned int)> on_cg_iteration;
};

struct ConvergenceRow {
  int cycle = 0;
  long long dofs = 0, cells = 0;
  double E_macro = 0, nu = 0;
  double E_change = 0;       // |E_k - E_{k-1}| / |E_k| (0 on the first cycle)
  double field_change = 0;   // ||u_k - u_{k-1}||_2 / ||u_k||_2 over the points (0 on the first)
  double stress_change = 0;  // same for the stress at the points (reported, not a criterion)
  int cg_iterations = 0;
  double seconds = 0;  // wall time of the cycle
};

struct FemResult {
  double E_macro = 0;  // 2 U / (strain^2 V) = platen force / (Lx Ly) / strain, Pa
  double nu = 0;       // mean lateral strain of the side faces / imposed strain
  long long dofs = 0, cells = 0;
  int refinements = 0;  // adaptive cycles after the first solve
  double wall_seconds = 0;
  bool converged = false;  // the adaptivity tolerance was met (or the exact uniform scene)
  std::vector<ConvergenceRow> convergence;
  // At the points, in the order given, on every rank. strain and stress are full 3x3 tensors,
  // row-major; stress is tension-positive.
  std::vector<std::array<double, 3>> displacement;
  std::vector<std::array<double, 9>> strain, stress;
  // Timings summed over cycles (seconds, between barriers: the slowest rank's).
  double setup_seconds = 0, assembly_seconds = 0, solve_seconds = 0, output_seconds = 0;
  double amg_setup_seconds = 0;    // part of solve_seconds
  double postprocess_seconds = 0;  // E_macro, nu (energy and face integrals)
  double evaluation_seconds = 0;   // locating the points and evaluating the field there
  int cg_iterations = 0;           // of the last solve
  double cg_residual = 0;          // final relative residual of the last solve
  int n_ranks = 1;
  std::string solver;  // the one that ran: "amg" or "gmg"
};

// Solves the UCS problem and evaluates the field at `points` (given identically on every rank,
// inside the box). Collective over MPI_COMM_WORLD, which the caller must have initialised (with
// deal.II's Utilities::MPI::MPI_InitFinalize, so that p4est is set up too).
// Writes output_dir/fem.h5 and (write_mesh_solution) fem_mesh.h5 + fem_mesh.xdmf atomically;
// an empty output_dir writes nothing. Throws demfem::SolverError when CG does not converge,
// demfem::InputError for inconsistent parameters, demfem::FileError for points outside the box.
FemResult solve_ucs(const FemParameters& parameters,
                    const std::vector<std::array<double, 3>>& points,
                    const std::string& output_dir);

// Validates the scene's `fem` section (see docs/fem.md) and merges it with the specimen and load,
// which come from the rest of the scene. Unknown keys and bad values throw
// demfem::InputError("fem.<key>", ...), with the nearest valid key suggested for a misspelling.
FemParameters fem_parameters_from_json(const nlohmann::json& fem_section, std::array<double, 3> box,
                                       double E, double nu, double strain, bool bonded_platens);

// Checks the physical inputs and the options against each other; throws demfem::InputError.
void validate(const FemParameters& parameters);

// Whether the matrix-free multigrid solver supports the scene: a uniform mesh (no adaptivity) and
// no single pinned DoFs (the full model's frictionless rollers).
bool gmg_applicable(const FemParameters& parameters);

// The solver that `parameters.solver` selects: "amg" or "gmg" ("auto" resolved).
std::string resolved_solver(const FemParameters& parameters);

// The exact frictionless solution (method notes §8) with this solver's roller convention:
// u = (nu e (x - Lx/2), nu e (y - Ly/2), -e z).
std::array<double, 3> analytic_frictionless_displacement(const FemParameters& parameters,
                                                         const std::array<double, 3>& point);

}  // namespace demfem::fem
