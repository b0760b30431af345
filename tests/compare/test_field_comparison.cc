// The field comparison against hand-made fields: a known rigid motion, linear fields whose
// neighbour strain is exact, and a DEM field off by a known factor.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/errors.h"
#include "compare/field_comparison.h"

namespace demfem::compare {
namespace {

// n³ cartesian lattice of spacing h in [0, (n−1)h]³ with bonds to the 6 nearest and the 12
// face-diagonal neighbours (so that many bonds are inclined).
struct Lattice {
  std::vector<Vec3> position;
  std::vector<std::array<std::int64_t, 2>> bonds;
  Vec3 box;
};

Lattice lattice(int n, double h) {
  Lattice l;
  auto id = [n](int i, int j, int k) { return std::int64_t((k * n + j) * n + i); };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) l.position.push_back({i * h, j * h, k * h});
  const int offsets[9][3] = {{1, 0, 0}, {0, 1, 0},  {0, 0, 1}, {1, 1, 0}, {1, -1, 0},
                             {1, 0, 1}, {1, 0, -1}, {0, 1, 1}, {0, 1, -1}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& o : offsets) {
          const int a = i + o[0], b = j + o[1], c = k + o[2];
          if (a < 0 || b < 0 || c < 0 || a >= n || b >= n || c >= n) continue;
          l.bonds.push_back({id(i, j, k), id(a, b, c)});
        }
  l.box = {(n - 1) * h, (n - 1) * h, (n - 1) * h};
  return l;
}

// The UCS field of the continuum: ε_zz = −e, ε_xx = ε_yy = ν e about the centre c.
Vec3 ucs_displacement(Vec3 x, Vec3 c, double e, double nu) {
  return {nu * e * (x.x - c.x), nu * e * (x.y - c.y), -e * (x.z - c.z)};
}

struct Fields {
  DiscreteField dem;
  ContinuumField fem;
};

Fields ucs_fields(const Lattice& l, double e, double nu, double E, double dem_factor,
                  RigidMotion rigid) {
  Fields f;
  const Vec3 c = 0.5 * l.box;
  const double szz = -E * e;
  const Tensor3 strain{nu * e, 0, 0, 0, nu * e, 0, 0, 0, -e};
  const Tensor3 stress{0, 0, 0, 0, 0, 0, 0, 0, szz};
  for (const Vec3& x : l.position) {
    const Vec3 u = ucs_displacement(x, c, e, nu);
    f.fem.position.push_back(x);
    f.fem.displacement.push_back(u);
    f.fem.strain.push_back(strain);
    f.fem.stress.push_back(stress);
    f.dem.position.push_back(x);
    f.dem.displacement.push_back(dem_factor * u + rigid.at(x));
    Tensor3 s = stress;
    for (double& v : s) v *= dem_factor;
    f.dem.stress.push_back(s);
    f.dem.radius.push_back(0.5 * (l.box.x / 4));
  }
  f.dem.bonds = l.bonds;
  for (const auto& [i, j] : l.bonds) {
    const Vec3 d = l.position[j] - l.position[i];
    const bool inclined = std::abs(d.z) > 1e-12 && std::hypot(d.x, d.y) > 1e-12;
    f.dem.bond_inclined.push_back(inclined);
    f.dem.bond_nu.push_back(inclined ? nu : 0.0);
  }
  return f;
}

TEST(FieldComparison, RigidMotionIsRecoveredExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> x(50), d(50);
  const RigidMotion truth{{1e-4, -2e-4, 3e-5}, {2e-5, -1e-5, 4e-5}};
  for (std::size_t i = 0; i < x.size(); ++i) {
    x[i] = {u(rng), 2 * u(rng), 0.5 * u(rng)};
    d[i] = truth.at(x[i]);
  }
  const RigidMotion fit = fit_rigid_motion(x, d);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(fit.translation[k], truth.translation[k], 1e-16);
    EXPECT_NEAR(fit.rotation[k], truth.rotation[k], 1e-16);
  }
}

TEST(FieldComparison, RigidMotionOfAPureStrainAboutTheCentroidIsZero) {
  const Lattice l = lattice(5, 0.1);
  std::vector<Vec3> d;
  for (const Vec3& x : l.position) d.push_back(ucs_displacement(x, 0.5 * l.box, 1e-4, 0.3));
  const RigidMotion fit = fit_rigid_motion(l.position, d);
  EXPECT_NEAR(norm(fit.translation), 0, 1e-18);
  EXPECT_NEAR(norm(fit.rotation), 0, 1e-18);
}

TEST(FieldComparison, NeighbourStrainIsExactForALinearField) {
  const Lattice l = lattice(4, 0.1);
  // u = G x with a non-symmetric G: the strain is its symmetric part, the rotation drops out
  const double g[3][3] = {{1e-4, 3e-5, -2e-5}, {-1e-5, -2e-4, 5e-5}, {4e-5, 1e-5, 3e-4}};
  std::vector<Vec3> u;
  for (const Vec3& x : l.position)
    u.push_back({g[0][0] * x.x + g[0][1] * x.y + g[0][2] * x.z,
                 g[1][0] * x.x + g[1][1] * x.y + g[1][2] * x.z,
                 g[2][0] * x.x + g[2][1] * x.y + g[2][2] * x.z});
  std::vector<char> valid;
  const std::vector<Tensor3> e = neighbour_strain(l.position, u, l.bonds, valid);
  for (std::size_t s = 0; s < e.size(); ++s) {
    ASSERT_TRUE(valid[s]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[s][3 * r + c], 0.5 * (g[r][c] + g[c][r]), 1e-18);
  }
}

