// The smoothed-aggregation multigrid preconditioner of the static solver: against a direct
// solve, thread-count independence, refusals; and the static solver run through it.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>

#include "dem/area_models.h"
#include "dem/explicit_solver.h"
#include "dem/measure.h"
#include "dem/multigrid.h"
#include "dem/random_packing.h"
#include "dem/static_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

// Springs of a cartesian n^3 lattice: component c's stiffness is kn along axis c, kt across
// (the cartesian packing's decoupled blocks), anchored on the z = 0 and z = n-1 planes.
Eigen::SparseMatrix<double> lattice_springs(int n, std::vector<int>& component) {
  const double kn = 1.0, kt = 0.42;
  auto id = [n](int c, int i, int j, int k) { return ((c * n + k) * n + j) * n + i; };
  std::vector<Eigen::Triplet<double>> t;
  component.assign(3 * n * n * n, 0);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int a = id(c, i, j, k);
          component[a] = c;
          const double w[3] = {c == 0 ? kn : kt, c == 1 ? kn : kt, c == 2 ? kn : kt};
          const int next[3] = {i + 1 < n ? id(c, i + 1, j, k) : -1,
                               j + 1 < n ? id(c, i, j + 1, k) : -1,
                               k + 1 < n ? id(c, i, j, k + 1) : -1};
          const int coordinate[3] = {i, j, k};
          double diagonal = (k == 0 || k == n - 1) ? w[2] : 0.0;  // the platen anchors
          for (int axis = 0; axis < 3; ++axis) {
            if (next[axis] >= 0) t.emplace_back(next[axis], a, -w[axis]);
            diagonal += w[axis] * ((coordinate[axis] > 0) + (coordinate[axis] + 1 < n));
          }
          t.emplace_back(a, a, diagonal);
        }
  Eigen::SparseMatrix<double> K(3 * n * n * n, 3 * n * n * n);
  K.setFromTriplets(t.begin(), t.end());
  return K;
}

Eigen::VectorXd deterministic_rhs(Eigen::Index n) {
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k) b(k) = std::sin(0.3 + 2.1 * double(k));
  return b;
}

}  // namespace

TEST(SpringMultigrid, SolvesTheLatticeSpringsLikeTheDirectFactor) {
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(14, component);
  const MultigridSolver mg(K, component);
  ASSERT_GE(mg.levels(), 2);
  EXPECT_LT(mg.unknowns(1), mg.unknowns(0) / 4);  // it coarsens
  EXPECT_LT(mg.operator_complexity(), 2.0);
  const Eigen::VectorXd b = deterministic_rhs(K.rows());
  Eigen::VectorXd x;
  const CgOutcome o = mg.solve(b, x, 1e-12, 200);
  ASSERT_TRUE(o.converged);
  // A multigrid preconditioner: the count does not grow like the lattice size (plain CG needs
  // about 100 here).
  EXPECT_LT(o.iterations, 30);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> direct(K);
  const Eigen::VectorXd exact = direct.solve(b);
  EXPECT_LT((x - exact).norm() / exact.norm(), 1e-9);
  const Eigen::SparseMatrix<double> full = K.selfadjointView<Eigen::Lower>();
  EXPECT_LT((b - full * x).norm() / b.norm(), 1e-12);
}

