// The contact law, area model and stress tensor against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/area_models.h"
#include "dem/contact_law.h"
#include "dem/explicit_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {
constexpr double pi = 3.14159265358979323846;

// Two spheres along `direction`, one bond of area `area`.
UcsModel two_spheres(Vec3 direction, double area, bool poisson, bool shear) {
  Packing p;
  p.box.size = {1, 1, 1};
  const double L = norm(direction);
  p.position = {{0.5, 0.5, 0.5}, Vec3{0.5, 0.5, 0.5} + direction};
  p.radius = {0.5 * L, 0.5 * L};
  BondList b;
  b.i = {0};
  b.j = {1};
  b.initial_length = {L};
  b.initial_overlap = {0.0};
  ModelOptions o;
  o.law.poisson_term = poisson;
  o.law.shear_term = shear;
  return make_ucs_model(p, b, {area}, Material{2e9, 0.25, 2500}, o);
}
}  // namespace

TEST(ContactLaw, StiffnessesEq7Eq16) {
  EXPECT_DOUBLE_EQ(normal_stiffness(2e-4, 1e9, 0.02), 1e7);
  EXPECT_DOUBLE_EQ(shear_modulus(1e9, 0.25), 4e8);
  EXPECT_DOUBLE_EQ(tangential_stiffness(2e-4, 4e8, 0.02), 4e6);
}

TEST(ContactLaw, OneBondNormalForce) {
  UcsModel m = two_spheres({0, 0, 0.01}, 1e-4, false, false);
  DemState s = initial_state(m);
  s.u[1] = {0, 0, -1e-6};  // compress by 1 µm
  evaluate_bond_forces(m, s, 0.0);
  const double kn = 1e-4 * 2e9 / 0.01;
  EXPECT_NEAR(s.normal_force[0], kn * 1e-6, 1e-9 * kn * 1e-6);
  EXPECT_NEAR(s.force[1].z, kn * 1e-6, 1e-6);   // pushed up
  EXPECT_NEAR(s.force[0].z, -kn * 1e-6, 1e-6);  // pushed down
}

TEST(ContactLaw, OneBondTangentialSpring) {
  UcsModel m = two_spheres({0, 0, 0.01}, 1e-4, false, false);
  DemState s = initial_state(m);
  // Sphere 1 slides 1 µm in +x during one step of dt = 1e-3 s.
  s.v[1] = {1e-3, 0, 0};
  s.u[1] = {1e-6, 0, 0};
  evaluate_bond_forces(m, s, 1e-3);
  const double kt = 1e-4 * shear_modulus(2e9, 0.25) / 0.01;
  EXPECT_NEAR(s.shear_displacement[0].x, 1e-6, 1e-7 * 1e-6);  // n tilts by 1e-4 rad
  // Sphere 0 is dragged along +x, sphere 1 held back (up to the small rotation of n).
  EXPECT_NEAR(s.force[0].x, kt * 1e-6, 1e-6 * kt * 1e-6);
  EXPECT_NEAR(s.force[1].x, -kt * 1e-6, 1e-6 * kt * 1e-6);
}

TEST(ContactLaw, PoissonTermOnKnownStress) {
  // σ = diag(-3, -1, -2) MPa (tension positive). Along z: σx' + σy' = -4 MPa.
  const SymTensor sigma{-3e6, -1e6, -2e6, 0, 0, 0};
  EXPECT_DOUBLE_EQ(lateral_stress_sum(sigma, {0, 0, 1}), -4e6);
  // Eq. 6: confinement adds compression: F = A ν 4 MPa.
  EXPECT_DOUBLE_EQ(poisson_force(1e-4, 0.25, sigma, {0, 0, 1}), 1e-4 * 0.25 * 4e6);
  // Inclined n = (1,1,0)/√2 with a shear σ_xy: nᵀσn = σxx/2 + σyy/2 + σxy.
  const SymTensor shear{0, 0, 0, 0, 0, 1e6};
  const double r = 1 / std::sqrt(2.0);
  EXPECT_NEAR(lateral_stress_sum(shear, {r, r, 0}), -1e6, 1e-6);
}

