#include "dem/bonds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace demfem::dem {

BondList find_bonds(const Packing& packing, double gap_tolerance) {
  const std::size_t n = packing.size();
  BondList bonds;
  if (n == 0) return bonds;
  const double r_max = *std::max_element(packing.radius.begin(), packing.radius.end());
  // Any bonded pair is closer than 2 r_max (1 + tol): that is the cell size.
  const double reach = 2.0 * r_max * (1.0 + std::max(0.0, gap_tolerance));
  Vec3 lo = packing.position[0], hi = packing.position[0];
  for (const Vec3& p : packing.position)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  // Cells of side `cell` >= reach. Tiny radii or huge boxes would ask for more cells than
  // memory holds (or than an int counts): the side then grows until the grid has at most about
  // eight cells a sphere. A larger cell only tests more pairs; the bonds (sorted below) are the
  // same.
  const double max_cells = 8.0 * double(n) + 4096.0;
  auto cells_along = [&](double side, int k) {
    const double c = std::floor((hi[k] - lo[k]) / side) + 1;
    return std::isfinite(c) ? std::max(1.0, std::min(c, double(1 << 10))) : 1.0;
  };
  double cell = std::isfinite(reach) && reach > 0 ? reach : std::numeric_limits<double>::max();
  while (cells_along(cell, 0) * cells_along(cell, 1) * cells_along(cell, 2) > max_cells &&
         cell < std::numeric_limits<double>::max() / 2)
    cell *= 2;
  int cells[3];
  for (int k = 0; k < 3; ++k) cells[k] = int(cells_along(cell, k));
  auto cell_of = [&](const Vec3& p, int k) {
    const double c = std::floor((p[k] - lo[k]) / cell);
    return c >= cells[k] - 1 ? cells[k] - 1 : c > 0 ? int(c) : 0;
  };
  // Counting sort of spheres into cells (no per-cell vectors).
  const std::size_t cell_count = std::size_t(cells[0]) * cells[1] * cells[2];
  std::vector<std::int32_t> start(cell_count + 1, 0), sorted(n);
  std::vector<std::int32_t> cell_index(n);
  for (std::size_t s = 0; s < n; ++s) {
    const Vec3& p = packing.position[s];
    cell_index[s] = std::int32_t(
        (std::size_t(cell_of(p, 2)) * cells[1] + cell_of(p, 1)) * cells[0] + cell_of(p, 0));
    ++start[cell_index[s] + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t s = 0; s < n; ++s) sorted[fill[cell_index[s]]++] = std::int32_t(s);

  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  std::vector<double> lengths;
  for (std::size_t a = 0; a < n; ++a) {
    const Vec3& pa = packing.position[a];
    const int ca[3] = {cell_of(pa, 0), cell_of(pa, 1), cell_of(pa, 2)};
    for (int dz = -1; dz <= 1; ++dz) {
      const int cz = ca[2] + dz;
      if (cz < 0 || cz >= cells[2]) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int cy = ca[1] + dy;
        if (cy < 0 || cy >= cells[1]) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int cx = ca[0] + dx;
          if (cx < 0 || cx >= cells[0]) continue;
          const std::size_t c = (std::size_t(cz) * cells[1] + cy) * cells[0] + cx;
          for (std::int32_t q = start[c]; q < start[c + 1]; ++q) {
            const std::int32_t b = sorted[q];
            if (std::size_t(b) <= a) continue;
            const double length = norm(packing.position[b] - pa);
            const double rsum = packing.radius[a] + packing.radius[b];
            if (length - rsum <= gap_tolerance * 0.5 * rsum) {
              pairs.emplace_back(std::int32_t(a), b);
              lengths.push_back(length);
            }
          }
        }
      }
    }
  }
  std::vector<std::size_t> order(pairs.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t x, std::size_t y) { return pairs[x] < pairs[y]; });
  bonds.i.reserve(order.size());  // all four: grown by doubling they would keep up to 2x
  bonds.j.reserve(order.size());
  bonds.initial_length.reserve(order.size());
  bonds.initial_overlap.reserve(order.size());
  for (std::size_t o : order) {
    const auto [a, b] = pairs[o];
    bonds.i.push_back(a);
    bonds.j.push_back(b);
    bonds.initial_length.push_back(lengths[o]);
    bonds.initial_overlap.push_back(packing.radius[a] + packing.radius[b] - lengths[o]);
  }
  return bonds;
}

std::vector<int> coordination(const BondList& bonds, std::size_t sphere_count) {
  std::vector<int> count(sphere_count, 0);
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    ++count[bonds.i[b]];
    ++count[bonds.j[b]];
  }
  return count;
}

std::vector<char> skin_spheres(const Packing& packing, const BondList& bonds, SkinRule rule,
                               double tolerance) {
  const std::size_t ns = packing.size();
  std::vector<char> skin(ns, 0);
  const Vec3 L = packing.box.size;
  if (rule == SkinRule::neighbours) {
    std::vector<Vec3> direction_sum(ns);
    const std::vector<int> count = coordination(bonds, ns);
    for (std::size_t b = 0; b < bonds.size(); ++b) {
      const int i = bonds.i[b], j = bonds.j[b];
      const Vec3 d = packing.position[j] - packing.position[i];
      const Vec3 u = (1.0 / norm(d)) * d;
      direction_sum[i] += u;
      direction_sum[j] -= u;
    }
    for (std::size_t s = 0; s < ns; ++s) skin[s] = count[s] < 5 || norm(direction_sum[s]) > 1.0;
    return skin;
  }
  for (std::size_t s = 0; s < ns; ++s) {
    const Vec3 p = packing.position[s];
    const double R = packing.radius[s];
    const double to_face = std::min({p.x, p.y, p.z, L.x - p.x, L.y - p.y, L.z - p.z});
    skin[s] = rule == SkinRule::centre ? to_face <= tolerance * R : to_face < R * (1.0 + tolerance);
  }
  return skin;
}

}  // namespace demfem::dem
