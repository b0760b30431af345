// Power-diagram areas against lattices whose cells are known in closed form, and the invariants
// (sum of volumes, sum of walls) on random packings. Each test runs in well under a second.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>

#include "common/errors.h"
#include "compare/power_diagram.h"
#include "dem/packing.h"

namespace demfem::compare {
namespace {

using Centres = std::vector<std::array<double, 3>>;

Centres centres_of(const dem::Packing& p) {
  Centres c;
  for (const Vec3& x : p.position) c.push_back({x.x, x.y, x.z});
  return c;
}
std::array<double, 3> box_of(const dem::Packing& p) {
  return {p.box.size.x, p.box.size.y, p.box.size.z};
}

bool on_face(double x, double length) {
  return std::abs(x) < 1e-9 * length || std::abs(x - length) < 1e-9 * length;
}

void expect_invariants(const PowerDiagram& d, double tolerance) {
  EXPECT_LT(d.volume_error, tolerance);
  EXPECT_LT(d.wall_area_error, tolerance);
  EXPECT_TRUE(d.invariants_ok) << d.diagnostics;
  // face_area and face_count agree with the face list.
  std::vector<double> area(d.cell_volume.size(), 0.0);
  std::vector<std::int64_t> count(d.cell_volume.size(), 0);
  for (const PowerFace& f : d.faces) {
    ASSERT_LT(f.i, f.j);
    EXPECT_GT(f.area, 0);
    area[f.i] += f.area;
    area[f.j] += f.area;
    ++count[f.i];
    ++count[f.j];
  }
  for (std::size_t i = 0; i < area.size(); ++i) {
    EXPECT_NEAR(area[i], d.face_area[i], 1e-12 * (1 + area[i]));
    EXPECT_EQ(count[i], d.face_count[i]);
  }
}

// Simple cubic lattice in a non-cubic box: every face is d^2 cut in half by each box plane the
// two centres lie on; cells are d^3 halved per face the centre is on.
TEST(PowerDiagram, SimpleCubicFacesHalvesAndQuarters) {
  const double h = 0.01;
  const dem::Packing p = dem::cartesian_packing({{0.04, 0.03, 0.05}}, h, h);
  const PowerDiagram d = compute_power_diagram(centres_of(p), p.radius, box_of(p));
  expect_invariants(d, 1e-12);
  EXPECT_EQ(d.hidden_count, 0);
  const int n[3] = {5, 4, 6};
  // Nearest-neighbour bonds only: along x, (n0-1) n1 n2, and so on.
  EXPECT_EQ(d.faces.size(), std::size_t((n[0] - 1) * n[1] * n[2] + n[0] * (n[1] - 1) * n[2] +
                                        n[0] * n[1] * (n[2] - 1)));
  int halves = 0, quarters = 0;
  for (const PowerFace& f : d.faces) {
    const Vec3 a = p.position[f.i], b = p.position[f.j];
    double expected = h * h;
    int cuts = 0;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(a[k] - b[k]) > 0.5 * h) continue;  // the bond axis
      if (on_face(a[k], p.box.size[k])) {
        expected *= 0.5;
        ++cuts;
      }
    }
    halves += cuts == 1;
    quarters += cuts == 2;
    EXPECT_NEAR(f.area, expected, 1e-12 * h * h) << f.i << "-" << f.j;
  }
  EXPECT_GT(halves, 0);
  EXPECT_GT(quarters, 0);
  // The lattice is degenerate: CGAL makes diagonal Delaunay edges whose duals have zero area.
  EXPECT_GT(d.dropped_faces, 0);
  EXPECT_NEAR(d.lattice_step, h, 1e-15);  // built in lattice units
  for (std::size_t i = 0; i < p.size(); ++i) {
    double volume = h * h * h, wall = 0;
    for (int k = 0; k < 3; ++k)
      if (on_face(p.position[i][k], p.box.size[k])) volume *= 0.5;
    for (int k = 0; k < 3; ++k)
      if (on_face(p.position[i][k], p.box.size[k])) wall += volume / (0.5 * h);
    EXPECT_NEAR(d.cell_volume[i], volume, 1e-12 * h * h * h) << i;
    EXPECT_NEAR(d.wall_area[i], wall, 1e-12 * h * h) << i;
  }
}