TEST(SpringMultigrid, ResultDoesNotDependOnTheThreadCount) {
#ifdef _OPENMP
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(20, component);  // large enough to thread
  const Eigen::VectorXd b = deterministic_rhs(K.rows());
  Eigen::VectorXd x1, x2;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const CgOutcome o1 = MultigridSolver(K, component).solve(b, x1, 1e-10, 200);
  omp_set_num_threads(2);
  const CgOutcome o2 = MultigridSolver(K, component).solve(b, x2, 1e-10, 200);
  omp_set_num_threads(threads);
  EXPECT_EQ(o1.iterations, o2.iterations);
  EXPECT_TRUE((x1.array() == x2.array()).all());
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(SpringMultigrid, DeepHierarchyStillConvergesFast) {
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(16, component);
  MultigridOptions o;
  o.coarsest_unknowns = 20;  // every level down to a handful of unknowns
  const MultigridSolver mg(K, component, o);
  ASSERT_GE(mg.levels(), 4);
  Eigen::VectorXd x;
  const CgOutcome out = mg.solve(deterministic_rhs(K.rows()), x, 1e-10, 200);
  ASSERT_TRUE(out.converged);
  EXPECT_LT(out.iterations, 30);
}

TEST(SpringMultigrid, PreconditionerIsSymmetricPositiveDefinite) {
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(12, component);
  MultigridOptions o;
  o.coarsest_unknowns = 50;
  const MultigridSolver mg(K, component, o);
  ASSERT_GE(mg.levels(), 3);
  const Eigen::VectorXd u = deterministic_rhs(K.rows());
  Eigen::VectorXd v(K.rows());
  for (Eigen::Index k = 0; k < v.size(); ++k) v(k) = std::cos(1.7 * double(k) * double(k) + 0.2);
  Eigen::VectorXd Mu, Mv;
  mg.precondition(u, Mu);
  mg.precondition(v, Mv);
  // CG needs M symmetric: v·Mu = u·Mv (to round-off), and positive.
  EXPECT_NEAR(v.dot(Mu), u.dot(Mv), 1e-12 * u.norm() * Mv.norm());
  EXPECT_GT(u.dot(Mu), 0.0);
  EXPECT_GT(v.dot(Mv), 0.0);
}

// Each coarse operator is the symmetric part of Eigen's own P^T (A P), pattern and values to the
// bit (the setup forms it a block of coarse rows at a time, never holding A P whole): in one
// block a level and in many.
TEST(SpringMultigrid, CoarseOperatorsAreTheGalerkinProductsToTheBit) {
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(16, component);
  for (long block_rows : {100000L, 64L}) {
    MultigridOptions o;
    o.coarsest_unknowns = 20;
    o.galerkin_block_rows = block_rows;
    const MultigridSolver mg(K, component, o);
    ASSERT_GE(mg.levels(), 4);
    for (int level = 0; level + 1 < mg.levels(); ++level) {
      const RowMatrix& A = mg.level_operator(level);
      const RowMatrix& P = mg.prolongation(level);
      const RowMatrix AP = A * P;
      const RowMatrix G = RowMatrix(P.transpose()) * AP;
      RowMatrix expected = 0.5 * (G + RowMatrix(G.transpose()));
      expected.prune(0.0);
      const RowMatrix& coarse = mg.level_operator(level + 1);
      ASSERT_EQ(coarse.rows(), expected.rows());
      ASSERT_EQ(coarse.nonZeros(), expected.nonZeros()) << "level " << level;
      for (Eigen::Index i = 0; i < coarse.rows(); ++i) {
        RowMatrix::InnerIterator c(coarse, i), e(expected, i);
        for (; c && e; ++c, ++e) {
          ASSERT_EQ(c.col(), e.col()) << "level " << level << " row " << i;
          ASSERT_EQ(c.value(), e.value()) << "level " << level << " row " << i;
        }
        EXPECT_FALSE(c || e);
      }
    }
  }
}

TEST(SpringMultigrid, RefusesAnUnknownWithoutStiffnessAndBadOptions) {
  std::vector<int> component;
  Eigen::SparseMatrix<double> K = lattice_springs(5, component);
  EXPECT_THROW(MultigridSolver(K, std::vector<int>(3)), std::invalid_argument);
  MultigridOptions bad;
  bad.smoothing_range = 1.0;
  EXPECT_THROW(MultigridSolver(K, component, bad), std::invalid_argument);
  K.coeffRef(7, 7) = 0.0;
  EXPECT_THROW(MultigridSolver(K, component), std::invalid_argument);
}

TEST(SpringMultigrid, AnIndefiniteMatrixFailsFastAndLoudly) {
  // Positive diagonal, indefinite: tridiagonal 1, -0.8 has eigenvalues 1 - 1.6 cos(k pi / (n+1)).
  const int n = 3000;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 1.0);
    if (i + 1 < n) t.emplace_back(i + 1, i, -0.8);
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  MultigridOptions o;
  o.coarsest_unknowns = 10;
  try {
    const MultigridSolver mg(A, std::vector<int>(n, 0), o);
    Eigen::VectorXd x;
    const CgOutcome out = mg.solve(deterministic_rhs(n), x, 1e-10, 1000);
    EXPECT_FALSE(out.converged);
    EXPECT_TRUE(out.breakdown);
    EXPECT_LT(out.iterations, 100);
  } catch (const std::invalid_argument&) {
    SUCCEED() << "refused while building the hierarchy";  // the coarse operator is indefinite
  }
}

