// The authors' reading (docs/kratos-reading.md): each of its choices against a hand-computed
// value, the components' resolution, and the eigenvalue routines of the stability analysis.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "dem/area_models.h"
#include "dem/arnoldi.h"
#include "dem/contact_law.h"
#include "dem/explicit_solver.h"
#include "dem/stability.h"

using namespace demfem;
using namespace demfem::dem;

namespace {
constexpr double pi = 3.14159265358979323846;

// Two spheres of radius 5 mm along z, one bond of area A.
UcsModel two_spheres(const ModelOptions& o, double area = 1e-4) {
  Packing p;
  p.box.size = {1, 1, 1};
  p.position = {{0.5, 0.5, 0.5}, {0.5, 0.5, 0.51}};
  p.radius = {0.005, 0.005};
  BondList b;
  b.i = {0};
  b.j = {1};
  b.initial_length = {norm(p.position[1] - p.position[0])};  // exactly, so that F = 0 at rest
  b.initial_overlap = {0.0};
  return make_ucs_model(p, b, {area}, Material{2e9, 0.25, 2500}, o);
}
}  // namespace

// α(11) = 1.40727: a skin sphere with n bonds gets α(11) n / 11 (§2).
TEST(KratosReading, SkinAlphaIsTheElevenFaceValueScaledByN) {
  EXPECT_NEAR(skin_alpha(11), 1.40727, 1e-12);
  EXPECT_NEAR(skin_alpha(5), 1.40727 * 5.0 / 11.0, 1e-12);
}

// §1: the table at integer n is the linear interpolation (5: 2.60892, 7: 1.78192), and the
// authors' 1.15 outside 4..20.
TEST(KratosReading, AlphaTableAtIntegerFaceCounts) {
  EXPECT_NEAR(alpha_for_face_count(5, AlphaOutsideTable::clamp), 2.60892, 1e-5);
  EXPECT_NEAR(alpha_for_face_count(7, AlphaOutsideTable::clamp), 1.78192, 1e-5);
  EXPECT_NEAR(alpha_for_face_count(14, AlphaOutsideTable::clamp), 1.29542, 1e-5);
  EXPECT_DOUBLE_EQ(alpha_for_face_count(25, AlphaOutsideTable::constant_1_15), 1.15);
  EXPECT_DOUBLE_EQ(alpha_for_face_count(20, AlphaOutsideTable::constant_1_15), 1.20657);
}

// On a 3x3x3 cartesian lattice of d = 1 cm with the skin = the centres on a face: every end of a
// face sphere (5 bonds) gets α(11)·(5/11)·4πR²/5 = 1.40727 π d²/11 = 0.402 d² with the older gate
// (n >= 4); the centre sphere (6 bonds) gets α(6) 4πR²/6 = d², the cube face exactly. A bond
// between the centre and a face sphere takes the inner end's d²; between two skin spheres the
// mean of two skin ends (the older copies' hand figure of issue 15).
TEST(KratosReading, CartesianSkinAreasByHand) {
  const double d = 0.01;
  Packing p = cartesian_packing({{2 * d, 2 * d, 2 * d}}, d, d);
  BondList b = find_bonds(p, 1e-6);
  const std::vector<char> skin = skin_spheres(p, b, SkinRule::centre, 0.05);
  AreaOptions o;
  o.boundary = AlphaBoundary::skin_formula;
  o.combine = AreaCombine::inner_end;
  o.min_faces = 4;
  const std::vector<double> area = bond_areas(p, b, o, skin);
  const double skin_area = 1.40727 * pi * d * d / 11.0;
  int inner_skin = 0, face_face = 0, below_gate = 0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    const int i = b.i[k], j = b.j[k];
    const bool centre = !skin[i] || !skin[j];
    const int ni = coordination(b, p.size())[i], nj = coordination(b, p.size())[j];
    if (centre) {  // α(6) = 1.90986 is 6/π to the table's five digits
      EXPECT_NEAR(area[k], 1.90986 * pi * d * d / 6, 1e-12 * d * d);
      ++inner_skin;
    } else if (ni == 5 && nj == 5) {
      EXPECT_NEAR(area[k], skin_area, 1e-12 * d * d);
      ++face_face;
    } else {
      ++below_gate;  // edges (4 bonds) and corners (3): gate 4 corrects edges, not corners
    }
  }
  EXPECT_EQ(inner_skin, 6);
  EXPECT_EQ(face_face, 0);  // on 3³ no two face centres are bonded; the edges are
  EXPECT_GT(below_gate, 0);
  // The newer gate (n >= 6): the skin spheres keep the initial area π ((R1 + R2)/2)².
  o.min_faces = 6;
  const std::vector<double> gated = bond_areas(p, b, o, skin);
  for (std::size_t k = 0; k < b.size(); ++k)
    if (skin[b.i[k]] && skin[b.j[k]]) {
      EXPECT_NEAR(gated[k], pi * d * d / 4, 1e-15);
    }
}

