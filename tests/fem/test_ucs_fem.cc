// The solver against what is known exactly: the uniform frictionless field (patch test), the
// boundary conditions where they are imposed, the octant's symmetry, the error paths. Every test
// is collective and also runs on two ranks (ctest fem_tests_two_ranks).
#include <gtest/gtest.h>
#include <mpi.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "common/errors.h"
#include "common/h5file.h"
#include "fem/ucs_fem.h"

namespace {

using demfem::fem::FemParameters;
using demfem::fem::FemResult;
using demfem::fem::solve_ucs;
using Points = std::vector<std::array<double, 3>>;

FemParameters frictionless(int degree, std::array<double, 3> box = {1, 1, 1}) {
  FemParameters p;
  p.box = box;
  p.E = 7e10;
  p.nu = 0.27;
  p.strain = 1e-3;
  p.degree = degree;
  p.initial_refinement = 1;
  return p;
}

// Random points inside the box plus the awkward ones: corners, a face centre, mesh vertices.
Points test_points(const std::array<double, 3>& box, int n = 40) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  Points points;
  for (int i = 0; i < n; ++i)
    points.push_back({unit(rng) * box[0], unit(rng) * box[1], unit(rng) * box[2]});
  points.push_back({0, 0, 0});
  points.push_back({box[0], box[1], box[2]});
  points.push_back({0.5 * box[0], 0.5 * box[1], 0.5 * box[2]});
  points.push_back({0.25 * box[0], 0.5 * box[1], box[2]});
  return points;
}

double max_relative_error(const FemParameters& p, const Points& points, const FemResult& r) {
  double scale = 0, error = 0;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const auto exact = demfem::fem::analytic_frictionless_displacement(p, points[k]);
    for (int d = 0; d < 3; ++d) {
      scale = std::max(scale, std::abs(exact[d]));
      error = std::max(error, std::abs(r.displacement[k][d] - exact[d]));
    }
  }
  return error / scale;
}

void expect_uniform_field(const FemParameters& p, const Points& points, const FemResult& r) {
  ASSERT_EQ(r.displacement.size(), points.size());
  EXPECT_LT(max_relative_error(p, points, r), 1e-10);
  EXPECT_NEAR(r.E_macro / p.E, 1.0, 1e-10);
  EXPECT_NEAR(r.nu / p.nu, 1.0, 1e-10);
  const double e = p.strain;
  const double strain[9] = {p.nu * e, 0, 0, 0, p.nu * e, 0, 0, 0, -e};
  for (std::size_t k = 0; k < points.size(); ++k)
    for (int c = 0; c < 9; ++c) {
      EXPECT_NEAR(r.strain[k][c], strain[c], 1e-10 * e) << "point " << k << " component " << c;
      const double sigma = c == 8 ? -p.E * e : 0.0;  // tension-positive: compression is negative
      EXPECT_NEAR(r.stress[k][c], sigma, 1e-10 * p.E * e) << "point " << k << " component " << c;
    }
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.refinements, 0);
}

TEST(PatchTest, FrictionlessQ1IsExact) {
  const auto p = frictionless(1);
  const auto points = test_points(p.box);
  expect_uniform_field(p, points, solve_ucs(p, points, ""));
}

TEST(PatchTest, FrictionlessQ2IsExact) {
  const auto p = frictionless(2);
  const auto points = test_points(p.box);
  expect_uniform_field(p, points, solve_ucs(p, points, ""));
}

TEST(PatchTest, NonCubicBoxOnCoarsestMesh) {
  auto p = frictionless(1, {0.02, 0.03, 0.05});
  p.initial_refinement = 0;  // 2 x 4 x 6 coarse cells: the centre axis has vertices
  const auto points = test_points(p.box);
  const auto r = solve_ucs(p, points, "");
  expect_uniform_field(p, points, r);
  EXPECT_EQ(r.cells, 2 * 4 * 6);
}

TEST(PatchTest, OctantFrictionlessIsExact) {
  auto p = frictionless(2, {1, 1, 2});
  p.octant = true;
  const auto points = test_points(p.box);
  expect_uniform_field(p, points, solve_ucs(p, points, ""));
}

