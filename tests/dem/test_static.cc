// The static solver against the explicit one, and the shear-term variants against hand values.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/area_models.h"
#include "dem/contact_law.h"
#include "dem/explicit_solver.h"
#include "dem/measure.h"
#include "dem/static_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

UcsModel small_model(const Packing& p, double nu, bool improved,
                     ModelOptions::ShearSource source = ModelOptions::ShearSource::stress) {
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = improved;
  o.shear_source = source;
  return make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, nu, 2500}, o);
}

UcsMeasurements measured(const UcsModel& m, const DemState& s) {
  MeasureOptions mo;
  mo.strain = 1e-4;
  return measure_ucs(m, s, mo);
}

void expect_same_answer(const UcsModel& m, double rel) {
  ExplicitOptions eo;
  eo.tolerance = 1e-9;
  eo.max_steps = 40000;
  const ExplicitResult e = run_ucs_explicit(m, eo);
  ASSERT_TRUE(e.stable);
  ASSERT_TRUE(e.converged);
  const StaticResult s = run_ucs_static(m, StaticOptions{});
  ASSERT_TRUE(s.converged) << s.failure;
  EXPECT_LT(s.unbalanced_ratio, 1e-8);
  const UcsMeasurements a = measured(m, e.state), b = measured(m, s.state);
  EXPECT_NEAR(b.E_macro / a.E_macro, 1.0, rel);
  EXPECT_NEAR(b.nu_faces / a.nu_faces, 1.0, rel);
  EXPECT_NEAR(b.nu_diagonal / a.nu_diagonal, 1.0, rel);
  if (a.inclined_bonds > 0) {
    EXPECT_NEAR(b.nu_bonds / a.nu_bonds, 1.0, rel);
  }
}

}  // namespace

TEST(StaticSolver, AgreesWithExplicitStandardLaw) {
  // Only geometric non-linearity (strain 1e-4) and the explicit tolerance separate the two.
  expect_same_answer(small_model(staggered_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), 0.2, false),
                     1e-3);
}

TEST(StaticSolver, AgreesWithExplicitImprovedLaw) {
  for (double nu : {0.2, 0.35})
    expect_same_answer(small_model(staggered_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), nu, true),
                       1e-3);
}

TEST(StaticSolver, AgreesWithExplicitStrainSource) {
  expect_same_answer(small_model(staggered_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), 0.2, true,
                                 ModelOptions::ShearSource::strain),
                     1e-3);
}

TEST(StaticSolver, CartesianImprovedLawGivesInputEAndNu) {
  const UcsModel m = small_model(cartesian_packing({{0.06, 0.06, 0.06}}, 0.01, 0.01), 0.35, true);
  const StaticResult s = run_ucs_static(m, StaticOptions{});
  ASSERT_TRUE(s.converged) << s.failure;
  const UcsMeasurements r = measured(m, s.state);
  EXPECT_NEAR(r.E_macro / 1e9, 1.0, 1e-6);
  EXPECT_NEAR(r.nu_faces / 0.35, 1.0, 1e-6);
  // The lagged update's gain on this lattice is 1 (axis bonds: the shear stress only diffuses).
  EXPECT_NEAR(s.feedback_gain, 1.0, 0.02);
}

TEST(StaticSolver, StandardLawNeedsNoIteration) {
  const UcsModel m = small_model(cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01), 0.2, false);
  const StaticResult s = run_ucs_static(m, StaticOptions{});
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.iterations, 0);
  // Exact up to the measurement's use of the deformed geometry (order ε = 1e-4 of ε).
  EXPECT_NEAR(measured(m, s.state).E_macro / 1e9, 1.0, 1e-6);
}

TEST(StaticSolver, RefusesRotationsAndLooseSpheres) {
  Packing p = cartesian_packing({{0.04, 0.04, 0.04}}, 0.01, 0.01);
  UcsModel m = small_model(p, 0.2, false);
  m.options.law.rotations = true;
  EXPECT_THROW(run_ucs_static(m, StaticOptions{}), std::invalid_argument);
  // A sphere far from the others: no bond holds it, the spring matrix is singular.
  p.position.push_back({0.035, 0.035, 0.02});
  p.radius.push_back(0.001);
  const UcsModel loose = small_model(p, 0.2, false);
  EXPECT_THROW(run_ucs_static(loose, StaticOptions{}), std::invalid_argument);
}

TEST(ShearSource, GradientOfAUniformFieldIsExact) {
  const Packing p = staggered_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01);
  const UcsModel m = small_model(p, 0.2, true, ModelOptions::ShearSource::strain);
  const double H[3][3] = {{1e-4, 2e-5, -3e-5}, {4e-5, -2e-4, 5e-6}, {-7e-6, 8e-5, 3e-4}};
  std::vector<Vec3> u(p.size());
  for (std::size_t i = 0; i < u.size(); ++i)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) u[i][a] += H[a][b] * p.position[i][b];
  std::vector<std::array<double, 9>> g;
  displacement_gradients(m, u, g);
  for (const auto& gi : g)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(gi[3 * a + b], H[a][b], 1e-15);
}

