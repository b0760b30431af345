#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dem/random_packing.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// 0.1 m cube, d = 1 cm ± 20 % (uniform), compressed just past jamming: ≈ 1,600 spheres.
RandomPackingParameters small_box() {
  RandomPackingParameters p;
  p.box = Box{{0.1, 0.1, 0.1}};
  p.mean_diameter = 0.01;
  p.distribution = SizeDistribution::uniform;
  p.spread = 0.2;
  p.target_porosity = 0.30;
  p.seed = 7;
  return p;
}

const Packing& small_packing() {
  static const Packing packing = random_packing(small_box());
  return packing;
}

bool bitwise_equal(const Packing& a, const Packing& b) {
  return a.size() == b.size() &&
         std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)) == 0 &&
         std::memcmp(a.radius.data(), b.radius.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

// Tolerances: porosity within 0.01 of the target (the count correction aims at 0.2 %, the
// relaxation moves spheres onto the faces afterwards); contact coordination of a packing 0.06
// past jamming is 6.5–7.5 (isostatic 6 plus the excess contacts of the compression).
TEST(RandomPacking, SmallBoxPorosityAndCoordination) {
  const Packing& p = small_packing();
  const PackingStatistics s = packing_statistics(p, find_bonds(p, 0.0));
  EXPECT_NEAR(s.porosity_sphere_volume, 0.30, 0.01);
  EXPECT_GT(s.coordination_mean, 6.5);
  EXPECT_LT(s.coordination_mean, 7.5);
  EXPECT_NEAR(s.mean_diameter, 0.01, 1e-12);
  EXPECT_LT(s.overlap_max, 0.25);  // relaxed: no deep overlap left
}

TEST(RandomPacking, SmallBoxIsIsotropic) {
  const Packing& p = small_packing();
  const PackingStatistics s = packing_statistics(p, find_bonds(p, 0.0));
  for (double e : s.fabric_interior_eigenvalues) EXPECT_NEAR(e, 1.0 / 3.0, 0.02);
}

TEST(RandomPacking, SameSeedGivesBitwiseIdenticalPacking) {
  RandomPackingParameters p = small_box();
  p.box = Box{{0.05, 0.05, 0.05}};
  EXPECT_TRUE(bitwise_equal(random_packing(p), random_packing(p)));
}

TEST(RandomPacking, DifferentSeedsDiffer) {
  RandomPackingParameters p = small_box();
  p.box = Box{{0.05, 0.05, 0.05}};
  const Packing a = random_packing(p);
  p.seed = 8;
  const Packing b = random_packing(p);
  EXPECT_FALSE(bitwise_equal(a, b));
  EXPECT_EQ(b.seed, 8u);
  EXPECT_EQ(b.kind, "random");
}

TEST(RandomPacking, CentresInsideBoxAndOnEveryFace) {
  const Packing& p = small_packing();
  int on_face[3][2] = {};
  for (const Vec3& c : p.position)
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(c[k], 0.0);
      ASSERT_LE(c[k], p.box.size[k]);
      if (c[k] == 0.0) ++on_face[k][0];
      if (c[k] == p.box.size[k]) ++on_face[k][1];
    }
  // A face of 10 × 10 diameters holds about 100 spheres pressed onto it.
  for (int k = 0; k < 3; ++k)
    for (int side = 0; side < 2; ++side) EXPECT_GT(on_face[k][side], 50) << k << side;
}

TEST(RandomPacking, ConvergesToForceBalance) {
  RandomPackingReport report;
  RandomPackingParameters p = small_box();
  p.box = Box{{0.05, 0.05, 0.05}};
  random_packing(p, &report);
  EXPECT_TRUE(report.converged);
  EXPECT_LT(report.max_residual, p.force_tolerance);
}