TEST(KratosReading, InnerEndRuleOnlyForMixedBonds) {
  EXPECT_DOUBLE_EQ(combine_bond_ends(2.0, 4.0, false, true, AreaCombine::inner_end), 2.0);
  EXPECT_DOUBLE_EQ(combine_bond_ends(2.0, 4.0, true, false, AreaCombine::inner_end), 4.0);
  EXPECT_DOUBLE_EQ(combine_bond_ends(2.0, 4.0, true, true, AreaCombine::inner_end), 3.0);
  EXPECT_DOUBLE_EQ(combine_bond_ends(2.0, 4.0, false, false, AreaCombine::inner_end), 3.0);
  EXPECT_DOUBLE_EQ(combine_bond_ends(2.0, 4.0, false, true, AreaCombine::mean), 3.0);
}

// §5: one bond of 1 cm² gives V = A l / 3 = 1e-4 · 5e-3 / 3 = 1.67e-7 m³ per sphere, less than
// the sphere's 5.24e-7 m³: the floor lifts it to the sphere volume, and the mass ρ V follows.
TEST(KratosReading, VolumeFlooredAtTheSphereVolume) {
  ModelOptions o;
  const UcsModel plain = two_spheres(o);
  EXPECT_NEAR(plain.volume[0], 1e-4 * 0.005 / 3, 1e-20);
  o.volume_floor = VolumeFloor::sphere;
  o.mass = MassModel::representative;
  const UcsModel floored = two_spheres(o);
  const double sphere = 4.0 / 3.0 * pi * 0.005 * 0.005 * 0.005;
  EXPECT_NEAR(floored.volume[0], sphere, 1e-20);
  EXPECT_NEAR(floored.mass[0], 2500 * sphere, 1e-15);
}

// §7: of each off-diagonal pair, the one larger in magnitude, its sign kept.
TEST(KratosReading, MaxMagnitudeSymmetrisation) {
  const std::array<double, 9> t = {1, 2, -7, -3, 4, 5, 6, 0.5, 9};  // row-major T_ab
  const SymTensor s = max_magnitude_symmetric(t);
  EXPECT_EQ(s.xx, 1);
  EXPECT_EQ(s.yy, 4);
  EXPECT_EQ(s.zz, 9);
  EXPECT_EQ(s.xy, -3);  // T_xy = 2, T_yx = −3
  EXPECT_EQ(s.xz, -7);  // T_xz = −7, T_zx = 6
  EXPECT_EQ(s.yz, 5);   // T_yz = 5, T_zy = 0.5
}