namespace {

UcsModel improved_model(const Packing& p, double nu, const ModelOptions& o = {}) {
  const BondList b = find_bonds(p, 1e-6);
  return make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, nu, 2500}, o);
}

// `displacement_tolerance`: how closely the fields agree, which depends on the fixed point's
// conditioning and not only on the residual both solvers reach.
void expect_multigrid_equals_direct(const UcsModel& m, double displacement_tolerance = 1e-8) {
  StaticOptions direct, multigrid;
  direct.spring_solver = SpringSolverKind::direct;
  multigrid.spring_solver = SpringSolverKind::multigrid;
  multigrid.gain = GainEstimate::always;
  multigrid.multigrid.coarsest_unknowns = 100;  // a real hierarchy on these small models
  const StaticResult a = run_ucs_static(m, direct), b = run_ucs_static(m, multigrid);
  ASSERT_TRUE(a.converged) << a.failure;
  ASSERT_TRUE(b.converged) << b.failure;
  EXPECT_GE(b.multigrid_levels, 3);
  EXPECT_EQ(a.spring_solver, "direct");
  EXPECT_EQ(b.spring_solver, "multigrid");
  EXPECT_GT(b.cg_iterations, 0);
  // A working preconditioner: a bounded count per solve, whatever the packing (the lattices
  // and the random packing need 10-25 here).
  EXPECT_LT(double(b.cg_iterations) / double(b.spring_solves), 35.0);
  MeasureOptions mo;
  mo.strain = 1e-4;
  const UcsMeasurements ma = measure_ucs(m, a.state, mo), mb = measure_ucs(m, b.state, mo);
  EXPECT_NEAR(mb.E_macro / ma.E_macro, 1.0, 1e-8);
  EXPECT_NEAR(mb.nu_faces / ma.nu_faces, 1.0, 1e-7);
  double diff = 0, norm = 0;
  for (std::size_t i = 0; i < a.state.u.size(); ++i) {
    diff += dot(a.state.u[i] - b.state.u[i], a.state.u[i] - b.state.u[i]);
    norm += dot(a.state.u[i], a.state.u[i]);
  }
  EXPECT_LT(std::sqrt(diff / norm), displacement_tolerance);
  // The gain is the same property of the map whichever way its solves are done.
  EXPECT_NEAR(b.feedback_gain, a.feedback_gain, 1e-3);
}

}  // namespace

TEST(StaticMultigrid, EqualsTheDirectSolveOnTheLattices) {
  // The cartesian lattice's fixed point is nearly singular (gain 0.984 here, and a mode the
  // residual hardly sees): both solvers reach a fixed-point residual of 1e-11 or less, and the
  // flexible GMRES's loose spring solves leave 2.3e-4 of that mode in the displacements (2e-7
  // with solves to 1e-5), which E and ν do not see (1e-8 above).
  expect_multigrid_equals_direct(
      improved_model(cartesian_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), 0.3), 1e-3);
  expect_multigrid_equals_direct(
      improved_model(staggered_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), 0.2));
}

TEST(StaticMultigrid, EqualsTheDirectSolveOnARandomPacking) {
  RandomPackingParameters rp;
  rp.box = Box{{0.08, 0.08, 0.08}};
  rp.mean_diameter = 0.01;
  rp.seed = 3;
  const Packing p = random_packing(rp);
  const BondList b = find_bonds(p, 0.2);  // gaps up to a fifth of a radius: one connected piece
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;  // α areas on a random packing: no fixed point
  expect_multigrid_equals_direct(
      make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.25, 2500}, o));
}

TEST(StaticMultigrid, RefusesASingularNetworkLikeTheFactor) {
  Packing p = cartesian_packing({{0.04, 0.04, 0.04}}, 0.01, 0.01);
  p.position.push_back({0.035, 0.035, 0.02});  // bonded to nothing
  p.radius.push_back(0.001);
  const UcsModel m = improved_model(p, 0.2);
  StaticOptions o;
  o.spring_solver = SpringSolverKind::multigrid;
  EXPECT_THROW(run_ucs_static(m, o), std::invalid_argument);
}