TEST(BoundaryConditions, BondedPlatensHoldTheFaces) {
  auto p = frictionless(1);
  p.bonded_platens = true;
  p.adaptive = false;
  p.initial_refinement = 2;
  const Points points = {{0.3, 0.7, 0.0}, {1.0, 0.2, 0.0}, {0.6, 0.1, 1.0},
                         {0.0, 1.0, 1.0}, {0.0, 0.5, 0.5}, {1.0, 0.5, 0.5}};
  const auto r = solve_ucs(p, points, "");
  const double top = -p.strain * p.box[2];
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.displacement[k][0], 0, 1e-14);
    EXPECT_NEAR(r.displacement[k][1], 0, 1e-14);
    EXPECT_NEAR(r.displacement[k][2], k < 2 ? 0.0 : top, 1e-14);
  }
  // Barrelling: the side faces move out (x- face to -x, x+ face to +x), symmetric about the axis.
  EXPECT_LT(r.displacement[4][0], 0);
  EXPECT_NEAR(r.displacement[5][0], -r.displacement[4][0], 1e-12);
  // Bonded platens stiffen the specimen and restrain its lateral strain.
  EXPECT_GT(r.E_macro, p.E);
  EXPECT_GT(r.nu, 0);
  EXPECT_LT(r.nu, p.nu);
  EXPECT_FALSE(r.converged);  // a single, non-adaptive solve does not claim convergence
}

TEST(BoundaryConditions, FrictionlessRollersFixTheCentreAxis) {
  const auto p = frictionless(1);
  const Points points = {{0.5, 0.5, 0.0}, {0.5, 0.5, 1.0}, {0.5, 1.0, 0.0}, {0.5, 0.5, 0.37}};
  const auto r = solve_ucs(p, points, "");
  for (const int k : {0, 1, 3}) {  // on the axis
    EXPECT_NEAR(r.displacement[k][0], 0, 1e-14);
    EXPECT_NEAR(r.displacement[k][1], 0, 1e-14);
  }
  EXPECT_NEAR(r.displacement[2][0], 0, 1e-14);  // the roller on the edge midpoint
  EXPECT_NEAR(r.displacement[1][2], -p.strain, 1e-14);
  EXPECT_NEAR(r.displacement[2][1], 0.5 * p.nu * p.strain, 1e-13);  // free to slide in y
}

TEST(Octant, BondedAgreesWithFullModel) {
  auto p = frictionless(1, {1, 1, 1.5});
  p.bonded_platens = true;
  p.adaptive = false;
  p.initial_refinement = 2;
  p.solver_tolerance = 1e-12;
  const Points points = test_points(p.box, 30);
  const auto full = solve_ucs(p, points, "");
  p.octant = true;
  const auto octant = solve_ucs(p, points, "");
  EXPECT_EQ(full.cells, 8 * octant.cells);
  EXPECT_NEAR(octant.E_macro / full.E_macro, 1.0, 1e-9);
  EXPECT_NEAR(octant.nu / full.nu, 1.0, 1e-8);
  for (std::size_t k = 0; k < points.size(); ++k)
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(octant.displacement[k][d], full.displacement[k][d], 1e-9 * p.strain);
  for (std::size_t k = 0; k < points.size(); ++k)
    for (int c = 0; c < 9; ++c)
      EXPECT_NEAR(octant.stress[k][c], full.stress[k][c], 1e-7 * p.E * p.strain);
}

