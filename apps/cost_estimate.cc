#include "apps/cost_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/h5file.h"
#ifdef DEMFEM_HAVE_FEM
#include "fem/ucs_fem.h"
#endif

namespace demfem {
namespace {

constexpr double pi = 3.14159265358979323846;

// Bytes per sphere and per bond the DEM stage holds: the model (volumes, fabrics, masses,
// stiffnesses, branches, adjacency), the state (displacement, velocity, forces, stresses, shear
// history) and the field writer's flattened copies. Measured (bench/memory_estimate.py, peak
// RSS over a tiny run of the same scene, docs/reliability.md): the explicit DEM takes 2254 B a
// sphere on the staggered lattice (6.56 bonds a sphere) and 1064 B on the cartesian (2.88), i.e.
// 134 B a sphere + 323 B a bond, which predicts a generated random packing's 1207 B (3.30 bonds
// a sphere) within 1 %; rounded up. The force kernel's packed copies (issue 19: a 64-byte record
// a bond, two 16-byte list entries instead of two 8-byte branches) add 80 B a bond, counted,
// not yet re-measured.
constexpr double dem_bytes_per_sphere = 200;
constexpr double dem_bytes_per_bond = 430;
// dem.solver = static on top of that: restarted GMRES keeps up to restart + 1 = 61 Krylov vectors
// of the fixed-point unknowns, 3 displacements and 6 stresses a sphere (dem/static_solver.cc),
// and the spring matrix with its factor or multigrid hierarchy: measured 9115 B a sphere on the
// staggered lattice, i.e. 370 B a bond past the Krylov vectors (which predicts the exact-area
// staggered run's 147.6 MiB within 1 %).
constexpr double static_krylov_bytes_per_sphere = 61 * 9 * 8;
constexpr double static_bytes_per_bond = 370;
constexpr double packing_bytes_per_sphere = 64;  // position, radius and the bond finder's grid
// The regular triangulation with its mirrors (about 7 cells a vertex, CGAL's cells and vertices
// with their info) and the faces it yields: measured 1493 B a sphere (staggered lattice) and
// 1540 B (generated random packing) with `demfem areas`; rounded up.
constexpr double areas_bytes_per_sphere = 2000;
// Bonds a sphere has: 6 neighbours in the cartesian lattice (3 bonds a sphere), 14 in the
// staggered (8 + 6: 7), about 6-7 in random packings (7 kept: the gap bonds of the paper's
// reading give coordination 11, 5.5 bonds a sphere).
double bonds_per_sphere(const std::string& kind) {
  return kind == "cartesian" ? 3 : 7;
}
// Trilinos matrix (81 couplings a Q1 row, 3 x 125 for Q2) + ML hierarchy + vectors; the
// matrix-free multigrid stores no matrix. Q1 with AMG measured: 3380 B a DoF (824k DoFs) and
// 3264 B (108k DoFs) beside a static DEM; rounded up. Q2 and the multigrid are not measured.
#ifdef DEMFEM_HAVE_FEM
double fem_bytes_per_dof(int degree, const std::string& solver) {
  if (solver == "gmg") return degree == 1 ? 600 : 1000;
  return degree == 1 ? 3400 : 8000;
}
#endif

bool is_hdf5(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char signature[8] = {};
  in.read(signature, sizeof signature);
  return in.gcount() == 8 && std::string(signature, 8) == "\x89HDF\r\n\x1a\n";
}

// Lines of a regular file, read in blocks (nothing of its size is held); 0 for anything else
// (the reader refuses it with its own message).
double line_count(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return 0;
  std::ifstream in(path, std::ios::binary);
  std::vector<char> block(1 << 16);
  double lines = 0;
  while (in.read(block.data(), std::streamsize(block.size())) || in.gcount() > 0)
    lines += double(std::count(block.begin(), block.begin() + in.gcount(), '\n'));
  return lines + 1;
}

double sphere_count(const Scene& s, std::string& key) {
  const auto& p = s.packing;
  const auto& L = s.specimen.size;
  if (p.kind == "cartesian" || p.kind == "staggered") {
    key = p.spacing != p.diameter ? "packing.spacing" : "packing.diameter";
    double corners = 1, centres = 1;
    for (int k = 0; k < 3; ++k) {
      const double n = std::round(L[k] / p.spacing);
      corners *= n + 1;
      centres *= n;
    }
    return p.kind == "cartesian" ? corners : corners + centres;
  }
  if (p.kind == "random") {
    if (p.count > 0) {
      key = "packing.count";
      return double(p.count);
    }
    key = "packing.diameter";
    const double volume = L[0] * L[1] * L[2];
    return std::max(1.0, (1 - p.porosity) * volume / (pi / 6 * std::pow(p.diameter, 3)));
  }
  key = "packing.file";
  if (!is_hdf5(p.file)) return line_count(p.file);  // text: at most a sphere a line
  try {  // the shape only: nothing of the file's size is read
    const auto shape = h5::File(p.file, h5::File::Mode::read).shape("/spheres/position");
    return shape.empty() ? 0.0 : double(shape[0]);
  } catch (const h5::Error&) {
    return 0;  // unreadable: the reader refuses it with its own message
  }
}

std::string gib(double bytes) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3g GiB", bytes / double(1ull << 30));
  return text;
}

std::string count(double x) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3g", x);
  return text;
}

}  // namespace