// Trilinos ML (dem/ml_solver.h) on the same springs: the direct factor's answer, a bounded CG
// count; refused cleanly in a build without Trilinos.
TEST(SpringMl, SolvesTheLatticeSpringsLikeTheDirectFactor) {
  const int n = 12;
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(n, component);
  // lattice_springs numbers component-major; ML reads 3 × node + component.
  std::vector<long> node_dof(K.rows());
  for (long d = 0; d < K.rows(); ++d) node_dof[d] = 3 * (d % (n * n * n)) + d / (n * n * n);
  if (!MlSpringSolver::available()) {
    EXPECT_THROW(MlSpringSolver(K, node_dof, n * n * n), std::invalid_argument);
    GTEST_SKIP() << "built without Trilinos ML: refusal checked";
  }
  MlOptions o;
  o.coarsest_unknowns = 100;  // a real hierarchy on this small lattice
  const MlSpringSolver ml(K, node_dof, n * n * n, o);
  EXPECT_GE(ml.levels(), 2);
  EXPECT_GT(ml.operator_complexity(), 1.0);
  EXPECT_LT(ml.operator_complexity(), 3.0);
  const Eigen::VectorXd b = deterministic_rhs(K.rows());
  Eigen::VectorXd x;
  const CgOutcome out = ml.solve(b, x, 1e-12, 200);
  ASSERT_TRUE(out.converged);
  EXPECT_LT(out.iterations, 40);  // plain CG needs about 100 here
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> direct(K);
  const Eigen::VectorXd exact = direct.solve(b);
  EXPECT_LT((x - exact).norm() / exact.norm(), 1e-9);
  const Eigen::SparseMatrix<double> full = K.selfadjointView<Eigen::Lower>();
  EXPECT_LT((b - full * x).norm() / b.norm(), 1e-12);
}

TEST(SpringMl, RefusesANumberingThatIsNotOneToOne) {
  if (!MlSpringSolver::available()) GTEST_SKIP() << "built without Trilinos ML";
  std::vector<int> component;
  const Eigen::SparseMatrix<double> K = lattice_springs(4, component);
  std::vector<long> node_dof(K.rows(), 0);  // every unknown on the same row
  EXPECT_THROW(MlSpringSolver(K, node_dof, 64), std::invalid_argument);
}

TEST(StaticMl, EqualsTheDirectSolveOnAStaggeredPacking) {
  const UcsModel m = improved_model(staggered_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), 0.2);
  StaticOptions direct, ml;
  direct.spring_solver = SpringSolverKind::direct;
  ml.spring_solver = SpringSolverKind::ml;
  ml.ml.coarsest_unknowns = 100;
  if (!MlSpringSolver::available()) {
    EXPECT_THROW(run_ucs_static(m, ml), std::invalid_argument);
    GTEST_SKIP() << "built without Trilinos ML: refusal checked";
  }
  const StaticResult a = run_ucs_static(m, direct), b = run_ucs_static(m, ml);
  ASSERT_TRUE(a.converged) << a.failure;
  ASSERT_TRUE(b.converged) << b.failure;
  EXPECT_EQ(b.spring_solver, "ml");
  EXPECT_GE(b.multigrid_levels, 2);
  EXPECT_LT(double(b.cg_iterations) / double(b.spring_solves), 40.0);
  MeasureOptions mo;
  mo.strain = 1e-4;
  const UcsMeasurements ma = measure_ucs(m, a.state, mo), mb = measure_ucs(m, b.state, mo);
  EXPECT_NEAR(mb.E_macro / ma.E_macro, 1.0, 1e-8);
  EXPECT_NEAR(mb.nu_faces / ma.nu_faces, 1.0, 1e-7);
  double diff = 0, norm = 0;
  for (std::size_t i = 0; i < a.state.u.size(); ++i) {
    diff += dot(a.state.u[i] - b.state.u[i], a.state.u[i] - b.state.u[i]);
    norm += dot(a.state.u[i], a.state.u[i]);
  }
  EXPECT_LT(std::sqrt(diff / norm), 1e-8);
}

