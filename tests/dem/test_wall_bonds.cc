// Wall bonds (platen_contact = cells) against hand-computed values: a sphere whose cell reaches
// the bottom platen without its centre on it, bonded to a driven sphere on the top platen.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "dem/contact_law.h"
#include "dem/explicit_solver.h"
#include "dem/measure.h"
#include "dem/static_solver.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

// Box 2 cm x 2 cm x 5 cm. Sphere 0 (free) at z = h = 2 cm, sphere 1 on the top platen (z = 5 cm);
// one bond of the whole section A = 4 cm², L0 = 3 cm. Sphere 0's power cell is the slab
// [0, 2 cm]² x [0, 3.5 cm] (bisector at the bond's middle for equal radii): its faces on the
// bottom plane (A, at h) and on the four sides (2 cm x 3.5 cm each, at 1 cm).
constexpr double Lxy = 0.02, Lz = 0.05, h = 0.02, A = Lxy * Lxy;

UcsModel column(bool improved, Platens platens = Platens::frictionless,
                PlatenContact contact = PlatenContact::cells) {
  Packing p;
  p.box.size = {Lxy, Lxy, Lz};
  p.position = {{0.01, 0.01, h}, {0.01, 0.01, Lz}};
  p.radius = {0.01, 0.01};
  BondList b;
  b.i = {0};
  b.j = {1};
  b.initial_length = {Lz - h};
  b.initial_overlap = {0.02 - (Lz - h)};
  ModelOptions o;
  o.law.poisson_term = o.law.shear_term = improved;
  o.platens = platens;
  o.platen_contact = contact;
  const double side = Lxy * 0.035;
  // Sphere 1's cell, [0, 2 cm]² x [3.5, 5 cm], reaches the top plane through its centre.
  const WallAreas walls = {{side, side, side, side, A, 0.0},
                           {Lxy * 0.015, Lxy * 0.015, Lxy * 0.015, Lxy * 0.015, 0.0, A}};
  return make_ucs_model(p, b, {A}, Material{1e9, 0.25, 2500}, o, walls);
}

double measured_E(const UcsModel& m, const DemState& s) {
  MeasureOptions mo;
  mo.strain = 1e-4;
  return measure_ucs(m, s, mo).E_macro;
}

}  // namespace

TEST(WallBond, OnlyTheUndrivenCellGetsOneWithEq7Stiffness) {
  const UcsModel m = column(false);
  ASSERT_EQ(m.wall_bonds.size(), 1u);  // sphere 1 is driven: its cap on the top needs no bond
  const WallBond& w = m.wall_bonds[0];
  EXPECT_EQ(w.sphere, 0);
  EXPECT_EQ(w.side, -1);
  EXPECT_DOUBLE_EQ(w.area, A);
  EXPECT_DOUBLE_EQ(w.gap, h);
  EXPECT_DOUBLE_EQ(w.kn, 1e9 * A / h);               // Eq. 7 with L0 = h
  EXPECT_DOUBLE_EQ(w.kt, 1e9 / (2 * 1.25) * A / h);  // Eq. 16
  EXPECT_EQ(m.sphere_wall_offset[0], 0);
  EXPECT_EQ(m.sphere_wall_offset[1], 1);
  EXPECT_EQ(m.sphere_wall_offset[2], 1);
}

TEST(WallBond, WallFacesCloseTheEq11VolumeToTheCell) {
  // Bond face A at branch 1.5 cm, bottom cap A at 2 cm, four sides 2 x 3.5 cm² at 1 cm.
  EXPECT_NEAR(column(false).volume[0], Lxy * Lxy * 0.035, 1e-18);
  // Without the cells only the bond's pyramid counts.
  EXPECT_NEAR(column(false, Platens::frictionless, PlatenContact::centres).volume[0], A * 0.015 / 3,
              1e-18);
  EXPECT_TRUE(column(false, Platens::frictionless, PlatenContact::centres).wall_bonds.empty());
}

TEST(WallBond, ForceIsEq6WithTheSpheresOwnStress) {
  const UcsModel m = column(true, Platens::bonded);
  const WallBond& w = m.wall_bonds[0];
  SymTensor s{};
  s.xx = -2e5;
  s.yy = -1e5;
  s.zz = -7e5;
  const Vec3 u{3e-7, -1e-7, -4e-7};
  const double platen_uz = 1e-6;  // the bottom platen moved up 1 µm
  double fn = 0;
  const Vec3 f = wall_bond_force(w, m, u, platen_uz, s, fn);
  // δ_n = (u − u_p)·n with n = −z: 1.4 µm of compression; Poisson term −A ν (σxx + σyy).
  const double expected_fn = w.kn * 1.4e-6 - A * 0.25 * (-3e5);
  EXPECT_NEAR(fn, expected_fn, 1e-9 * expected_fn);
  EXPECT_NEAR(f.z, expected_fn, 1e-9 * expected_fn);  // pushes the sphere up, away from the wall
  EXPECT_NEAR(f.x, -w.kt * 3e-7, 1e-12);              // a bonded platen holds the far end
  EXPECT_NEAR(f.y, w.kt * 1e-7, 1e-12);
  const UcsModel slip = column(true, Platens::frictionless);
  const Vec3 g = wall_bond_force(slip.wall_bonds[0], slip, u, platen_uz, s, fn);
  EXPECT_EQ(g.x, 0.0);
  EXPECT_EQ(g.y, 0.0);
}

TEST(WallBond, InSeriesWithTheBondTheColumnHasModulusE) {
  // k_wall = E A / h and k_bond = E A / (Lz − h) in series: E A / Lz, so E_macro = E exactly,
  // and the whole bottom reaction passes through the wall bond. The lateral stress is zero, so
  // the improved law gives the same.
  for (bool improved : {false, true}) {
    const UcsModel m = column(improved);
    const StaticResult st = run_ucs_static(m, StaticOptions{});
    ASSERT_TRUE(st.converged) << st.failure;
    EXPECT_NEAR(measured_E(m, st.state) / 1e9, 1.0, 1e-9);
    // Sphere 0 sits where the series springs put it: 2/5 of the shortening from the bottom.
    EXPECT_NEAR(st.state.u[0].z, 0.5e-4 * Lz - 0.4 * 1e-4 * Lz, 1e-15);
    ExplicitOptions eo;
    eo.tolerance = 1e-10;
    const ExplicitResult ex = run_ucs_explicit(m, eo);
    ASSERT_TRUE(ex.converged);
    EXPECT_NEAR(ex.state.platen_travel, 0.5e-4 * Lz, 1e-15);
    EXPECT_NEAR(measured_E(m, ex.state) / 1e9, 1.0, 1e-5);
  }
  // With the centres alone nothing touches the bottom platen: the column moves down with the top
  // platen and carries no load at all.
  const UcsModel loose = column(false, Platens::frictionless, PlatenContact::centres);
  const StaticResult st = run_ucs_static(loose, StaticOptions{});
  ASSERT_TRUE(st.converged) << st.failure;
  EXPECT_NEAR(measured_E(loose, st.state) / 1e9, 0.0, 1e-9);
}

TEST(WallBond, CellsWithoutWallAreasAreRefused) {
  Packing p;
  p.box.size = {1, 1, 1};
  p.position = {{0.5, 0.5, 0.5}};
  p.radius = {0.5};
  ModelOptions o;
  o.platen_contact = PlatenContact::cells;
  EXPECT_THROW(make_ucs_model(p, BondList{}, {}, Material{}, o), std::invalid_argument);
}