// §10: along z the local axes are x and y; A τ = (2, 1, 0), previous spring (5, −1, 0): the
// correction (−3, 2, 0) is clipped to (−2, 1, 0) component by component.
TEST(KratosReading, ShearCorrectionClippedPerLocalComponent) {
  const auto axes = contact_local_axes({0, 0, 1});
  EXPECT_NEAR(axes[0].x, 1, 1e-15);
  EXPECT_NEAR(axes[1].y, 1, 1e-15);
  const Vec3 f =
      component_clipped_shear_force({0.5, 0.25, 0}, 1.0, {2, 1, 0}, {5, -1, 0}, {0, 0, 1});
  EXPECT_NEAR(f.x, 0.5 - 2, 1e-15);
  EXPECT_NEAR(f.y, 0.25 + 1, 1e-15);
  EXPECT_NEAR(f.z, 0, 1e-15);
  // Within the bound nothing is clipped: Eq. 18 as it is.
  const Vec3 g = component_clipped_shear_force({0, 0, 0}, 1.0, {2, 1, 0}, {1.5, 0.5, 0}, {0, 0, 1});
  EXPECT_NEAR(g.x, 0.5, 1e-15);
  EXPECT_NEAR(g.y, 0.5, 1e-15);
  // The local axes are orthonormal and across n for any direction.
  for (const Vec3 n : {Vec3{0.6, 0.8, 0}, Vec3{0, 0.6, 0.8}, Vec3{0.48, 0.6, 0.64}}) {
    const auto e = contact_local_axes(n);
    EXPECT_NEAR(dot(e[0], n), 0, 1e-15);
    EXPECT_NEAR(dot(e[1], n), 0, 1e-15);
    EXPECT_NEAR(dot(e[0], e[1]), 0, 1e-15);
    EXPECT_NEAR(norm(e[0]), 1, 1e-15);
    EXPECT_NEAR(norm(e[1]), 1, 1e-15);
  }
}

// §8: a line skin(0) – skin(1) – inner(2): sphere 1 takes 2's stress in the first pass, sphere 0
// (no inner neighbour) from 1 in the second, so both end up with the inner sphere's.
TEST(KratosReading, SkinStressFromTheFirstInnerNeighbour) {
  Packing p;
  p.box.size = {0.03, 0.01, 0.01};
  p.position = {{0.0, 0.005, 0.005}, {0.01, 0.005, 0.005}, {0.02, 0.005, 0.005}};
  p.radius = {0.005, 0.005, 0.005};
  BondList b;
  b.i = {0, 1};
  b.j = {1, 2};
  b.initial_length = {0.01, 0.01};
  b.initial_overlap = {0, 0};
  ModelOptions o;
  o.skin_stress = SkinStress::inner_neighbour;
  UcsModel m = make_ucs_model(p, b, {1e-4, 1e-4}, Material{1e9, 0.2, 2500}, o);
  m.skin = {1, 1, 0};  // the test's own skin flags (in this thin box every ball reaches a face)
  choose_stress_donors(m);
  EXPECT_EQ(m.stress_donor[0], 2);
  EXPECT_EQ(m.stress_donor[1], 2);
  EXPECT_EQ(m.stress_donor[2], -1);
  std::vector<SymTensor> stress = {{1, 0, 0, 0, 0, 0}, {2, 0, 0, 0, 0, 0}, {3, 0, 0, 0, 0, 0}};
  take_donor_stresses(m, stress);
  EXPECT_EQ(stress[0].xx, 3);
  EXPECT_EQ(stress[1].xx, 3);
  EXPECT_EQ(stress[2].xx, 3);
}

// §13: 0.34 √(m / (E π R)), halved with rotations.
TEST(KratosReading, TimeStepEstimate) {
  ModelOptions o;
  const UcsModel m = two_spheres(o);
  const double expected = 0.34 * std::sqrt(m.mass[0] / (2e9 * pi * 0.005));
  EXPECT_NEAR(kratos_time_step(m), expected, 1e-15);
  o.law.rotations = true;
  EXPECT_NEAR(kratos_time_step(two_spheres(o)), 0.5 * expected, 1e-15);
}

// §12: F (1 − D sign(F v)) per component.
TEST(KratosReading, GlobalDamping) {
  const Vec3 f = global_damping_force(0.25, {4, 4, 4}, {1, -1, 0});
  EXPECT_DOUBLE_EQ(f.x, 3);  // pushes along v: loses D
  EXPECT_DOUBLE_EQ(f.y, 5);  // pushes against v: gains D
  EXPECT_DOUBLE_EQ(f.z, 4);
}