// The same lattice off its grid (one sphere nudged by 1e-6 d) takes the general path, where the
// near-degenerate tests go to CGAL's multiprecision fallback: faces away from the nudged sphere
// are still exact, halves and quarters included.
TEST(PowerDiagram, SimpleCubicOffGridGeneralPath) {
  const double h = 0.01;
  dem::Packing p = dem::cartesian_packing({{0.04, 0.03, 0.05}}, h, h);
  std::size_t nudged = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (std::abs(p.position[i].x - 0.02) < 1e-9 && std::abs(p.position[i].y - 0.01) < 1e-9 &&
        std::abs(p.position[i].z - 0.02) < 1e-9)
      nudged = i;
  p.position[nudged].x += 1e-6 * h;
  const PowerDiagram d = compute_power_diagram(centres_of(p), p.radius, box_of(p));
  expect_invariants(d, 1e-12);
  EXPECT_EQ(d.lattice_step, 0);
  int checked = 0;
  for (const PowerFace& f : d.faces) {
    const Vec3 a = p.position[f.i], b = p.position[f.j], c = p.position[nudged];
    const Vec3 u = a - c, v = b - c;
    if (std::sqrt(u.x * u.x + u.y * u.y + u.z * u.z) < 1.5 * h ||
        std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z) < 1.5 * h)
      continue;
    double expected = h * h;
    for (int k = 0; k < 3; ++k)
      if (std::abs(a[k] - b[k]) < 0.5 * h && on_face(a[k], p.box.size[k])) expected *= 0.5;
    EXPECT_NEAR(f.area, expected, 1e-11 * h * h) << f.i << "-" << f.j;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// Body-centred cubic: interior cells are truncated octahedra of edge e = a / (2 sqrt 2), with
// hexagons (3 sqrt3 / 2) e^2 towards the 8 diagonal neighbours and squares e^2 towards the 6
// axis neighbours; the cell volume is a^3 / 2.
TEST(PowerDiagram, BodyCentredCubicTruncatedOctahedra) {
  const double a = 0.02;
  const dem::Packing p = dem::staggered_packing({{0.08, 0.06, 0.1}}, a, a);
  const PowerDiagram d = compute_power_diagram(centres_of(p), p.radius, box_of(p));
  expect_invariants(d, 1e-12);
  EXPECT_EQ(d.hidden_count, 0);
  const double e = a / (2 * std::sqrt(2.0));
  const double hexagon = 1.5 * std::sqrt(3.0) * e * e, square = e * e;
  auto interior = [&](std::int64_t i) {
    for (int k = 0; k < 3; ++k) {
      const double x = p.position[i][k];
      if (x < 0.99 * a || x > p.box.size[k] - 0.99 * a) return false;
    }
    return true;
  };
  int hexagons = 0, squares = 0;
  for (const PowerFace& f : d.faces) {
    if (!interior(f.i) || !interior(f.j)) continue;
    const Vec3 u = p.position[f.j] - p.position[f.i];
    const double dist = std::sqrt(u.x * u.x + u.y * u.y + u.z * u.z);
    if (dist < 0.9 * a) {
      EXPECT_NEAR(f.area, hexagon, 1e-12 * a * a);
      ++hexagons;
    } else {
      EXPECT_NEAR(dist, a, 1e-12 * a);
      EXPECT_NEAR(f.area, square, 1e-12 * a * a);
      ++squares;
    }
  }
  EXPECT_GT(hexagons, 0);
  EXPECT_GT(squares, 0);
  int cells = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (interior(i)) {
      EXPECT_EQ(d.face_count[i], 14) << i;
      EXPECT_NEAR(d.cell_volume[i], 0.5 * a * a * a, 1e-12 * a * a * a);
      EXPECT_NEAR(d.face_area[i], 8 * hexagon + 6 * square, 1e-12 * a * a);
      ++cells;
    }
  EXPECT_GT(cells, 0);
  // The bottom plane z = 0 cuts the corner-lattice cells through their centres (an octagon,
  // |x|, |y| <= a/2 and |x| + |y| <= 3a/4: 7a²/8) and touches the cells of the body centres at
  // z = a/2 with their square face (|x| + |y| <= a/4: a²/8). Every plane is tiled by its caps.
  int on_plane = 0, touching = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double x = p.position[i][0], y = p.position[i][1], z = p.position[i][2];
    double sum = 0;
    for (int k = 0; k < 6; ++k) sum += d.wall_area_by_plane[i][k];
    EXPECT_NEAR(sum, d.wall_area[i], 1e-12 * a * a);
    if (x < 0.99 * a || x > p.box.size[0] - 0.99 * a || y < 0.99 * a ||
        y > p.box.size[1] - 0.99 * a)
      continue;
    if (z == 0) {
      EXPECT_NEAR(d.wall_area_by_plane[i][4], 7.0 / 8.0 * a * a, 1e-12 * a * a);
      ++on_plane;
    } else if (std::abs(z - 0.5 * a) < 1e-12) {
      EXPECT_NEAR(d.wall_area_by_plane[i][4], a * a / 8.0, 1e-12 * a * a);
      EXPECT_EQ(d.wall_area_by_plane[i][5], 0.0);
      ++touching;
    } else {
      EXPECT_EQ(d.wall_area_by_plane[i][4], 0.0);
    }
  }
  EXPECT_GT(on_plane, 0);
  EXPECT_GT(touching, 0);
  for (int k = 0; k < 6; ++k) {
    const int axis = k >> 1;
    double sum = 0;
    for (std::size_t i = 0; i < p.size(); ++i) sum += d.wall_area_by_plane[i][k];
    EXPECT_NEAR(sum, p.box.size[(axis + 1) % 3] * p.box.size[(axis + 2) % 3], 1e-12) << k;
  }
}