// The first level in 3×3 blocks: the same product as the scalar rows (to round-off: a block's
// mirrored entries are averaged), on a random packing's springs with supported components.
TEST(SymmetricBlocks, MultiplyLikeTheScalarRows) {
  RandomPackingParameters rp;
  rp.box = Box{{0.08, 0.08, 0.08}};
  rp.mean_diameter = 0.01;
  rp.seed = 5;
  const Packing p = random_packing(rp);
  const BondList b = find_bonds(p, 0.2);
  const UcsModel m =
      make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.25, 2500}, {});
  const SpringSystem s = spring_system(m, 1e-4);
  ASSERT_LT(s.node_dof.size(), 3 * std::size_t(s.spheres));  // some components are supported
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  const RowMatrix A = s.lower.selfadjointView<Eigen::Lower>();
  const SymmetricBlockMatrix blocks(A, s.node_dof);
  EXPECT_EQ(blocks.rows(), A.rows());
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd x(A.rows()), y;
    for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = std::cos(0.37 * double(k * (trial + 1)));
    blocks.multiply(x, y);
    const Eigen::VectorXd expected = A * x;
    ASSERT_EQ(y.size(), expected.size());
    EXPECT_LT((y - expected).norm(), 1e-14 * expected.norm());
  }
  // Hand-computed: node 0 with free x and z only (diagonal 2 and 4, a stored zero between
  // them), node 1 with all three (diagonal 5), −1 between their x and between their z.
  RowMatrix small(5, 5);
  std::vector<Eigen::Triplet<double>> t = {{0, 0, 2},  {0, 1, 0},  {1, 0, 0},  {1, 1, 4},
                                           {0, 2, -1}, {2, 0, -1}, {1, 4, -1}, {4, 1, -1},
                                           {2, 2, 5},  {3, 3, 5},  {4, 4, 5}};
  small.setFromTriplets(t.begin(), t.end());
  const SymmetricBlockMatrix hand(small, {0, 2, 3, 4, 5});  // node 0 lacks y
  Eigen::VectorXd x(5), y;
  x << 1, 2, 3, 4, 5;
  hand.multiply(x, y);
  Eigen::VectorXd expected(5);
  expected << 2 * 1 - 3, 4 * 2 - 5, -1 + 15, 20, -2 + 25;
  EXPECT_LT((y - expected).norm(), 1e-15);
  // Refusals: a numbering out of order, and a block that is not symmetric.
  EXPECT_THROW(SymmetricBlockMatrix(small, {0, 3, 2, 4, 5}), std::invalid_argument);
  RowMatrix skew = small;
  skew.coeffRef(0, 1) = 0.7;  // (x, z) of node 0 against (z, x) = 0
  skew.coeffRef(1, 0) = 0.0;
  EXPECT_THROW(SymmetricBlockMatrix(skew, {0, 2, 3, 4, 5}), std::invalid_argument);
}

