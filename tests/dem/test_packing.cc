#include <gtest/gtest.h>

#include "dem/packing.h"

using namespace demfem;
using namespace demfem::dem;

TEST(Packing, CartesianPaperSpecimenHas132651Spheres) {
  const Packing p = cartesian_packing({{0.5, 0.5, 0.5}}, 0.01, 0.01);
  EXPECT_EQ(p.size(), 132651u);
  EXPECT_DOUBLE_EQ(p.position.back().x, 0.5);
  EXPECT_DOUBLE_EQ(p.radius.front(), 0.005);
}

TEST(Packing, StaggeredPaperSpecimenHas33201Spheres) {
  const Packing p = staggered_packing({{0.5, 0.5, 0.5}}, 0.02, 0.02);
  EXPECT_EQ(p.size(), 33201u);  // 26^3 + 25^3
}

TEST(Packing, NonIntegerLatticeIsRefused) {
  EXPECT_THROW(cartesian_packing({{0.5, 0.5, 0.5}}, 0.03, 0.03), std::invalid_argument);
}

#include "dem/bonds.h"

TEST(Bonds, CartesianCubeHasAxisBondsOnly) {
  const Packing p = cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01);  // 6^3 spheres
  const BondList b = find_bonds(p, 1e-6);
  EXPECT_EQ(b.size(), 3u * 5 * 6 * 6);
  for (std::size_t k = 0; k < b.size(); ++k) {
    EXPECT_NEAR(b.initial_length[k], 0.01, 1e-15);
    EXPECT_NEAR(b.initial_overlap[k], 0.0, 1e-15);
  }
}

TEST(Bonds, StaggeredPaperCubeHasCoordinationAbout13) {
  const Packing p = staggered_packing({{0.5, 0.5, 0.5}}, 0.02, 0.02);
  const BondList b = find_bonds(p, 1e-6);
  // corner-corner axis bonds + centre-centre axis bonds + 8 diagonals per centre
  EXPECT_EQ(b.size(), 3u * 25 * 26 * 26 + 3u * 24 * 25 * 25 + 8u * 25 * 25 * 25);
  const double mean = 2.0 * b.size() / p.size();
  EXPECT_NEAR(mean, 13.29, 0.01);
  // body-diagonal neighbours overlap by 2 R - a sqrt(3)/2
  std::size_t overlapping = 0;
  for (double g : b.initial_overlap)
    if (g > 1e-9) {
      ++overlapping;
      EXPECT_NEAR(g, 0.02 - 0.02 * std::sqrt(3.0) / 2, 1e-12);
    }
  EXPECT_EQ(overlapping, 8u * 25 * 25 * 25);
}