TEST(ContactLaw, TangentialTractionEq19) {
  const SymTensor s{0, 0, 0, 0, 5e5, 0};  // σ_xz
  const Vec3 t = tangential_traction(s, {0, 0, 1});
  EXPECT_DOUBLE_EQ(t.x, 5e5);
  EXPECT_DOUBLE_EQ(t.z, 0.0);
  const Vec3 f = shear_force({1, 0, 0}, 2e-4, t, {0.5, 0, 0});
  EXPECT_DOUBLE_EQ(f.x, 1 + 2e-4 * 5e5 - 0.5);
}

TEST(AreaModel, AlphaTable1Interpolation) {
  EXPECT_DOUBLE_EQ(alpha_for_face_count(6, AlphaOutsideTable::clamp), 1.90986);
  EXPECT_DOUBLE_EQ(alpha_for_face_count(12, AlphaOutsideTable::clamp), 1.32503);
  EXPECT_NEAR(alpha_for_face_count(14, AlphaOutsideTable::clamp),
              1.32503 + 0.25 * (1.20657 - 1.32503), 1e-15);
  EXPECT_NEAR(alpha_for_face_count(5, AlphaOutsideTable::clamp), 0.5 * (3.30797 + 1.90986), 1e-15);
  EXPECT_DOUBLE_EQ(alpha_for_face_count(2, AlphaOutsideTable::clamp), 3.30797);
  EXPECT_DOUBLE_EQ(alpha_for_face_count(30, AlphaOutsideTable::clamp), 1.20657);
  EXPECT_NEAR(alpha_for_face_count(3, AlphaOutsideTable::extrapolate),
              3.30797 - 0.5 * (1.90986 - 3.30797), 1e-14);
}

TEST(AreaModel, EffectiveRadiusEq24) {
  EXPECT_NEAR(effective_radius(1.0, {0.2, 0.0, -0.1}), (0.9 + 1.0 + 1.05) / 3, 1e-15);
  EXPECT_DOUBLE_EQ(effective_radius(1.0, {}), 1.0);
}

TEST(AreaModel, CorrectedAreaEq23AndCartesianInterior) {
  // n = 6 tangent spheres: α 4π R² / 6 = d² exactly (the cube circumscribing the sphere).
  const double R = 0.005, a0 = pi * R * R;
  EXPECT_NEAR(corrected_area(1.90986, R, a0, 6 * a0), 4 * R * R, 1e-6 * 4 * R * R);
  const Packing p = cartesian_packing({{0.04, 0.04, 0.04}}, 0.01, 0.01);
  const BondList b = find_bonds(p, 1e-6);
  const std::vector<double> mirror = bond_areas(p, b, AreaOptions{});
  // With the mirror treatment every bond gets its exact power-diagram face: d², d²/2 in a face,
  // d²/4 along an edge.
  for (std::size_t k = 0; k < b.size(); ++k) {
    const Vec3 a = p.position[b.i[k]], c = p.position[b.j[k]];
    int on_faces = 0;
    for (int ax = 0; ax < 3; ++ax) {
      const bool in_plane = std::abs(a[ax] - c[ax]) < 1e-12;
      const bool on_face = a[ax] < 1e-12 || a[ax] > 0.04 - 1e-12;
      on_faces += in_plane && on_face;
    }
    EXPECT_NEAR(mirror[k], 1e-4 / (1 << on_faces), 2e-10) << k;
  }
}

// Stress of a sphere in a homogeneously strained cell, Eqs. 10-11, against the hand sum.
TEST(SphereStress, CartesianCellUnderUniaxialStrain) {
  const Packing p = cartesian_packing({{0.02, 0.02, 0.02}}, 0.01, 0.01);  // 3x3x3
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;
  const double E = 1e9, eps = 1e-4;
  UcsModel m = make_ucs_model(p, b, bond_areas(p, b, AreaOptions{}), Material{E, 0.2, 2500}, o);
  DemState s = initial_state(m);
  for (std::size_t i = 0; i < p.size(); ++i) s.u[i] = {0, 0, -eps * p.position[i].z};
  evaluate_bond_forces(m, s, 0.0);
  const int centre = 13;
  EXPECT_NEAR(m.volume[centre], 1e-6, 1e-6 * 1e-6);  // V = Σ A |l| / 3 = d³ (α(6) ≈ 6/π)
  EXPECT_NEAR(s.stress[centre].zz, -E * eps, 1e-6 * E * eps);
  EXPECT_NEAR(s.stress[centre].xx, 0.0, 1e-9 * E * eps);
}