// Random centres (some on the faces, edges and corners), radii +-30 %, overlapping.
struct RandomPacking {
  Centres centres;
  std::vector<double> radii;
  std::array<double, 3> box;
};
RandomPacking random_packing(std::size_t count, std::array<double, 3> box, unsigned seed) {
  std::mt19937_64 rng(seed);
  RandomPacking r;
  r.box = box;
  const double spacing = std::cbrt(box[0] * box[1] * box[2] / double(count));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::size_t i = 0; i < count; ++i) {
    std::array<double, 3> c;
    for (int k = 0; k < 3; ++k) {
      c[k] = unit(rng) * box[k];
      if (i % 17 == 0 && k == 0) c[k] = 0;         // on a face
      if (i % 53 == 0 && k == 1) c[k] = box[k];    // on an edge with the above
      if (i % (17 * 53) == 0 && k == 2) c[k] = 0;  // a corner
    }
    r.centres.push_back(c);
    r.radii.push_back(0.5 * spacing * (0.7 + 0.6 * unit(rng)));
  }
  return r;
}

TEST(PowerDiagram, RandomPackingInvariants) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const RandomPacking r = random_packing(3000, {{1.0, 1.3, 0.7}}, seed);
    const PowerDiagram d = compute_power_diagram(r.centres, r.radii, r.box);
    expect_invariants(d, 1e-10);
    EXPECT_EQ(d.lattice_step, 0);
    EXPECT_GT(d.cut_cells, 0);
    double total_wall = 0;
    for (std::size_t i = 0; i < r.radii.size(); ++i) {
      if (d.hidden[i]) continue;
      EXPECT_GE(d.cell_volume[i], 0) << i;
      total_wall += d.wall_area[i];
    }
    EXPECT_GT(total_wall, 0);
  }
}

// A jittered lattice with slight overlaps: the kind of packing the DEM generator makes.
TEST(PowerDiagram, JitteredPackingMatchesItsOwnSymmetry) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-0.15, 0.15), size(0.7, 1.3);
  Centres c;
  std::vector<double> radii;
  const int n = 12;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        c.push_back({(i + 0.5 + jitter(rng)) / n, (j + 0.5 + jitter(rng)) / n,
                     (k + 0.5 + jitter(rng)) / n});
        radii.push_back(0.5 / n * size(rng));
      }
  const PowerDiagram d = compute_power_diagram(c, radii, {{1, 1, 1}});
  expect_invariants(d, 1e-10);
  EXPECT_EQ(d.hidden_count, 0);
  EXPECT_EQ(d.lattice_step, 0);
  // Mirroring the packing in x must mirror the diagram: same faces, same areas.
  Centres m = c;
  for (auto& x : m) x[0] = 1 - x[0];
  const PowerDiagram dm = compute_power_diagram(m, radii, {{1, 1, 1}});
  ASSERT_EQ(d.faces.size(), dm.faces.size());
  for (std::size_t f = 0; f < d.faces.size(); ++f) {
    EXPECT_EQ(d.faces[f].i, dm.faces[f].i);
    EXPECT_EQ(d.faces[f].j, dm.faces[f].j);
    EXPECT_NEAR(d.faces[f].area, dm.faces[f].area, 1e-11 / (n * n));
  }
}