TEST(RandomPacking, LognormalSampleMeanIsExact) {
  RandomPackingParameters p = small_box();
  p.distribution = SizeDistribution::lognormal;
  p.spread = 0.5;
  p.sphere_count = 5000;
  const std::vector<double> d = draw_diameters(p);
  ASSERT_EQ(d.size(), 5000u);
  double sum = 0, sum_log = 0, sum_log2 = 0;
  for (double x : d) {
    sum += x;
    sum_log += std::log(x);
    sum_log2 += std::log(x) * std::log(x);
  }
  EXPECT_NEAR(sum / d.size(), 0.01, 1e-15);
  const double mean_log = sum_log / d.size();
  EXPECT_NEAR(std::sqrt(sum_log2 / d.size() - mean_log * mean_log), 0.5, 0.02);
}

TEST(RandomPacking, DiscreteFractionsAreExact) {
  RandomPackingParameters p = small_box();
  p.distribution = SizeDistribution::discrete;
  p.discrete = {{0.01, 0.5}, {0.02, 0.3}, {0.005, 0.2}};
  p.sphere_count = 1000;
  const std::vector<double> d = draw_diameters(p);
  EXPECT_EQ(std::count(d.begin(), d.end(), 0.01), 500);
  EXPECT_EQ(std::count(d.begin(), d.end(), 0.02), 300);
  EXPECT_EQ(std::count(d.begin(), d.end(), 0.005), 200);
}

TEST(RandomPacking, BadParametersAreRefused) {
  RandomPackingParameters p = small_box();
  p.target_porosity = 1.5;
  EXPECT_THROW(random_packing(p), std::invalid_argument);
  p = small_box();
  p.distribution = SizeDistribution::discrete;
  EXPECT_THROW(random_packing(p), std::invalid_argument);
}

TEST(BallVolumeInBox, FacesEdgesCornersAndCaps) {
  const Box box{{1, 1, 1}};
  const double r = 0.1, full = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_DOUBLE_EQ(ball_volume_in_box({0.5, 0.5, 0.5}, r, box), full);
  EXPECT_NEAR(ball_volume_in_box({0.0, 0.5, 0.5}, r, box), full / 2, 1e-12);
  EXPECT_NEAR(ball_volume_in_box({0.5, 1.0, 0.0}, r, box), full / 4, 1e-6 * full);
  EXPECT_NEAR(ball_volume_in_box({1.0, 0.0, 1.0}, r, box), full / 8, 1e-6 * full);
  // Cap: centre 0.05 inside the face, cut height 0.05: V = full − π h²(3r − h)/3.
  const double h = 0.05;
  EXPECT_NEAR(ball_volume_in_box({0.5, 0.5, 0.05}, r, box), full - kPi * h * h * (3 * r - h) / 3,
              1e-14);
  // Edge with the centre inside both faces: two caps, less their shared wedge. Check against
  // a single cap when one face is only just touched.
  EXPECT_NEAR(ball_volume_in_box({0.05, 0.0999999, 0.5}, r, box),
              ball_volume_in_box({0.05, 0.5, 0.5}, r, box), 1e-6 * full);
}

