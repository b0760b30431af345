// The static solver's two multigrid preconditioners on the same spring matrices: the hand-written
// smoothed aggregation (dem/multigrid.h) and Trilinos ML (dem/ml_solver.h), both inside the same
// CG (dem/pcg.h). One solver, one size a process, so that each peak memory is its own; the driver
// bench/spring_solvers.py alternates them. Prints one JSON object.
//
// Usage: bench_spring_solvers --side 40 --solver amg|ml [--solves 3] [--tolerance 1e-12]
//        [--galerkin-block-rows 65536]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include "dem/area_models.h"
#include "dem/bonds.h"
#include "dem/ml_solver.h"
#include "dem/multigrid.h"
#include "dem/packing.h"
#include "dem/static_solver.h"

using namespace demfem::dem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// VmRSS or VmHWM of this process, MiB.
double status_mib(const char* field) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(std::strlen(field) + 1)) / 1024.0;
  return -1;
}

// bench/scaling.py's scene: a staggered cube of `side` spheres a edge, d = 2 cm, α areas.
UcsModel staggered_cube(int side) {
  const double L = 0.02 * (side - 1);
  Packing p = staggered_packing(Box{{L, L, L}}, 0.02, 0.02);
  BondList b = find_bonds(p, 1e-6);
  std::vector<double> areas = bond_areas(p, b, AreaOptions{});
  return make_ucs_model(std::move(p), std::move(b), std::move(areas), Material{1e9, 0.2, 2500},
                        ModelOptions{});
}

}  // namespace

int main(int argc, char** argv) {
  int side = 20, solves = 3;
  double tolerance = 1e-12;
  std::string solver = "amg";
  MultigridOptions amg_options;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--side")
      side = std::stoi(v);
    else if (k == "--solver")
      solver = v;
    else if (k == "--solves")
      solves = std::stoi(v);
    else if (k == "--tolerance")
      tolerance = std::stod(v);
    else if (k == "--galerkin-block-rows")
      amg_options.galerkin_block_rows = std::stol(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (solver != "amg" && solver != "ml") {
    std::fprintf(stderr, "--solver: amg or ml, got %s\n", solver.c_str());
    return 2;
  }
  const UcsModel model = staggered_cube(side);
  std::unique_ptr<SpringSystem> sys = std::make_unique<SpringSystem>(spring_system(model, 1e-4));
  const long n = sys->lower.rows(), nonzeros = sys->lower.nonZeros();
  if (solver == "ml") {  // MPI's start (the app has it running already) is not the setup's
    Eigen::SparseMatrix<double> one(3, 3);
    one.setIdentity();
    MlSpringSolver(one, {0, 1, 2}, 1);
  }
  const double rss_before = status_mib("VmRSS:"), hwm_before = status_mib("VmHWM:");
  const auto setup_start = Clock::now();
  std::unique_ptr<MultigridSolver> amg;
  std::unique_ptr<MlSpringSolver> ml;
  if (solver == "amg")
    // With the node numbers, as the static solver builds it: the first level as 3×3 blocks.
    amg = std::make_unique<MultigridSolver>(std::move(sys->lower), sys->component, sys->node_dof,
                                            amg_options);
  else
    ml = std::make_unique<MlSpringSolver>(std::move(sys->lower), sys->node_dof, sys->spheres);
  const double setup = seconds_since(setup_start);
  const double rss_setup = status_mib("VmRSS:");
  // A smooth load and a rough one: the platen-like and the residual-like right-hand sides.
  double solve = 0, worst = 0, checksum = 0;
  long iterations = 0;
  bool converged = true;
  for (int s = 0; s < solves; ++s) {
    Eigen::VectorXd b(n), x;
    for (long k = 0; k < n; ++k) b(k) = std::sin(0.3 + (s + 1) * 2.1 * double(k) / (s ? 1.0 : n));
    const auto t = Clock::now();
    const CgOutcome o = amg ? amg->solve(b, x, tolerance, 1000) : ml->solve(b, x, tolerance, 1000);
    solve += seconds_since(t);
    iterations += o.iterations;
    converged = converged && o.converged;
    worst = std::max(worst, o.residual);
    checksum += x.sum();
  }
  std::printf(
      "{\"side\": %d, \"spheres\": %ld, \"unknowns\": %ld, \"lower_nonzeros\": %ld, "
      "\"solver\": \"%s\", \"levels\": %d, \"complexity\": %.4f, \"setup_s\": %.4f, "
      "\"solve_s\": %.4f, \"iterations\": %.2f, \"converged\": %s, \"residual\": %.3g, "
      "\"checksum\": %.12g, \"rss_model_mib\": %.1f, \"hwm_model_mib\": %.1f, "
      "\"rss_setup_mib\": %.1f, \"hwm_mib\": %.1f}\n",
      side, long(model.spheres()), n, nonzeros, solver.c_str(), amg ? amg->levels() : ml->levels(),
      amg ? amg->operator_complexity() : ml->operator_complexity(), setup, solve / solves,
      double(iterations) / solves, converged ? "true" : "false", worst, checksum, rss_before,
      hwm_before, rss_setup, status_mib("VmHWM:"));
  return 0;  // a solve short of the tolerance is reported ("converged", "residual"), not fatal
}
