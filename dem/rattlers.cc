#include "dem/rattlers.h"

#include <numeric>

namespace demfem::dem {

bool reaches_platen(const Packing& packing, std::size_t s, int side, double tolerance) {
  const double z = packing.position[s].z, reach = (1 + tolerance) * packing.radius[s];
  return side < 0 ? z <= reach : z >= packing.box.size.z - reach;
}

Rattlers find_rattlers(const Packing& packing, const BondList& bonds, double tolerance) {
  const std::size_t n = packing.size();
  std::vector<std::size_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t b = 0; b < bonds.size(); ++b)
    parent[find(std::size_t(bonds.i[b]))] = find(std::size_t(bonds.j[b]));
  std::vector<char> bottom(n, 0), top(n, 0), bonded(n, 0);
  for (std::size_t b = 0; b < bonds.size(); ++b)
    bonded[std::size_t(bonds.i[b])] = bonded[std::size_t(bonds.j[b])] = 1;
  Rattlers r;
  for (std::size_t s = 0; s < n; ++s) {
    const std::size_t root = find(s);
    if (root == s) ++r.pieces;
    if (reaches_platen(packing, s, -1, tolerance)) bottom[root] = 1, ++r.bottom_spheres;
    if (reaches_platen(packing, s, +1, tolerance)) top[root] = 1, ++r.top_spheres;
  }
  for (std::size_t s = 0; s < n; ++s) {
    if (find(s) != s) continue;
    r.bottom_pieces += bottom[s];
    r.top_pieces += top[s];
    if (bottom[s] && top[s] && bonded[s]) ++r.spanning_pieces;
  }
  double removed = 0, total = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const double R = packing.radius[s], v = R * R * R;
    total += v;
    const std::size_t root = find(s);
    if (bonded[s] && bottom[root] && top[root]) continue;
    r.spheres.push_back(s);
    removed += v;
    if (!bonded[s])
      ++r.unbonded;
    else
      ++r.detached;
  }
  r.volume_fraction = total > 0 ? removed / total : 0.0;
  return r;
}

void remove_spheres(const Rattlers& rattlers, Packing& packing, BondList& bonds) {
  if (rattlers.spheres.empty()) return;
  const std::size_t n = packing.size();
  std::vector<std::int32_t> new_index(n, 0);
  std::vector<char> drop(n, 0);
  for (std::size_t s : rattlers.spheres) drop[s] = 1;
  Packing kept = packing;
  kept.position.clear();
  kept.radius.clear();
  for (std::size_t s = 0; s < n; ++s) {
    if (drop[s]) {
      new_index[s] = -1;
      continue;
    }
    new_index[s] = std::int32_t(kept.position.size());
    kept.position.push_back(packing.position[s]);
    kept.radius.push_back(packing.radius[s]);
  }
  BondList out;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    const std::int32_t i = new_index[std::size_t(bonds.i[b])],
                       j = new_index[std::size_t(bonds.j[b])];
    if (i < 0 || j < 0) continue;  // a bond inside a detached piece
    out.i.push_back(i);
    out.j.push_back(j);
    out.initial_length.push_back(bonds.initial_length[b]);
    out.initial_overlap.push_back(bonds.initial_overlap[b]);
  }
  packing = std::move(kept);
  bonds = std::move(out);
}

}  // namespace demfem::dem