// The blocks read from the lower triangle alone are the blocks read from both triangles, to the
// bit, and their scalar rows the matrix's rows to round-off (a block keeps the mean of an entry
// and its mirror). The hierarchy set up on the blocks (the scalar first level never formed) is
// the one the scalar setup builds on those same rows, every prolongation and coarse operator to
// the bit, and solves like the one built on K.
TEST(SymmetricBlocks, FromTheLowerTriangleAndTheHierarchyOnThem) {
  RandomPackingParameters rp;
  rp.box = Box{{0.1, 0.1, 0.1}};
  rp.mean_diameter = 0.01;
  rp.seed = 7;
  const Packing p = random_packing(rp);
  const BondList b = find_bonds(p, 0.2);
  const UcsModel m =
      make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.25, 2500}, {});
  const SpringSystem s = spring_system(m, 1e-4);
  ASSERT_LT(s.node_dof.size(), 3 * std::size_t(s.spheres));  // some components are supported
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  const RowMatrix A = s.lower.selfadjointView<Eigen::Lower>();
  const SymmetricBlockMatrix both(A, s.node_dof);
  const SymmetricBlockMatrix lower = SymmetricBlockMatrix::from_lower(s.lower, s.node_dof);
  ASSERT_EQ(lower.blocks(), both.blocks());
  Eigen::VectorXd x(A.rows()), y1, y2;
  for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = std::sin(0.61 * double(k) + 0.3);
  both.multiply(x, y1);
  lower.multiply(x, y2);
  for (Eigen::Index k = 0; k < x.size(); ++k) ASSERT_EQ(y1(k), y2(k)) << k;
  // The blocks' scalar rows, as a matrix: the pattern of A without its stored zeros.
  RowMatrix rows(A.rows(), A.cols());
  rows.reserve(A.nonZeros());
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    rows.startVec(i);
    lower.for_each_in_row(long(i), [&](long j, double v) { rows.insertBack(i, j) = v; });
    EXPECT_EQ(lower.diagonal(long(i)), A.coeff(i, i));
  }
  rows.finalize();
  RowMatrix pruned = A;
  pruned.prune(0.0);
  ASSERT_EQ(rows.nonZeros(), pruned.nonZeros());
  EXPECT_LT((rows - pruned).norm(), 1e-14 * pruned.norm());
  EXPECT_EQ((rows - RowMatrix(rows.transpose())).norm(), 0.0);  // symmetric to the bit

  MultigridOptions blocked, scalar;
  blocked.coarsest_unknowns = scalar.coarsest_unknowns = 100;
  scalar.block_first_level = false;
  const MultigridSolver on_blocks(Eigen::SparseMatrix<double>(s.lower), s.component, s.node_dof,
                                  blocked);
  const Eigen::SparseMatrix<double> rows_lower =
      Eigen::SparseMatrix<double>(rows).triangularView<Eigen::Lower>();
  const MultigridSolver on_rows(Eigen::SparseMatrix<double>(rows_lower), s.component, s.node_dof,
                                scalar);
  const MultigridSolver on_K(Eigen::SparseMatrix<double>(s.lower), s.component, s.node_dof, scalar);
  ASSERT_TRUE(on_blocks.blocked_first_level());
  ASSERT_GE(on_blocks.levels(), 3);
  ASSERT_EQ(on_blocks.levels(), on_rows.levels());
  EXPECT_EQ(on_blocks.operator_complexity(), on_rows.operator_complexity());
  auto same = [](const RowMatrix& a, const RowMatrix& b) {
    if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros()) return false;
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      RowMatrix::InnerIterator ia(a, i), ib(b, i);
      for (; ia && ib; ++ia, ++ib)
        if (ia.col() != ib.col() || ia.value() != ib.value()) return false;
      if (ia || ib) return false;
    }
    return true;
  };
  for (int l = 0; l < on_blocks.levels(); ++l) {
    EXPECT_EQ(on_blocks.unknowns(l), on_rows.unknowns(l));
    EXPECT_TRUE(same(on_blocks.prolongation(l), on_rows.prolongation(l))) << "P of level " << l;
    if (l > 0) {
      EXPECT_TRUE(same(on_blocks.level_operator(l), on_rows.level_operator(l))) << "level " << l;
    }
  }
  EXPECT_EQ(on_blocks.level_operator(0).nonZeros(), 0);
  Eigen::VectorXd u1 = Eigen::VectorXd::Zero(x.size()), u2 = u1;
  const CgOutcome c1 = on_blocks.solve(x, u1, 1e-10, 200), c2 = on_K.solve(x, u2, 1e-10, 200);
  EXPECT_TRUE(c1.converged);
  EXPECT_NEAR(c1.iterations, c2.iterations, 1);
  EXPECT_LT((u1 - u2).norm(), 1e-8 * u2.norm());
}

// The flexible GMRES (loose spring solves) and the fixed-point GMRES (every solve converged)
// reach the same fixed point, the flexible one with far fewer CG iterations; and the multigrid
// with its first level in blocks gives the scalar rows' answer.
TEST(StaticMultigrid, FlexibleGmresEqualsTheFixedPointOne) {
  const UcsModel m = improved_model(staggered_packing({{0.1, 0.1, 0.1}}, 0.01, 0.01), 0.2);
  StaticOptions flexible, fixed_point, scalar;
  for (StaticOptions* o : {&flexible, &fixed_point, &scalar}) {
    o->spring_solver = SpringSolverKind::multigrid;
    o->multigrid.coarsest_unknowns = 100;
  }
  fixed_point.krylov = StaticKrylov::fixed_point;
  scalar.multigrid.block_first_level = false;
  const StaticResult a = run_ucs_static(m, fixed_point), b = run_ucs_static(m, flexible),
                     c = run_ucs_static(m, scalar);
  ASSERT_TRUE(a.converged) << a.failure;
  ASSERT_TRUE(b.converged) << b.failure;
  ASSERT_TRUE(c.converged) << c.failure;
  EXPECT_LE(b.residual, 1e-10);
  EXPECT_LT(2 * b.cg_iterations, a.cg_iterations);
  MeasureOptions mo;
  mo.strain = 1e-4;
  const UcsMeasurements ma = measure_ucs(m, a.state, mo), mb = measure_ucs(m, b.state, mo),
                        mc = measure_ucs(m, c.state, mo);
  EXPECT_NEAR(mb.E_macro / ma.E_macro, 1.0, 1e-8);
  EXPECT_NEAR(mb.nu_faces / ma.nu_faces, 1.0, 1e-7);
  EXPECT_NEAR(mc.E_macro / mb.E_macro, 1.0, 1e-9);
  EXPECT_NEAR(c.iterations, b.iterations, 1);
}

