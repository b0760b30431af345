// Integration tests on small UCS scenes (seconds): the paper's claims that must hold exactly.
#include <gtest/gtest.h>

#include "dem/area_models.h"
#include "dem/explicit_solver.h"
#include "dem/measure.h"

using namespace demfem;
using namespace demfem::dem;

namespace {
struct Outcome {
  ExplicitResult run;
  UcsMeasurements m;
};

Outcome ucs(const Packing& p, double nu, bool poisson, bool shear, AreaOptions ao = {}) {
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = poisson;
  o.law.shear_term = shear;
  UcsModel m = make_ucs_model(p, b, bond_areas(p, b, ao), Material{1e9, nu, 2500}, o);
  ExplicitOptions eo;
  eo.tolerance = 1e-8;
  eo.max_steps = 20000;
  Outcome out{run_ucs_explicit(m, eo), {}};
  MeasureOptions mo;
  mo.strain = eo.strain;
  if (out.run.stable) out.m = measure_ucs(m, out.run.state, mo);
  return out;
}
}  // namespace

TEST(UcsCartesian, StandardLawGivesZeroPoisson) {
  const Outcome r = ucs(cartesian_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), 0.2, false, false);
  ASSERT_TRUE(r.run.stable);
  ASSERT_TRUE(r.run.converged);
  EXPECT_NEAR(r.m.nu_faces, 0.0, 1e-10);  // round-off of the force sums
  EXPECT_NEAR(r.m.nu_diagonal, 0.0, 1e-10);
  EXPECT_NEAR(r.m.E_macro / 1e9, 1.0, 1e-6);  // α areas tile the section exactly
}

TEST(UcsCartesian, ImprovedLawGivesInputEAndNu) {
  for (double nu : {0.2, 0.35}) {
    const Outcome r = ucs(cartesian_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), nu, true, true);
    ASSERT_TRUE(r.run.stable);
    EXPECT_NEAR(r.m.E_macro / 1e9, 1.0, 1e-5);
    EXPECT_NEAR(r.m.nu_faces, nu, 1e-5 * nu);
    EXPECT_NEAR(r.m.nu_interior, nu, 1e-5 * nu);
    EXPECT_EQ(r.m.inclined_bonds, 0);  // no inclined bonds: the bond average is undefined
  }
}

TEST(UcsCartesian, LiteralAlphaBoundaryMakesTheShearTermUnstable) {
  // Method notes §6: with α inflating the skin spheres' areas the shear feedback gain exceeds 1.
  AreaOptions literal;
  literal.boundary = AlphaBoundary::literal;
  const Outcome r =
      ucs(cartesian_packing({{0.08, 0.08, 0.08}}, 0.01, 0.01), 0.2, false, true, literal);
  EXPECT_FALSE(r.run.stable);
  EXPECT_GT(r.run.unstable_step, 0);
}

TEST(UcsStaggered, ImprovedLawRecoversNuStandardLawDoesNot) {
  const Packing p = staggered_packing({{0.12, 0.12, 0.12}}, 0.02, 0.02);
  const Outcome improved = ucs(p, 0.2, true, true);
  const Outcome standard = ucs(p, 0.2, false, false);
  ASSERT_TRUE(improved.run.stable);
  ASSERT_TRUE(standard.run.stable);
  EXPECT_NEAR(improved.m.nu_bonds, 0.2, 0.02);
  EXPECT_LT(standard.m.nu_bonds, 0.15);       // the paper's large ν deficit
  EXPECT_LT(standard.m.E_macro / 1e9, 0.85);  // and E deficit
}

TEST(UcsStability, PoissonAtOneHalfIsReportedUnstable) {
  const Outcome r = ucs(staggered_packing({{0.08, 0.08, 0.08}}, 0.02, 0.02), 0.55, true, true);
  EXPECT_FALSE(r.run.stable);
  EXPECT_FALSE(r.run.instability.empty());
}

TEST(Measure, Eq26OnAStretchedLine) {
  double nu = 0;
  // Horizontal +0.2 %, vertical -1 % (with Eq. 26's final-length reference).
  ASSERT_TRUE(poisson_ratio_between({1, 0, 1}, {1.002, 0, 0.99}, nu));
  EXPECT_NEAR(nu, -(1 - 1 / 1.002) / (1 - 1 / 0.99), 1e-14);
  EXPECT_FALSE(poisson_ratio_between({1, 0, 0}, {1.1, 0, 0}, nu));  // horizontal: undefined
  EXPECT_DOUBLE_EQ(macro_young_modulus(1e3, 0.25, 1e-4), 4e7);
}

#ifdef _OPENMP
#include <omp.h>
#endif

TEST(UcsThreads, OneAndTwoThreadsGiveTheSameBits) {
  // Forces are gathered per sphere in a fixed order (no scatter), so the thread count cannot
  // change a single bit of the state.
  const Packing p = staggered_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01);
  const BondList b = find_bonds(p, 1e-6);
  const UcsModel m =
      make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.3, 2500}, {});
  ExplicitOptions eo;
  eo.max_steps = 400;
  eo.tolerance = 1e-30;
  auto run_with = [&](int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    return run_ucs_explicit(m, eo);
  };
  const ExplicitResult one = run_with(1), two = run_with(2);
  ASSERT_EQ(one.steps, two.steps);
  for (std::size_t i = 0; i < m.spheres(); ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(one.state.u[i][c], two.state.u[i][c]);
      EXPECT_EQ(one.state.force[i][c], two.state.force[i][c]);
    }
    EXPECT_EQ(one.state.stress[i].xy, two.state.stress[i].xy);
  }
}