// The matrix-free multigrid solver against AMG on the assembled matrix, same mesh: both solve
// the same discrete problem, so they agree to the solver tolerance.
void expect_solvers_agree(FemParameters p, const Points& points) {
  p.solver_tolerance = 1e-12;
  p.solver = "amg";
  const auto amg = solve_ucs(p, points, "");
  p.solver = "gmg";
  const auto gmg = solve_ucs(p, points, "");
  EXPECT_EQ(amg.solver, "amg");
  EXPECT_EQ(gmg.solver, "gmg");
  EXPECT_EQ(amg.dofs, gmg.dofs);
  EXPECT_GT(gmg.cg_iterations, 0);
  EXPECT_LE(gmg.cg_residual, 1e-12);
  EXPECT_NEAR(gmg.E_macro / amg.E_macro, 1.0, 1e-10);
  EXPECT_NEAR(gmg.nu / amg.nu, 1.0, 1e-9);
  ASSERT_EQ(gmg.displacement.size(), points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(gmg.displacement[k][d], amg.displacement[k][d], 1e-10 * p.strain * p.box[2])
          << "point " << k;
    for (int c = 0; c < 9; ++c)
      EXPECT_NEAR(gmg.stress[k][c], amg.stress[k][c], 1e-8 * p.E * p.strain) << "point " << k;
  }
}

TEST(Multigrid, AgreesWithAmgBondedQ1) {
  auto p = frictionless(1, {1, 1, 1.5});
  p.bonded_platens = true;
  p.adaptive = false;
  p.initial_refinement = 2;  // 8 x 8 x 12 cells: three multigrid levels
  expect_solvers_agree(p, test_points(p.box, 30));
}

TEST(Multigrid, AgreesWithAmgBondedOctantQ2) {
  auto p = frictionless(2, {1, 1, 1.5});
  p.bonded_platens = true;
  p.adaptive = false;
  p.octant = true;
  p.initial_refinement = 2;
  expect_solvers_agree(p, test_points(p.box, 30));
}

TEST(Multigrid, IsTheDefaultWhereItApplies) {
  auto p = frictionless(1);
  EXPECT_EQ(demfem::fem::resolved_solver(p), "amg");  // rollers
  p.octant = true;
  EXPECT_EQ(demfem::fem::resolved_solver(p), "gmg");
  p.octant = false;
  p.bonded_platens = true;
  EXPECT_EQ(demfem::fem::resolved_solver(p), "amg");  // adaptive
  p.adaptive = false;
  EXPECT_EQ(demfem::fem::resolved_solver(p), "gmg");
  p.solver = "amg";
  EXPECT_EQ(demfem::fem::resolved_solver(p), "amg");
  // The frictionless octant is the patch test again, now through multigrid.
  p = frictionless(1, {1, 1, 2});
  p.octant = true;
  const auto points = test_points(p.box);
  const auto r = solve_ucs(p, points, "");
  EXPECT_EQ(r.solver, "gmg");
  expect_uniform_field(p, points, r);
}

TEST(Multigrid, RefusedWhereItDoesNotApply) {
  auto expect_refused = [](const FemParameters& p, const std::string& word) {
    try {
      solve_ucs(p, {}, "");
      FAIL() << "expected InputError";
    } catch (const demfem::InputError& e) {
      EXPECT_EQ(e.key, "fem.solver");
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
  };
  auto p = frictionless(1);
  p.solver = "gmg";
  expect_refused(p, "frictionless");
  p.bonded_platens = true;  // adaptive by default
  expect_refused(p, "adaptive");
}

TEST(Multigrid, SolverFailureNamesTheResidual) {
  auto p = frictionless(1);
  p.bonded_platens = true;
  p.adaptive = false;
  p.initial_refinement = 2;
  p.solver = "gmg";
  p.solver_max_iterations = 1;
  try {
    solve_ucs(p, test_points(p.box, 3), "");
    FAIL() << "expected SolverError";
  } catch (const demfem::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("relative residual"), std::string::npos) << e.what();
  }
}

TEST(Adaptive, BondedPlatensConverge) {
  auto p = frictionless(1);
  p.bonded_platens = true;
  p.initial_refinement = 1;
  p.tolerance = 2e-2;
  p.octant = true;
  const Points points = test_points(p.box, 20);
  const auto r = solve_ucs(p, points, "");
  EXPECT_TRUE(r.converged);
  ASSERT_GE(r.convergence.size(), 2u);
  EXPECT_EQ(r.refinements + 1, static_cast<int>(r.convergence.size()));
  EXPECT_LT(r.convergence.back().E_change, p.tolerance);
  EXPECT_LT(r.convergence.back().field_change, p.tolerance);
  for (std::size_t c = 1; c < r.convergence.size(); ++c)
    EXPECT_GT(r.convergence[c].dofs, r.convergence[c - 1].dofs);
  // Energy convergence from above: the stiffness decreases monotonically with refinement.
  for (std::size_t c = 1; c < r.convergence.size(); ++c)
    EXPECT_LE(r.convergence[c].E_macro, r.convergence[c - 1].E_macro * (1 + 1e-12));
}

