// Times the FEM solve at about a million DoFs (Q1): setup (mesh, DoFs, constraints, sparsity or
// matrix-free operator), assembly (the right-hand side), solve (ML or multigrid setup + CG) and
// end to end, and prints one JSON line on rank 0.
//   mpirun -np 2 fem_bench [COARSE_CELLS_PER_AXIS=17] [REFINEMENTS=2] [DEGREE=1] [SOLVER_TOL=1e-8]
//   [SMOOTHED=0] [random|lattice] [auto|amg|gmg]
// The solver (fem.solver; default auto = gmg here) may stand anywhere among the arguments.
// The defaults give 68^3 cells, 985,527 DoFs. Bonded platens, no adaptivity: one solve of a
// non-trivial field (a frictionless scene would be solved on its coarse mesh).
#include <deal.II/base/mpi.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "fem/ucs_fem.h"

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  std::string solver = "auto";
  std::vector<char*> args;  // the positional arguments, the solver taken out
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (i > 0 && (a == "auto" || a == "amg" || a == "gmg"))
      solver = a;
    else
      args.push_back(argv[i]);
  }
  argc = static_cast<int>(args.size());
  argv = args.data();
  const int coarse = argc > 1 ? std::atoi(argv[1]) : 17;
  const int refinements = argc > 2 ? std::atoi(argv[2]) : 2;
  demfem::fem::FemParameters p;
  p.box = {1, 1, 1};
  p.E = 1e9;
  p.nu = 0.3;
  p.strain = 1e-3;
  p.bonded_platens = true;
  p.adaptive = false;
  p.degree = argc > 3 ? std::atoi(argv[3]) : 1;
  p.coarse_cells = {coarse, coarse, coarse};
  p.initial_refinement = refinements;
  p.solver_tolerance = argc > 4 ? std::atof(argv[4]) : 1e-8;
  p.write_mesh_solution = false;
  p.amg_smoothed_aggregation = argc > 5 && std::atoi(argv[5]) != 0;
  p.solver = solver;
  // A thousand sphere centres: random (as in a random packing) by default, or a 10^3 lattice,
  // whose centres at 0.25 and 0.75 lie on element faces; such points make deal.II 9.4's
  // RemotePointEvaluation look for all adjacent cells by a scan over every cell
  // (GridTools::find_cells_adjacent_to_vertex), which costs seconds at this size.
  const bool lattice = argc > 6 && std::string(argv[6]) == "lattice";
  std::vector<std::array<double, 3>> points;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> unit(0.02, 0.98);
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      for (int k = 0; k < 10; ++k)
        points.push_back(lattice
                             ? std::array<double, 3>{(i + 0.5) / 10, (j + 0.5) / 10, (k + 0.5) / 10}
                             : std::array<double, 3>{unit(rng), unit(rng), unit(rng)});
  const auto r = demfem::fem::solve_ucs(p, points, "");
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    std::printf(
        "{\"solver\": \"%s\", \"ranks\": %d, \"degree\": %d, \"dofs\": %lld, \"cells\": %lld, "
        "\"solver_tolerance\": "
        "%g, \"cg_iterations\": %d, \"setup_s\": %.3f, \"assembly_s\": %.3f, \"solve_s\": %.3f, "
        "\"amg_setup_s\": %.3f, \"postprocess_s\": %.3f, \"evaluation_s\": %.3f, \"total_s\": "
        "%.3f, \"dofs_per_s\": %.0f, \"cg_residual\": %.3g, \"E_macro\": %.15g, \"nu\": %.15g}\n",
        r.solver.c_str(), r.n_ranks, p.degree, r.dofs, r.cells, p.solver_tolerance, r.cg_iterations,
        r.setup_seconds, r.assembly_seconds, r.solve_seconds, r.amg_setup_seconds,
        r.postprocess_seconds, r.evaluation_seconds, r.wall_seconds, r.dofs / r.wall_seconds,
        r.cg_residual, r.E_macro, r.nu);
  return 0;
}