// The components a run resolves to, by name (summary.json's dem.components).
TEST(LawComponents, ResolvedByName) {
  ModelOptions o;
  BondKernel k = resolve_bond_kernel(o);
  EXPECT_EQ(k.normal, "poisson");
  EXPECT_EQ(k.tangential, "stress");
  EXPECT_EQ(k.skin_terms, "keep");
  EXPECT_EQ(k.symmetrisation, "mean");
  EXPECT_EQ(k.rotation, "off");
  EXPECT_EQ(k.dashpot, "off");
  o.shear_clip = ShearClip::component;
  o.symmetrisation = Symmetrisation::max_magnitude;
  o.law.rotations = true;
  o.rotational_spring_factor = 1;
  o.bond_damping_ratio = 0.2;
  o.skin_extra_terms = false;
  k = resolve_bond_kernel(o);
  EXPECT_EQ(k.tangential, "stress_component_clip");
  EXPECT_EQ(k.skin_terms, "skip");
  EXPECT_EQ(k.symmetrisation, "max_magnitude");
  EXPECT_EQ(k.rotation, "springs");
  EXPECT_EQ(k.dashpot, "dashpot");
  o.law.shear_term = false;
  EXPECT_EQ(resolve_bond_kernel(o).tangential, "spring");
  o.law.rotations = false;
  EXPECT_THROW(resolve_bond_kernel(o), std::invalid_argument);  // springs without rotations
}

// §12: sphere 1 moves away at 1 mm/s and slides at 2 mm/s: the dashpot's force on sphere 0 is
// c_n v_n + c_t v_t with c = 2 γ √(m* k), m* = m/2.
TEST(LawComponents, BondDashpot) {
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;
  o.bond_damping_ratio = 0.3;
  const UcsModel m = two_spheres(o);
  DemState s = initial_state(m);
  s.v[1] = {2e-3, 0, 1e-3};
  evaluate_bond_forces(m, s, 0.0);
  const double reduced = 0.5 * m.mass[0];
  const double cn = 2 * 0.3 * std::sqrt(reduced * m.kn[0]),
               ct = 2 * 0.3 * std::sqrt(reduced * m.kt[0]);
  EXPECT_NEAR(s.force[0].z, cn * 1e-3, 1e-12 * cn);
  EXPECT_NEAR(s.force[0].x, ct * 2e-3, 1e-12 * ct);
  EXPECT_NEAR(s.force[1].x, -ct * 2e-3, 1e-12 * ct);
  EXPECT_EQ(s.stress[0].zz, 0.0);  // the dashpot is not in Eq. 10
}

// §11: sphere 1 spins about x (bending) and z (torsion) for one step: the moment on sphere 0 is
// k θ with k_b = E I / L0 · (R1 + R2)/L0, k_t = G J / L0 · (R1 + R2)/L0, I = A²/(4π), J = 2 I,
// plus (about x) the moment l n × F_t of the tangential spring the spin slides: F_t = k_t l ω dt.
TEST(LawComponents, RotationalSprings) {
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = false;
  o.law.rotations = true;
  o.rotational_spring_factor = 1;
  const UcsModel m = two_spheres(o);
  DemState s = initial_state(m);
  s.omega[1] = {1.0, 0, 2.0};
  const double dt = 1e-6;
  evaluate_bond_forces(m, s, dt);
  const double A = 1e-4, I = A * A / (4 * pi), L0 = 0.01, G = 2e9 / 2.5;
  EXPECT_NEAR(m.bending_stiffness[0], 2e9 * I / L0, 1e-12);
  const double l = 0.005, kt = A * G / L0;
  EXPECT_NEAR(s.moment[0].x, 2e9 * I / L0 * dt - l * kt * l * 1.0 * dt, 1e-18);
  EXPECT_NEAR(s.moment[0].z, G * 2 * I / L0 * 2 * dt, 1e-18);
  EXPECT_NEAR(s.moment[1].z, -G * 2 * I / L0 * 2 * dt, 1e-18);
}

