// ML's spring solves spread over the ranks of MPI_COMM_WORLD (dem/ml_solver.h): run under
// mpirun on 2 and 3 ranks (tests/dem/CMakeLists.txt). Every rank must get the direct factor's
// answer, the same bits on every rank (the fixed-point iteration around the solves runs whole on
// every rank and must take the same steps there), and the static solver's fixed point must be
// the serial one to its tolerance.
#define OMPI_SKIP_MPICXX 1
#include <gtest/gtest.h>
#include <mpi.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <vector>

#include "dem/area_models.h"
#include "dem/measure.h"
#include "dem/ml_solver.h"
#include "dem/partition.h"
#include "dem/static_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

UcsModel small_model(const Packing& p, bool improved) {
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = improved;
  return make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.25, 2500}, o);
}

int world_size() {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return size;
}

// Whether `v` has the same bits on every rank.
bool same_on_every_rank(const Eigen::VectorXd& v) {
  Eigen::VectorXd root = v;
  MPI_Bcast(root.data(), int(root.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  int same = root == v ? 1 : 0, all = 0;
  MPI_Allreduce(&same, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

}  // namespace

TEST(SpringMlRanks, SolvesTheSpringsAcrossTheRanksLikeTheDirectFactor) {
  if (!MlSpringSolver::available()) GTEST_SKIP() << "built without Trilinos ML";
  const UcsModel model = small_model(staggered_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), false);
  const SpringSystem sys = spring_system(model, 1e-4);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(sys.lower.rows(), -1.0, 2.0).array().sin();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> direct(sys.lower);
  const Eigen::VectorXd exact = direct.solve(b);
  for (const bool morton : {false, true}) {
    MlOptions o;
    o.across_ranks = true;
    o.coarsest_unknowns = 60;  // a hierarchy of several levels on this small cube
    if (morton) o.sphere_rank = partition_spheres(model, world_size());
    const MlSpringSolver ml(sys.lower, sys.node_dof, sys.spheres, o);
    EXPECT_EQ(ml.ranks(), world_size());
    EXPECT_GE(ml.levels(), 2);
    Eigen::VectorXd x;
    const CgOutcome out = ml.solve(b, x, 1e-12, 300);
    ASSERT_TRUE(out.converged) << out.residual;
    EXPECT_LT((x - exact).norm() / exact.norm(), 1e-9);
    EXPECT_TRUE(same_on_every_rank(x));
  }
}

TEST(SpringMlRanks, RefusesAPartitionNamingAMissingRank) {
  if (!MlSpringSolver::available()) GTEST_SKIP() << "built without Trilinos ML";
  const UcsModel model = small_model(cartesian_packing({{0.04, 0.04, 0.04}}, 0.01, 0.01), false);
  const SpringSystem sys = spring_system(model, 1e-4);
  MlOptions o;
  o.across_ranks = true;
  o.sphere_rank.assign(std::size_t(sys.spheres), world_size());  // one past the last rank
  EXPECT_THROW(MlSpringSolver(sys.lower, sys.node_dof, sys.spheres, o), std::invalid_argument);
  o.sphere_rank.assign(std::size_t(sys.spheres) - 1, 0);  // a sphere short
  EXPECT_THROW(MlSpringSolver(sys.lower, sys.node_dof, sys.spheres, o), std::invalid_argument);
}

TEST(SpringMlRanks, TheStaticFixedPointIsTheSerialOne) {
  if (!MlSpringSolver::available()) GTEST_SKIP() << "built without Trilinos ML";
  const UcsModel model = small_model(staggered_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), true);
  StaticOptions serial;
  serial.spring_solver = SpringSolverKind::direct;
  const StaticResult a = run_ucs_static(model, serial);
  ASSERT_TRUE(a.converged) << a.failure;
  StaticOptions spread;
  spread.spring_solver = SpringSolverKind::ml;
  spread.ml.across_ranks = true;
  spread.ml.sphere_rank = partition_spheres(model, world_size());
  const StaticResult b = run_ucs_static(model, spread);
  ASSERT_TRUE(b.converged) << b.failure;
  EXPECT_EQ(b.ranks, world_size());
  EXPECT_EQ(a.ranks, 1);
  MeasureOptions mo;
  mo.strain = 1e-4;
  const UcsMeasurements ma = measure_ucs(model, a.state, mo), mb = measure_ucs(model, b.state, mo);
  EXPECT_NEAR(mb.E_macro, ma.E_macro, 1e-9 * ma.E_macro);
  EXPECT_NEAR(mb.nu_diagonal, ma.nu_diagonal, 1e-8 * ma.nu_diagonal);
  Eigen::VectorXd u(3 * long(b.state.u.size()));
  for (std::size_t i = 0; i < b.state.u.size(); ++i)
    u.segment<3>(3 * long(i)) << b.state.u[i].x, b.state.u[i].y, b.state.u[i].z;
  EXPECT_TRUE(same_on_every_rank(u));
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  // One report: the other ranks' listeners stay quiet (their failures still fail the exit code).
  if (rank != 0)
    delete ::testing::UnitTest::GetInstance()->listeners().Release(
        ::testing::UnitTest::GetInstance()->listeners().default_result_printer());
  const int failed = RUN_ALL_TESTS();
  int any = failed, all = 0;
  MPI_Allreduce(&any, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return all;
}