// A tiny sphere inside a big one has no power cell: counted, flagged, and the big cell unchanged.
TEST(PowerDiagram, HiddenSphereCounted) {
  const double h = 1.0;
  const dem::Packing p = dem::cartesian_packing({{3, 3, 3}}, h, h);
  Centres c = centres_of(p);
  std::vector<double> radii = p.radius;
  std::size_t centre = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.position[i].x == 1 && p.position[i].y == 1 && p.position[i].z == 1) centre = i;
  c.push_back({1.1, 1.05, 0.95});
  radii.push_back(0.05);
  const PowerDiagram d = compute_power_diagram(c, radii, {{3, 3, 3}});
  expect_invariants(d, 1e-12);
  EXPECT_EQ(d.hidden_count, 1);
  EXPECT_EQ(d.hidden.back(), 1);
  EXPECT_EQ(d.cell_volume.back(), 0);
  EXPECT_EQ(d.face_count.back(), 0);
  EXPECT_NEAR(d.cell_volume[centre], 1.0, 1e-12);
  EXPECT_EQ(d.face_count[centre], 6);
}

TEST(PowerDiagram, RejectsCentresOutsideTheBox) {
  EXPECT_THROW(compute_power_diagram({{0.5, 0.5, 1.5}}, {0.1}, {{1, 1, 1}}), std::invalid_argument);
  EXPECT_THROW(compute_power_diagram({{0.5, 0.5, 0.5}}, {0.1, 0.2}, {{1, 1, 1}}),
               std::invalid_argument);
}

TEST(PowerDiagram, SingleSphereFillsTheBox) {
  const PowerDiagram d = compute_power_diagram({{0.2, 0.7, 0.4}}, {0.1}, {{1, 2, 0.5}});
  expect_invariants(d, 1e-12);
  EXPECT_NEAR(d.cell_volume[0], 1.0, 1e-12);
  EXPECT_TRUE(d.faces.empty());
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "/" + name;
}

TEST(PowerDiagramFile, RoundTrip) {
  const RandomPacking r = random_packing(500, {{1, 1, 1}}, 11);
  const PowerDiagram d = compute_power_diagram(r.centres, r.radii, r.box);
  const std::string path = temp_path("areas_roundtrip.h5");
  write_power_diagram(path, d);
  const PowerDiagram back = read_power_diagram(path);
  ASSERT_EQ(back.faces.size(), d.faces.size());
  for (std::size_t f = 0; f < d.faces.size(); ++f) {
    EXPECT_EQ(back.faces[f].i, d.faces[f].i);
    EXPECT_EQ(back.faces[f].j, d.faces[f].j);
    EXPECT_EQ(back.faces[f].area, d.faces[f].area);
  }
  EXPECT_EQ(back.cell_volume, d.cell_volume);
  EXPECT_EQ(back.wall_area, d.wall_area);
  EXPECT_EQ(back.wall_area_by_plane, d.wall_area_by_plane);
  EXPECT_EQ(back.face_area, d.face_area);
  EXPECT_EQ(back.face_count, d.face_count);
  EXPECT_EQ(back.hidden, d.hidden);
  EXPECT_EQ(back.hidden_count, d.hidden_count);
  EXPECT_EQ(back.volume_error, d.volume_error);
  EXPECT_EQ(back.box, d.box);
  EXPECT_EQ(back.invariants_ok, d.invariants_ok);
  std::remove(path.c_str());
}

TEST(PowerDiagramFile, MissingAndBadFilesThrowFileError) {
  const std::string missing = temp_path("no_such_areas.h5");
  try {
    read_power_diagram(missing);
    FAIL() << "no exception";
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(missing), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  const std::string text = temp_path("not_hdf5.h5");
  std::ofstream(text) << "this is not HDF5\n";
  EXPECT_THROW(read_power_diagram(text), FileError);
  std::remove(text.c_str());
}

}  // namespace
}  // namespace demfem::compare