// A 6x6 real matrix with eigenvalues 0.9 ± 0.3i, 0.5, 0.4, −0.2, 0.1, in a rotated basis.
TEST(Arnoldi, KnownComplexPair) {
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(6, 6);
  D(0, 0) = 0.9;
  D(0, 1) = -0.3;
  D(1, 0) = 0.3;
  D(1, 1) = 0.9;
  D(2, 2) = 0.5;
  D(3, 3) = 0.4;
  D(4, 4) = -0.2;
  D(5, 5) = 0.1;
  Eigen::MatrixXd M(6, 6);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) M(r, c) = (r == c ? 2.0 : 0.0) + std::sin(1.0 + 3 * r + 7 * c);
  const Eigen::MatrixXd Q = M.householderQr().householderQ();  // orthogonal
  const Eigen::MatrixXd A = Q * D * Q.transpose();
  ArnoldiOptions o;
  o.wanted = 3;
  o.krylov = 6;
  const ArnoldiResult r =
      leading_eigenpairs([&](const Eigen::VectorXd& x) { return Eigen::VectorXd(A * x); },
                         Eigen::VectorXd::Ones(6), o);
  ASSERT_GE(r.pairs.size(), 3u);
  EXPECT_NEAR(std::abs(r.pairs[0].value - std::complex<double>(0.9, 0.3)) *
                  std::abs(r.pairs[0].value - std::complex<double>(0.9, -0.3)),
              0, 1e-10);
  EXPECT_NEAR(std::abs(r.pairs[0].value), std::sqrt(0.9), 1e-10);
  EXPECT_NEAR(std::conj(r.pairs[0].value).imag(), -r.pairs[0].value.imag(), 0);
  EXPECT_NEAR(std::abs(r.pairs[1].value - std::conj(r.pairs[0].value)), 0, 1e-10);
  EXPECT_NEAR(r.pairs[2].value.real(), 0.5, 1e-10);
  EXPECT_NEAR(r.pairs[2].value.imag(), 0, 1e-10);
}

// On a larger operator the restarts converge the leading pair with a small Krylov space.
TEST(Arnoldi, RestartsConvergeTheLeadingPair) {
  const int n = 200;
  Eigen::VectorXd diag(n);
  for (int i = 0; i < n; ++i) diag(i) = 0.5 * double(i) / n;  // bulk in [0, 0.5)
  auto apply = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd y = diag.cwiseProduct(x);
    // A rotation block on the first two coordinates: 0.95 e^{±0.2 i}.
    y(0) = 0.95 * (std::cos(0.2) * x(0) - std::sin(0.2) * x(1));
    y(1) = 0.95 * (std::sin(0.2) * x(0) + std::cos(0.2) * x(1));
    return y;
  };
  ArnoldiOptions o;
  o.wanted = 2;
  o.krylov = 12;
  o.max_restarts = 20;
  o.tolerance = 1e-8;
  const ArnoldiResult r = leading_eigenpairs(apply, Eigen::VectorXd::Ones(n), o);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(std::abs(r.pairs[0].value), 0.95, 1e-8);
  EXPECT_NEAR(std::abs(std::arg(r.pairs[0].value)), 0.2, 1e-8);
}

// The measured growth of a synthetic history: ln |u| rising by 0.01 per step at the end.
TEST(Stability, MeasuredGrowthFromTheHistory) {
  std::vector<ExplicitResult::Check> h;
  for (long s = 20; s <= 2000; s += 20)
    h.push_back({s, 1e-5 * std::exp(s > 1000 ? 0.01 * double(s - 1000) : 0.0), 0.0});
  EXPECT_NEAR(measured_growth_per_step(h, 1e-3), 0.01, 1e-12);
  // an explosion within two checks shows no slope: not measurable, never a growth of 0
  const std::vector<ExplicitResult::Check> short_history{{20, 1e-9, 0.0}, {40, 1e3, 0.0}};
  EXPECT_TRUE(std::isnan(measured_growth_per_step(short_history, 0.02)));
}