TEST(ShearSource, StrainCorrectionIsTheMissingHalfOfTheShearStrain) {
  // Bond along x, field u = γ z e_x: Δu = 0 so the spring carries nothing, while the plane
  // normal to the bond carries τ_zx = G γ; the correction A G (Hᵀn)_t = A G γ e_z supplies it.
  std::array<double, 9> H{};
  const double gamma = 1e-4, A = 2e-4, G = 4e8;
  H[3 * 0 + 2] = gamma;  // ∂u_x/∂z
  const Vec3 c = strain_shear_correction(H, H, {1, 0, 0}, A, G);
  EXPECT_DOUBLE_EQ(c.z, A * G * gamma);
  EXPECT_DOUBLE_EQ(c.x, 0.0);
  EXPECT_DOUBLE_EQ(c.y, 0.0);
  // Bond along z, same field: the spring (k_t δ = A G γ e_x) already is the whole traction.
  const Vec3 d = strain_shear_correction(H, H, {0, 0, 1}, A, G);
  EXPECT_DOUBLE_EQ(norm(d), 0.0);
}

TEST(ShearTerm, BoundedCorrectionNeverExceedsTheTraction) {
  const Vec3 spring{1, 0, 0}, traction{0, 2, 0}, previous{3, 0, 0};
  // Unbounded: spring + A τ − previous = (1 − 3, 2, 0) with A = 1.
  const Vec3 f = shear_force(spring, 1.0, traction, previous);
  EXPECT_DOUBLE_EQ(f.x, -2.0);
  EXPECT_DOUBLE_EQ(f.y, 2.0);
  // Bounded: the correction (−3, 2, 0) has length √13 > |A τ| = 2, scaled to length 2.
  const Vec3 g = bounded_shear_force(spring, 1.0, traction, previous);
  const double s = 2.0 / std::sqrt(13.0);
  EXPECT_NEAR(g.x, 1.0 - 3.0 * s, 1e-15);
  EXPECT_NEAR(g.y, 2.0 * s, 1e-15);
  // Within the bound nothing changes.
  const Vec3 h = bounded_shear_force(spring, 1.0, traction, {0, 1, 0});
  EXPECT_DOUBLE_EQ(h.x, 1.0);
  EXPECT_DOUBLE_EQ(h.y, 1.0);
}

namespace {

// The spring stiffness assembled the plain way, by triplets summed in bond order then wall-bond
// order: the reference for the in-place assembly of the static solver.
Eigen::SparseMatrix<double> triplet_stiffness(const UcsModel& m, const SpringSystem& sys) {
  std::vector<long> dof(3 * m.spheres(), -1);
  for (std::size_t d = 0; d < sys.node_dof.size(); ++d) dof[sys.node_dof[d]] = long(d);
  std::vector<Eigen::Triplet<double>> t;
  for (std::size_t b = 0; b < m.bonds.size(); ++b) {
    const int ends[2] = {m.bonds.i[b], m.bonds.j[b]};
    const Vec3 n = (1.0 / m.bonds.initial_length[b]) * m.offset0(b);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const double k = (m.kn[b] - m.kt[b]) * n[r] * n[c] + (r == c ? m.kt[b] : 0.0);
        if (k == 0.0) continue;
        for (int a = 0; a < 2; ++a)
          for (int e = 0; e < 2; ++e) {
            const long dr = dof[3 * ends[a] + r], dc = dof[3 * ends[e] + c];
            if (dr >= 0 && dc >= 0 && dr >= dc) t.emplace_back(dr, dc, a == e ? k : -k);
          }
      }
  }
  for (const WallBond& w : m.wall_bonds) {
    const Vec3 n = wall_normal(w.side);
    const double kt = m.options.platens == Platens::bonded ? w.kt : 0.0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c <= r; ++c) {
        const double k = (w.kn - kt) * n[r] * n[c] + (r == c ? kt : 0.0);
        const long dr = dof[3 * w.sphere + r], dc = dof[3 * w.sphere + c];
        if (k != 0.0 && dr >= 0 && dc >= 0) t.emplace_back(std::max(dr, dc), std::min(dr, dc), k);
      }
  }
  Eigen::SparseMatrix<double> K(sys.lower.rows(), sys.lower.cols());
  K.setFromTriplets(t.begin(), t.end());
  return K;
}

void expect_bitwise_equal(const Eigen::SparseMatrix<double>& a,
                          const Eigen::SparseMatrix<double>& b) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.nonZeros(), b.nonZeros());
  for (Eigen::Index c = 0; c <= a.cols(); ++c)
    ASSERT_EQ(a.outerIndexPtr()[c], b.outerIndexPtr()[c]) << "column " << c;
  for (Eigen::Index k = 0; k < a.nonZeros(); ++k) {
    ASSERT_EQ(a.innerIndexPtr()[k], b.innerIndexPtr()[k]) << "entry " << k;
    ASSERT_EQ(a.valuePtr()[k], b.valuePtr()[k]) << "entry " << k;  // to the bit
  }
}

}  // namespace

TEST(StaticSolver, StiffnessIsTheTripletAssemblyToTheBit) {
  for (Platens platens : {Platens::frictionless, Platens::bonded}) {
    for (const Packing& p : {staggered_packing({{0.06, 0.06, 0.08}}, 0.01, 0.01),
                             cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01)}) {
      const BondList b = find_bonds(p, 1e-6);
      ModelOptions o;
      o.platens = platens;
      o.platen_contact = PlatenContact::cells;  // wall bonds on the cells that reach a platen
      WallAreas walls(p.position.size());
      for (std::size_t i = 0; i < walls.size(); ++i)
        walls[i] = {0, 0, 0, 0, p.position[i].z < 0.012 ? 1e-4 : 0.0, 0};
      const UcsModel m =
          make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{1e9, 0.2, 2500}, o, walls);
      const SpringSystem sys = spring_system(m, 1e-4);
      expect_bitwise_equal(sys.lower, triplet_stiffness(m, sys));
      if (platens == Platens::bonded) {
        EXPECT_FALSE(m.wall_bonds.empty());
      }
    }
  }
}
