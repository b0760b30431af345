#include "dem/packing.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace demfem::dem {

int lattice_intervals(double length, double spacing, const char* what) {
  const double ratio = length / spacing;
  const double rounded = std::round(ratio);
  if (rounded < 1 || std::abs(ratio - rounded) > 1e-9 * std::max(1.0, ratio)) {
    std::ostringstream msg;
    msg << what << ": box side " << length << " m is not a whole number of lattice spacings "
        << spacing << " m (ratio " << ratio << ")";
    throw std::invalid_argument(msg.str());
  }
  return static_cast<int>(rounded);
}

Packing cartesian_packing(const Box& box, double diameter, double spacing) {
  const int nx = lattice_intervals(box.size.x, spacing, "packing.spacing");
  const int ny = lattice_intervals(box.size.y, spacing, "packing.spacing");
  const int nz = lattice_intervals(box.size.z, spacing, "packing.spacing");
  Packing p;
  p.box = box;
  p.kind = "cartesian";
  const std::size_t count = std::size_t(nx + 1) * (ny + 1) * (nz + 1);
  p.position.reserve(count);
  p.radius.assign(count, 0.5 * diameter);
  // Spacing from the box side so that the last layer sits exactly on the face.
  const Vec3 h{box.size.x / nx, box.size.y / ny, box.size.z / nz};
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) p.position.push_back({i * h.x, j * h.y, k * h.z});
  return p;
}

Packing staggered_packing(const Box& box, double diameter, double lattice_constant) {
  const int nx = lattice_intervals(box.size.x, lattice_constant, "packing.spacing");
  const int ny = lattice_intervals(box.size.y, lattice_constant, "packing.spacing");
  const int nz = lattice_intervals(box.size.z, lattice_constant, "packing.spacing");
  Packing p;
  p.box = box;
  p.kind = "staggered";
  const Vec3 h{box.size.x / nx, box.size.y / ny, box.size.z / nz};
  const std::size_t count = std::size_t(nx + 1) * (ny + 1) * (nz + 1) + std::size_t(nx) * ny * nz;
  p.position.reserve(count);
  // Layer by layer in z (corner layer, then body-centre layer) keeps neighbours close in memory.
  for (int k = 0; k <= nz; ++k) {
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) p.position.push_back({i * h.x, j * h.y, k * h.z});
    if (k == nz) break;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        p.position.push_back({(i + 0.5) * h.x, (j + 0.5) * h.y, (k + 0.5) * h.z});
  }
  p.radius.assign(p.position.size(), 0.5 * diameter);
  return p;
}

}  // namespace demfem::dem