// The flexible GMRES's basis in single precision reaches the fixed point the double basis
// reaches: the rounding only perturbs the Arnoldi relation, and the verdict is the fixed-point
// residual recomputed in double. A model built without the explicit kernel's data (as the
// pipeline builds it for the static solver) gives the same bits, and the kernel refuses it.
TEST(StaticMultigrid, SinglePrecisionBasisReachesTheSameFixedPoint) {
  const Packing p = staggered_packing({{0.1, 0.1, 0.1}}, 0.01, 0.01);
  const UcsModel m = improved_model(p, 0.2);
  StaticOptions single, twice;
  for (StaticOptions* o : {&single, &twice}) {
    o->spring_solver = SpringSolverKind::multigrid;
    o->krylov = StaticKrylov::flexible;
    o->multigrid.coarsest_unknowns = 100;
  }
  twice.single_precision_basis = false;
  const StaticResult a = run_ucs_static(m, twice), b = run_ucs_static(m, single);
  ASSERT_TRUE(a.converged) << a.failure;
  ASSERT_TRUE(b.converged) << b.failure;
  EXPECT_LE(b.residual, 1e-10);
  EXPECT_LE(b.iterations, a.iterations + 3);
  double largest = 0, difference = 0;
  for (std::size_t i = 0; i < a.state.u.size(); ++i) {
    largest = std::max(largest, norm(a.state.u[i]));
    difference = std::max(difference, norm(a.state.u[i] - b.state.u[i]));
  }
  EXPECT_LE(difference, 1e-7 * largest);
  MeasureOptions mo;
  mo.strain = 1e-4;
  const UcsMeasurements ma = measure_ucs(m, a.state, mo), mb = measure_ucs(m, b.state, mo);
  EXPECT_NEAR(mb.E_macro / ma.E_macro, 1.0, 1e-9);
  EXPECT_NEAR(mb.nu_faces / ma.nu_faces, 1.0, 1e-8);

  ModelOptions lean;
  lean.kernel_data = false;
  const UcsModel without = improved_model(p, 0.2, lean);
  EXPECT_TRUE(without.bond_records.empty());
  EXPECT_TRUE(without.sphere_bond_ends.empty());
  EXPECT_EQ(without.sphere_bonds, m.sphere_bonds);
  const StaticResult c = run_ucs_static(without, single);
  ASSERT_EQ(c.iterations, b.iterations);
  for (std::size_t i = 0; i < b.state.u.size(); ++i) {
    ASSERT_EQ(c.state.u[i].x, b.state.u[i].x) << i;
    ASSERT_EQ(c.state.u[i].z, b.state.u[i].z) << i;
  }
  DemState s = initial_state(without);
  EXPECT_THROW(evaluate_bond_forces(without, s, 0.0), std::logic_error);
}

// The whole static run with multigrid, its first level in blocks and its force passes gathered
// per sphere, gives the same bits on 1 and on 2 threads (sizes above both parallel thresholds).
TEST(StaticMultigrid, ResultDoesNotDependOnTheThreadCount) {
#ifdef _OPENMP
  const UcsModel m = improved_model(staggered_packing({{0.2, 0.2, 0.2}}, 0.01, 0.01), 0.2);
  ASSERT_GT(m.bonds.size(), 20000u);
  ASSERT_GT(m.spheres(), 4096u);
  StaticOptions o;
  o.spring_solver = SpringSolverKind::multigrid;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const StaticResult a = run_ucs_static(m, o);
  omp_set_num_threads(2);
  const StaticResult b = run_ucs_static(m, o);
  omp_set_num_threads(threads);
  ASSERT_TRUE(a.converged) << a.failure;
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.cg_iterations, b.cg_iterations);
  EXPECT_EQ(a.residual, b.residual);
  for (std::size_t i = 0; i < a.state.u.size(); ++i) {
    ASSERT_EQ(a.state.u[i].x, b.state.u[i].x) << i;
    ASSERT_EQ(a.state.u[i].y, b.state.u[i].y) << i;
    ASSERT_EQ(a.state.u[i].z, b.state.u[i].z) << i;
  }
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}