CostEstimate estimate_cost(const Scene& s, bool dem, bool areas, bool fem) {
  CostEstimate e;
  e.spheres = sphere_count(s, e.sphere_key);
  e.bonds = bonds_per_sphere(s.packing.kind) * e.spheres;
  // The bond finder's grid: cells of the largest diameter (with the bond tolerance), at most
  // about eight a sphere (dem/bonds.cc).
  const double reach = std::max(s.packing.diameter, 1e-300) * (1 + s.packing.bond_tolerance);
  double cells = 1;
  for (double side : s.specimen.size) cells *= std::min(1024.0, std::floor(side / reach) + 1);
  e.grid_cells = std::min(cells, 8 * e.spheres + 4096);
  e.packing_bytes = packing_bytes_per_sphere * e.spheres + 8 * e.grid_cells;
  if (dem) e.dem_bytes = dem_bytes_per_sphere * e.spheres + dem_bytes_per_bond * e.bonds;
  if (dem && s.dem.solver == "static")
    e.dem_bytes += static_krylov_bytes_per_sphere * e.spheres + static_bytes_per_bond * e.bonds;
  if (areas) e.areas_bytes = areas_bytes_per_sphere * e.spheres;
#ifdef DEMFEM_HAVE_FEM
  if (fem && s.fem_enabled && s.load.kind != "pulse") {  // the bar's FEM: see docs/waves.md
    const fem::FemParameters p =
        fem::fem_parameters_from_json(s.fem, s.specimen.size, s.material.E, s.material.nu,
                                      s.load.strain, s.load.platens == "bonded");
    const double shortest = std::min({p.box[0], p.box[1], p.box[2]});
    double nodes = 1;
    for (int d = 0; d < 3; ++d) {
      double n = p.coarse_cells[d];
      if (n == 0) n = std::max(1.0, std::round(p.box[d] / shortest)) * (p.octant ? 1 : 2);
      nodes *= n * std::pow(2.0, p.initial_refinement) * p.degree + 1;
    }
    e.fem_dofs = 3 * nodes;
    // The first solve's mesh. Adaptive refinement grows it only while the solution changes and
    // stops before fem.max_dofs: that cap bounds it, and a cap is no estimate of a run's size.
    e.fem_key = "fem.initial_refinement";
    e.fem_bytes = fem_bytes_per_dof(p.degree, fem::resolved_solver(p)) * e.fem_dofs;
  }
#else
  (void)fem;
#endif
  e.peak_bytes = e.packing_bytes + std::max({e.dem_bytes, e.areas_bytes, e.fem_bytes});
  return e;
}

double available_memory_bytes() {
  double available = 0;
  std::ifstream meminfo("/proc/meminfo");
  std::string line;
  while (std::getline(meminfo, line)) {
    double kib = 0;
    if (std::sscanf(line.c_str(), "MemAvailable: %lf kB", &kib) == 1) available = kib * 1024;
  }
  std::ifstream cgroup("/sys/fs/cgroup/memory.max");
  std::string limit;
  if (cgroup >> limit && limit != "max") {
    double used = 0;
    std::ifstream current("/sys/fs/cgroup/memory.current");
    current >> used;
    const double room = std::stod(limit) - used;
    if (room > 0 && (available == 0 || room < available)) available = room;
  }
  return available;
}

void check_cost(const Scene& s, const CostEstimate& e) {
  const bool user_limit = s.limits.memory_gib > 0;
  const double limit =
      user_limit ? s.limits.memory_gib * double(1ull << 30) : available_memory_bytes();
  if (!(limit > 0)) return;  // nothing known about the machine: no check
  if (!(e.peak_bytes > limit)) return;
  const std::string against = user_limit ? "limits.memory_gib = " + gib(limit)
                                         : "the " + gib(limit) + " of memory available";
  const bool fem_largest =
      e.fem_bytes > std::max(e.dem_bytes, e.areas_bytes) && e.fem_bytes > e.packing_bytes;
  if (fem_largest)
    throw InputError(e.fem_key, "the FEM would need about " + count(e.fem_dofs) +
                                    " degrees of freedom and " + gib(e.fem_bytes) + ", more than " +
                                    against);
  throw InputError(e.sphere_key, "the scene would need about " + count(e.spheres) + " spheres, " +
                                     count(e.bonds) + " bonds and " + gib(e.peak_bytes) +
                                     ", more than " + against);
}

nlohmann::json cost_json(const CostEstimate& e) {
  return {{"spheres", e.spheres},
          {"bonds", e.bonds},
          {"grid_cells", e.grid_cells},
          {"fem_dofs", e.fem_dofs},
          {"packing_bytes", e.packing_bytes},
          {"dem_bytes", e.dem_bytes},
          {"areas_bytes", e.areas_bytes},
          {"fem_bytes", e.fem_bytes},
          {"peak_bytes", e.peak_bytes}};
}

}  // namespace demfem