TEST(FieldComparison, CoplanarNeighboursGiveNoStrain) {
  const std::vector<Vec3> x{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<Vec3> u(3);
  std::vector<char> valid;
  neighbour_strain(x, u, {{0, 1}, {0, 2}}, valid);
  EXPECT_EQ(valid[0], 0);
}

TEST(FieldComparison, ExactDemFieldUnderRigidMotionHasNoError) {
  const Lattice l = lattice(6, 0.02);
  const RigidMotion rigid{{2e-6, -1e-6, 5e-6}, {1e-5, 2e-5, -3e-5}};
  const Fields f = ucs_fields(l, 1e-4, 0.25, 1e9, 1.0, rigid);
  const FieldComparison c = compare_fields(f.dem, f.fem, {l.box, 1.0});
  EXPECT_NEAR(c.displacement_error_l2, 0, 1e-9);
  EXPECT_NEAR(c.displacement_error_max, 0, 1e-9);
  EXPECT_NEAR(c.strain_error_l2, 0, 1e-8);
  EXPECT_NEAR(c.stress_error_l2, 0, 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.rigid.rotation[k], rigid.rotation[k], 1e-15);
  // Eq. 26 on the FE field: ν to first order in the strain
  EXPECT_NEAR(c.nu_field_fem_mean, 0.25, 1e-3);
  for (double r : c.platen_profile.strain_zz_ratio) EXPECT_NEAR(r, 1.0, 1e-6);
  for (double r : c.platen_profile.stress_zz_ratio) EXPECT_NEAR(r, 1.0, 1e-12);
}

TEST(FieldComparison, DemFieldTenPercentTooLargeGivesTenPercentErrors) {
  const Lattice l = lattice(7, 0.02);
  const Fields f = ucs_fields(l, 1e-4, 0.2, 1e9, 1.1, {});
  const FieldComparison c = compare_fields(f.dem, f.fem, {l.box, 1.0});
  EXPECT_NEAR(c.displacement_error_l2, 0.1, 1e-9);
  EXPECT_NEAR(c.displacement_error_max, 0.1, 1e-9);
  EXPECT_NEAR(c.displacement_error_l2_interior, 0.1, 1e-9);
  EXPECT_NEAR(c.strain_error_l2, 0.1, 1e-8);
  EXPECT_NEAR(c.stress_error_l2, 0.1, 1e-12);
  EXPECT_NEAR(c.stress_zz_mean_error, 0.1, 1e-12);
  // 7 planes 0.02 apart, diameter 0.03 (radius = box/8): interior = one diameter from each
  // face, the planes at 0.04, 0.06, 0.08: 27 spheres
  EXPECT_EQ(c.interior_spheres, 27);
  for (double r : c.platen_profile.strain_zz_ratio) EXPECT_NEAR(r, 1.1, 1e-6);
  EXPECT_NEAR(c.nu_field_mean, 0.2, 1e-12);
  EXPECT_GT(c.nu_field_bonds, 0);
}

TEST(FieldComparison, ProfilesBinByHalfDiameterFromTheNearerFace) {
  const Lattice l = lattice(7, 0.02);  // planes at 0, 0.02, ..., 0.12; diameter 0.03
  const Fields f = ucs_fields(l, 1e-4, 0.2, 1e9, 1.0, {});
  const FieldComparison c = compare_fields(f.dem, f.fem, {l.box, 1.0});
  // distances from the nearer platen 0, 0.02, 0.04, 0.06 -> bins of 0.015: 0, 1, 3, 4
  ASSERT_EQ(c.platen_profile.distance.size(), 4u);
  EXPECT_NEAR(c.platen_profile.distance[1], 0.015, 1e-15);
  EXPECT_EQ(c.platen_profile.count[0], 2 * 49);
  EXPECT_EQ(c.platen_profile.count[3], 49);
}

TEST(FieldComparison, NoInteriorSpheresGiveNoInteriorFigureRatherThanZero) {
  const Lattice l = lattice(4, 0.02);
  const Fields f = ucs_fields(l, 1e-4, 0.2, 1e9, 1.1, {});
  const FieldComparison c = compare_fields(f.dem, f.fem, {l.box, 10.0});
  EXPECT_EQ(c.interior_spheres, 0);
  EXPECT_TRUE(std::isnan(c.displacement_error_l2_interior));
  EXPECT_TRUE(std::isnan(c.stress_error_l2_interior));
  EXPECT_NEAR(c.displacement_error_l2, 0.1, 1e-9);
}

TEST(FieldComparison, BadFieldsAreRefused) {
  const Lattice l = lattice(3, 0.1);
  Fields f = ucs_fields(l, 1e-4, 0.2, 1e9, 1.0, {});
  Fields outside = f;
  outside.dem.position[2].x = outside.fem.position[2].x = 1.0;  // box is 0.2 wide
  EXPECT_THROW(compare_fields(outside.dem, outside.fem, {l.box, 1.0}), FileError);
  Fields no_radius = f;
  no_radius.dem.radius[0] = 0;
  EXPECT_THROW(compare_fields(no_radius.dem, no_radius.fem, {l.box, 1.0}), FileError);
  Fields nan_centre = f;
  nan_centre.fem.position[1].y = std::nan("");
  EXPECT_THROW(compare_fields(nan_centre.dem, nan_centre.fem, {l.box, 1.0}), FileError);
}

TEST(FieldComparison, DifferentCentresAreRefused) {
  const Lattice l = lattice(3, 0.1);
  Fields f = ucs_fields(l, 1e-4, 0.2, 1e9, 1.0, {});
  f.fem.position[4].x += 1e-3;
  EXPECT_THROW(compare_fields(f.dem, f.fem, {l.box, 1.0}), FileError);
  f.fem.position.pop_back();
  EXPECT_THROW(compare_fields(f.dem, f.fem, {l.box, 1.0}), FileError);
}

}  // namespace
}  // namespace demfem::compare