// Three spheres of radius 1 cm in a 0.1 m cube, by hand: A on the face x = 0, B touching A
// along x, C overlapping B by 2 mm along y.
TEST(PackingStatistics, HandMadePacking) {
  Packing p;
  p.box = Box{{0.1, 0.1, 0.1}};
  const double r = 0.01;
  p.position = {{0.0, 0.05, 0.05}, {0.02, 0.05, 0.05}, {0.02, 0.068, 0.05}};
  p.radius = {r, r, r};
  const BondList bonds = find_bonds(p, 0.0);
  ASSERT_EQ(bonds.size(), 2u);
  const PackingStatistics s = packing_statistics(p, bonds);
  const double v = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_EQ(s.count, 3u);
  EXPECT_NEAR(s.porosity_full_spheres, 1 - 3 * v / 1e-3, 1e-12);
  EXPECT_NEAR(s.porosity_sphere_volume, 1 - 2.5 * v / 1e-3, 1e-12);
  // Lens of two equal balls at distance 1.8 cm: π (2r − d)² (d + 4r) / 12.
  const double d = 0.018, lens = kPi * (2 * r - d) * (2 * r - d) * (d + 4 * r) / 12;
  EXPECT_NEAR(s.porosity_overlap_corrected, 1 - (2.5 * v - lens) / 1e-3, 1e-12);
  EXPECT_DOUBLE_EQ(s.coordination_mean, 4.0 / 3.0);
  ASSERT_EQ(s.coordination_histogram.size(), 3u);
  EXPECT_EQ(s.coordination_histogram[1], 2u);
  EXPECT_EQ(s.coordination_histogram[2], 1u);
  EXPECT_DOUBLE_EQ(s.coordination_interior_mean, 1.5);  // B (2) and C (1); A is on a face
  EXPECT_NEAR(s.overlap_max, 0.2, 1e-12);               // 2 mm / 1 cm
  EXPECT_NEAR(s.overlap_mean, 0.1, 1e-12);              // (0 + 0.2) / 2
  EXPECT_DOUBLE_EQ(s.overlapping_bond_fraction, 0.5);
  EXPECT_DOUBLE_EQ(s.touching_bond_fraction, 0.5);
  // Bonds along x and y: fabric (1/2)(e_x e_x + e_y e_y).
  EXPECT_NEAR(s.fabric_eigenvalues[0], 0.0, 1e-12);
  EXPECT_NEAR(s.fabric_eigenvalues[1], 0.5, 1e-12);
  EXPECT_NEAR(s.fabric_eigenvalues[2], 0.5, 1e-12);
  EXPECT_NEAR(s.face_centre_fraction, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.face_cut_fraction, 1.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(s.volume_diameter, 0.02);
}

// The paper specimen's sizes in a 0.12 m box (200 spheres), seed 20, leave one sphere without a
// bond at the paper's gap tolerance 0.8 (so does the full specimen with seed 7: docs/packings.md,
// "Rattlers"); settle_rattlers moves that sphere, and only it, into contact with the first
// sphere on the line to its nearest neighbour.
TEST(RandomPacking, SettleRattlersGivesEverySphereABondAndMovesOnlyRattlers) {
  RandomPackingParameters p = paper_random_specimen();
  p.box = Box{{0.12, 0.12, 0.12}};
  p.sphere_count = 200;
  p.seed = 20;
  const Packing loose = random_packing(p);
  const std::vector<int> before =
      coordination(find_bonds(loose, p.bond_gap_tolerance), loose.size());
  std::vector<std::size_t> rattlers;
  for (std::size_t i = 0; i < loose.size(); ++i)
    if (before[i] == 0) rattlers.push_back(i);
  ASSERT_FALSE(rattlers.empty());  // the case this test is about
  p.settle_rattlers = true;
  RandomPackingReport report;
  const Packing settled = random_packing(p, &report);
  EXPECT_EQ(report.settled_rattlers, int(rattlers.size()));
  const std::vector<int> after =
      coordination(find_bonds(settled, p.bond_gap_tolerance), settled.size());
  for (std::size_t i = 0; i < settled.size(); ++i) {
    EXPECT_GT(after[i], 0) << "sphere " << i;
    const bool rattler = std::find(rattlers.begin(), rattlers.end(), i) != rattlers.end();
    if (!rattler) {
      EXPECT_EQ(settled.position[i].x, loose.position[i].x);
      EXPECT_EQ(settled.position[i].z, loose.position[i].z);
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(settled.position[i][k], 0.0);
      EXPECT_LE(settled.position[i][k], p.box.size[k]);
    }
  }
  // Touching, not overlapping: the moved sphere's smallest gap is zero to round-off.
  for (std::size_t i : rattlers) {
    double smallest = INFINITY;
    for (std::size_t k = 0; k < settled.size(); ++k)
      if (k != i)
        smallest = std::min(smallest, norm(settled.position[k] - settled.position[i]) -
                                          settled.radius[k] - settled.radius[i]);
    EXPECT_NEAR(smallest, 0.0, 1e-12);
  }
}