TEST(SphereStress, BodyCentredCellUnderUniaxialStrain) {
  const double a = 0.02, E = 1e9, nu = 0.2, eps = 1e-4;
  const Packing p = staggered_packing({{2 * a, 2 * a, 2 * a}}, a, a);
  const BondList b = find_bonds(p, 1e-6);
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;
  const double A = 1e-4;  // one area for every bond
  UcsModel m = make_ucs_model(p, b, std::vector<double>(b.size(), A), Material{E, nu, 2500}, o);
  DemState s = initial_state(m);
  // Tangential springs are incremental: apply the displacement as one step of unit length.
  for (std::size_t i = 0; i < p.size(); ++i) s.u[i] = s.v[i] = {0, 0, -eps * p.position[i].z};
  evaluate_bond_forces(m, s, 1.0);
  // The corner-lattice sphere at the cube centre (a, a, a) has 6 axis + 8 diagonal bonds.
  int centre = -1;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (norm(p.position[i] - Vec3{a, a, a}) < 1e-12) centre = int(i);
  ASSERT_GE(centre, 0);
  ASSERT_EQ(m.coordination[centre], 14);
  // Hand sum: σ_zz = −(A ε / V) Σ |l| [E n_z⁴ + G n_z² (1 − n_z²)] · L0/L0, with
  // |l| = L0 / 2; diagonals L0 = a√3/2, n_z² = 1/3; axis bonds along z: n_z = 1.
  const double G = E / (2 * (1 + nu));
  const double ld = a * std::sqrt(3.0) / 4, la = a / 2;
  const double sum = 8 * ld * (E / 9 + G * (1.0 / 3) * (2.0 / 3)) + 2 * la * E;
  const double V = A * (8 * ld + 6 * la) / 3;
  EXPECT_NEAR(m.volume[centre], V, 1e-15);
  EXPECT_NEAR(s.stress[centre].zz, -A * eps * sum / V, 1e-3 * A * eps * sum / V);
}

// Appendix A: the standard law's vertical stiffness of a two-layer cell.
TEST(AppendixA, DenseCellVerticalForce) {
  const double E = 1e9, nu = 0.25, G = E / (2 * (1 + nu)), R = 0.01, delta_v = 1e-7;
  for (double theta : {0.0, pi / 6, pi / 4, pi / 3}) {
    // Case 2: upper sphere on two lower ones at ±θ from vertical, L0 = 2R, A* = (A/2)/cos θ
    // with A = 2R (the 2D section per sphere, as in the paper).
    Packing p;
    p.box.size = {1, 1, 1};
    const Vec3 top{0.5, 0.5, 0.5};
    p.position = {top, top + Vec3{2 * R * std::sin(theta), 0, -2 * R * std::cos(theta)},
                  top + Vec3{-2 * R * std::sin(theta), 0, -2 * R * std::cos(theta)}};
    p.radius = {R, R, R};
    BondList b;
    b.i = {0, 0};
    b.j = {1, 2};
    b.initial_length = {2 * R, 2 * R};
    b.initial_overlap = {0, 0};
    ModelOptions o;
    o.law.poisson_term = o.law.shear_term = false;
    const double a_star = R / std::cos(theta);
    UcsModel m = make_ucs_model(p, b, {a_star, a_star}, Material{E, nu, 2500}, o);
    DemState s = initial_state(m);
    const double delta_star = delta_v * std::cos(theta);  // δ_v* = δ_v cos θ
    s.u[0] = {0, 0, -delta_star};
    s.v[0] = {0, 0, -delta_star};
    evaluate_bond_forces(m, s, 1.0);       // the tangential spring sees the whole motion at once
    const double vertical = s.force[0].z;  // pushes the upper sphere back up
    EXPECT_NEAR(
        vertical,
        E * delta_v * std::pow(std::cos(theta), 2) + G * delta_v * std::pow(std::sin(theta), 2),
        2e-4 * E * delta_v)
        << "theta " << theta;
  }
  // Case 1 (cartesian): F_v = k_n δ_v = E δ_v with A = 2R, L0 = 2R (two_spheres has E = 2 GPa).
  UcsModel m = two_spheres({0, 0, -2 * R}, 2 * R, false, false);
  DemState s = initial_state(m);
  s.u[0] = {0, 0, -delta_v};
  evaluate_bond_forces(m, s, 0.0);
  EXPECT_NEAR(s.force[0].z, 2e9 * delta_v, 1e-6 * 2e9 * delta_v);
}
