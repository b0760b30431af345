// Exact face areas of the power diagram (weighted Voronoi diagram, weight R^2) of a sphere packing,
// clipped by the specimen box [0,Lx]x[0,Ly]x[0,Lz]. These are the areas the paper's alpha model
// (Eq. 23) approximates. Built with CGAL::Regular_triangulation_3; CGAL stays out of this header
// so that the DEM and the apps do not pull it in. Method, tolerances and speeds: docs/areas.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace demfem::compare {

// A face shared by spheres i < j whose clipped area exceeds the zero-face tolerance.
struct PowerFace {
  std::int64_t i, j;
  double area;  // m^2
};

struct PowerDiagram {
  std::array<double, 3> box{{0, 0, 0}};
  std::vector<PowerFace> faces;  // sphere-sphere faces, clipped by the box, sorted by (i, j)
  // Per sphere (N entries each).
  std::vector<double> cell_volume;  // power cell inside the box, m^3
  std::vector<double> wall_area;    // part of the cell boundary on the box walls, m^2
  // The same, plane by plane: x = 0, x = Lx, y = 0, y = Ly, z = 0, z = Lz (sums to wall_area).
  std::vector<std::array<double, 6>> wall_area_by_plane;
  std::vector<double> face_area;         // sum of the areas of the faces in `faces`, m^2
  std::vector<std::int64_t> face_count;  // number of faces in `faces`
  std::vector<char> hidden;              // 1: no power cell (covered by bigger neighbours)
  std::int64_t hidden_count = 0;

  // Invariants, checked on every build: |sum V - box V| / box V and
  // |sum wall area - box surface| / box surface. `invariants_ok` is false (and `diagnostics`
  // says why) when either exceeds `invariant_tolerance`, or when the build met anything else
  // that makes the areas suspect. The diagram is still returned: the caller decides.
  double volume_error = 0, wall_area_error = 0;
  static constexpr double invariant_tolerance = 1e-9;
  bool invariants_ok = true;
  std::string diagnostics;

  // Bookkeeping of the construction.
  std::int64_t mirror_count = 0;   // mirror spheres inserted beyond the box faces
  std::int64_t dropped_faces = 0;  // real-real Delaunay edges whose dual is below tolerance
  std::int64_t cut_cells = 0;      // cells clipped by a box plane (centres on a face)
  // Non-zero when the centres form a lattice of this step (to 1e-12): the diagram was then built
  // in lattice units, where CGAL decides the degenerate tests fast and exactly (docs/areas.md).
  double lattice_step = 0;
  double build_seconds = 0;  // regular triangulation (including mirrors)
  double area_seconds = 0;   // dual polygons, clipping, areas, volumes
  double wall_seconds = 0;   // total
};

// `centres` must lie in the box (a centre on a face is allowed and common: lattices); `radii` > 0.
// Faces with area <= zero_face_tolerance * Ri * Rj are dropped (degenerate lattice duals).
// Throws std::invalid_argument on inconsistent input (sizes, centre outside the box, box <= 0).
PowerDiagram compute_power_diagram(const std::vector<std::array<double, 3>>& centres,
                                   const std::vector<double>& radii, std::array<double, 3> box,
                                   double zero_face_tolerance = 1e-12);

// Writes the "Power-diagram areas" layout of docs/formats.md, atomically (temporary + rename).
void write_power_diagram(const std::string& h5_path, const PowerDiagram& diagram);

// Reads a file written by write_power_diagram. Throws demfem::FileError with a one-line message
// naming the file and the object on a missing, unreadable or inconsistent file.
PowerDiagram read_power_diagram(const std::string& h5_path);

}  // namespace demfem::compare
