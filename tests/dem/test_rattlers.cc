// Rattlers (dem/rattlers.h): spheres without a bond and pieces that miss a platen, on a lattice
// with hand-placed extra spheres.
#include <gtest/gtest.h>

#include "dem/bonds.h"
#include "dem/packing.h"
#include "dem/rattlers.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

// A 3x3x3 simple cubic lattice (d = 2 cm) with a caged small sphere in one cell (no bond: its
// centre is 1.73 cm from the cell's corners, more than 1 + 0.3 cm) and a bonded pair of small
// spheres in another cell (touching each other, 1.6 cm from the nearest corner).
Packing lattice_with_rattlers() {
  Packing p = cartesian_packing({{0.04, 0.04, 0.04}}, 0.02, 0.02);
  for (Vec3 x : {Vec3{0.01, 0.01, 0.01}, Vec3{0.03, 0.03, 0.028}, Vec3{0.03, 0.03, 0.034}}) {
    p.position.push_back(x);
    p.radius.push_back(0.003);
  }
  return p;
}

}  // namespace

TEST(Rattlers, UnbondedSpheresAndDetachedPiecesAreFound) {
  const Packing p = lattice_with_rattlers();
  const BondList bonds = find_bonds(p, 1e-6);
  const Rattlers r = find_rattlers(p, bonds, 0.05);
  EXPECT_EQ(r.spheres, (std::vector<std::size_t>{27, 28, 29}));
  EXPECT_EQ(r.unbonded, 1u);
  EXPECT_EQ(r.detached, 2u);
  EXPECT_EQ(r.pieces, 3u);  // the lattice, the caged sphere, the pair
  EXPECT_EQ(r.spanning_pieces, 1u);
  const double small = 0.003 * 0.003 * 0.003, big = 0.01 * 0.01 * 0.01;
  EXPECT_NEAR(r.volume_fraction, 3 * small / (27 * big + 3 * small), 1e-15);
}

TEST(Rattlers, RemovalKeepsTheLatticeAndItsBonds) {
  Packing p = lattice_with_rattlers();
  BondList bonds = find_bonds(p, 1e-6);
  const Rattlers r = find_rattlers(p, bonds, 0.05);
  remove_spheres(r, p, bonds);
  const Packing lattice = cartesian_packing({{0.04, 0.04, 0.04}}, 0.02, 0.02);
  const BondList expected = find_bonds(lattice, 1e-6);
  ASSERT_EQ(p.size(), 27u);
  EXPECT_EQ(bonds.i, expected.i);
  EXPECT_EQ(bonds.j, expected.j);
  EXPECT_EQ(bonds.initial_length, expected.initial_length);
  EXPECT_TRUE(find_rattlers(p, bonds, 0.05).spheres.empty());
}

TEST(Rattlers, APieceThatReachesOnePlatenOnlyIsDetached) {
  // Two columns of touching spheres: one from bottom to top, one only from the bottom halfway.
  Packing p;
  p.box.size = {0.1, 0.1, 0.04};
  for (double z : {0.0, 0.02, 0.04}) {
    p.position.push_back({0.0, 0.0, z});
    p.radius.push_back(0.01);
  }
  for (double z : {0.0, 0.02}) {
    p.position.push_back({0.1, 0.1, z});
    p.radius.push_back(0.01);
  }
  const Rattlers r = find_rattlers(p, find_bonds(p, 1e-6), 0.05);
  EXPECT_EQ(r.spheres, (std::vector<std::size_t>{3, 4}));
  EXPECT_EQ(r.detached, 2u);
  EXPECT_EQ(r.spanning_pieces, 1u);
  EXPECT_EQ(r.bottom_pieces, 2u);
  EXPECT_EQ(r.top_pieces, 1u);
  EXPECT_EQ(r.bottom_spheres, 2u);  // z = 0 in both columns
  EXPECT_EQ(r.top_spheres, 1u);
  EXPECT_TRUE(reaches_platen(p, 1, -1, 0.05) == false);
  EXPECT_TRUE(reaches_platen(p, 0, -1, 0.05));
}

TEST(Rattlers, APackingThatMissesThePlatensHasNoSpanningPiece) {
  // A bonded column floating in the middle of a taller box: every sphere is bonded, one piece,
  // but no ball comes within (1 + tolerance) R of either platen plane.
  Packing p;
  p.box.size = {0.1, 0.1, 0.2};
  for (double z : {0.06, 0.08, 0.10, 0.12, 0.14}) {
    p.position.push_back({0.05, 0.05, z});
    p.radius.push_back(0.01);
  }
  const BondList bonds = find_bonds(p, 1e-6);
  ASSERT_EQ(bonds.size(), 4u);
  const Rattlers r = find_rattlers(p, bonds, 0.05);
  EXPECT_EQ(r.pieces, 1u);
  EXPECT_EQ(r.spanning_pieces, 0u);
  EXPECT_EQ(r.bottom_spheres + r.top_spheres, 0u);
  EXPECT_EQ(r.bottom_pieces + r.top_pieces, 0u);
  EXPECT_EQ(r.spheres.size(), 5u);  // every sphere is outside a spanning piece
  EXPECT_EQ(r.detached, 5u);
}