TEST(Errors, SolverFailureNamesTheResidual) {
  auto p = frictionless(1);
  p.initial_refinement = 3;  // big enough that the AMG coarse solve is not already exact
  p.solver_max_iterations = 2;
  try {
    solve_ucs(p, test_points(p.box, 3), "");
    FAIL() << "expected SolverError";
  } catch (const demfem::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("relative residual"), std::string::npos) << e.what();
  }
}

TEST(Errors, PointOutsideTheBox) {
  const auto p = frictionless(1);
  EXPECT_THROW(solve_ucs(p, {{0.5, 0.5, 0.5}, {0.5, 1.5, 0.5}}, ""), demfem::FileError);
}

TEST(Errors, BadParametersAreInputErrors) {
  auto p = frictionless(1);
  p.nu = 0.5;
  EXPECT_THROW(solve_ucs(p, {}, ""), demfem::InputError);
  p = frictionless(1);
  p.coarse_cells = {3, 3, 3};
  p.initial_refinement = 0;
  EXPECT_THROW(solve_ucs(p, {}, ""), demfem::InputError);
}

TEST(Output, FilesAreCompleteAndAtomic) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  // One directory for all ranks: the name must not depend on the rank or pid.
  const std::string dir = ::testing::TempDir() + "demfem_fem_output_np" + std::to_string(size);
  if (rank == 0) {
    ::mkdir(dir.c_str(), 0755);
    for (const char* f : {"/fem.h5", "/fem_mesh.h5", "/fem_mesh.xdmf"})
      std::remove((dir + f).c_str());
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const auto p = frictionless(2);
  const auto points = test_points(p.box, 5);
  const auto r = solve_ucs(p, points, dir);
  if (rank == 0) {
    demfem::h5::File file(dir + "/fem.h5", demfem::h5::File::Mode::read);
    const std::uint64_t n = points.size();
    EXPECT_EQ(file.shape("/points/position"), (std::vector<std::uint64_t>{n, 3}));
    EXPECT_EQ(file.shape("/points/displacement"), (std::vector<std::uint64_t>{n, 3}));
    EXPECT_EQ(file.shape("/points/strain"), (std::vector<std::uint64_t>{n, 9}));
    EXPECT_EQ(file.shape("/points/stress"), (std::vector<std::uint64_t>{n, 9}));
    const auto u = file.read_doubles("/points/displacement");
    EXPECT_DOUBLE_EQ(u[3 * 2 + 2], r.displacement[2][2]);
    const auto s = file.read_doubles("/points/stress");
    EXPECT_DOUBLE_EQ(s[8], r.stress[0][8]);
    EXPECT_NEAR(file.read_attribute_doubles("/", "E_macro")[0], r.E_macro, 0);
    EXPECT_TRUE(std::ifstream(dir + "/fem_mesh.h5").good());
    std::ifstream xdmf(dir + "/fem_mesh.xdmf");
    const std::string text((std::istreambuf_iterator<char>(xdmf)), {});
    EXPECT_NE(text.find("fem_mesh.h5:"), std::string::npos);  // refers to the final name
    EXPECT_EQ(text.find(".tmp."), std::string::npos);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

// SIGINT / SIGTERM in the FEM (fem/stop_control.h): the flag a signal handler raises, raised here
// at a chosen CG iteration through the iteration hook. Every rank raises it at the same
// iteration, as the reduction in throw_if_stopped makes them agree in a real run.
volatile int stop_flag = 0;

// An empty directory for this test, the same on every rank.
std::string fresh_directory(const std::string& name) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string dir = ::testing::TempDir() + name + "_np" + std::to_string(size);
  if (rank == 0) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return dir;
}

// Runs the solve with the flag raised at CG iteration `iteration` of solve number `solve`
// (counted from 0); expects InterruptedError saying `where` and nothing written into the output
// directory. Returns how many CG iterations the hook saw.
unsigned int expect_interrupted(FemParameters p, int solve, unsigned int iteration,
                                const std::string& where, const std::string& name) {
  const std::string dir = fresh_directory(name);
  stop_flag = 0;
  int solves = -1;
  unsigned int seen = 0;
  p.stop = &stop_flag;
  p.on_cg_iteration = [&](unsigned int step) {
    ++seen;
    if (step == 0) ++solves;
    if (solves == solve && step == iteration) stop_flag = 1;
  };
  try {
    solve_ucs(p, test_points(p.box, 10), dir);
    ADD_FAILURE() << "expected InterruptedError (" << name << ")";
  } catch (const demfem::InterruptedError& e) {
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
  }
  EXPECT_EQ(solves, solve) << "no solve after the flag was raised";
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << dir << " holds files of an interrupted solve";
  MPI_Barrier(MPI_COMM_WORLD);
  stop_flag = 0;
  return seen;
}

TEST(Interrupt, StopsInsideTheAmgCg) {
  auto p = frictionless(1);
  p.initial_refinement = 3;  // several CG iterations (Errors.SolverFailureNamesTheResidual)
  p.solver = "amg";
  // Raised at iteration 2: the check of that same iteration ends the solve.
  EXPECT_EQ(expect_interrupted(p, 0, 2, "during a CG solve", "demfem_fem_stop_amg"), 3u);
}

TEST(Interrupt, StopsInsideTheMultigridCg) {
  auto p = frictionless(1);
  p.bonded_platens = true;
  p.adaptive = false;
  p.initial_refinement = 2;
  p.solver = "gmg";
  EXPECT_EQ(expect_interrupted(p, 0, 1, "during a CG solve", "demfem_fem_stop_gmg"), 2u);
}

TEST(Interrupt, StopsInAnAdaptiveCycleAfterTheFirst) {
  auto p = frictionless(1);
  p.bonded_platens = true;
  p.initial_refinement = 1;
  p.tolerance = 1e-6;  // would refine several cycles
  p.octant = true;
  p.solver = "amg";
  expect_interrupted(p, 1, 1, "during a CG solve", "demfem_fem_stop_cycle");
}

TEST(Interrupt, AFlagRaisedBeforeTheSolveStopsBeforeAnyCycle) {
  const std::string dir = fresh_directory("demfem_fem_stop_before");
  auto p = frictionless(1);
  stop_flag = 1;
  p.stop = &stop_flag;
  unsigned int iterations = 0;
  p.on_cg_iteration = [&](unsigned int) { ++iterations; };
  try {
    solve_ucs(p, test_points(p.box, 3), dir);
    ADD_FAILURE() << "expected InterruptedError";
  } catch (const demfem::InterruptedError& e) {
    EXPECT_NE(std::string(e.what()).find("between refinement cycles"), std::string::npos)
        << e.what();
  }
  stop_flag = 0;
  EXPECT_EQ(iterations, 0u);
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  MPI_Barrier(MPI_COMM_WORLD);
}

TEST(Interrupt, TheHookSeesEveryIterationOfAnUninterruptedSolve) {
  // The same flag, never raised: the solve ends normally and writes its files, and the hook has
  // counted at least the iterations CG reports (the checks include iteration 0).
  const std::string dir = fresh_directory("demfem_fem_stop_never");
  auto p = frictionless(1);
  p.initial_refinement = 3;
  stop_flag = 0;
  p.stop = &stop_flag;
  unsigned int iterations = 0;
  p.on_cg_iteration = [&](unsigned int) { ++iterations; };
  const auto r = solve_ucs(p, test_points(p.box, 3), dir);
  EXPECT_GE(iterations, static_cast<unsigned int>(r.cg_iterations));
  EXPECT_GT(r.cg_iterations, 2);  // so that StopsInsideTheAmgCg stops a solve before its end
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/fem.h5"));
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
