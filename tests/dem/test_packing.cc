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
