#include "dem/partition.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>

namespace demfem::dem {
namespace {

// The 21 low bits of v spread to every third bit.
std::uint64_t spread_bits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

// Copies v[global[k]] for every k (nothing when v is empty: an array the options leave unused).
template <class T>
std::vector<T> pick(const std::vector<T>& v, const std::vector<int>& global) {
  std::vector<T> out;
  if (v.empty()) return out;
  out.reserve(global.size());
  for (const int g : global) out.push_back(v[std::size_t(g)]);
  return out;
}

// The other end of a sphere-bond entry.
int other_end(const UcsModel& m, int entry) {
  const std::size_t b = std::size_t(entry >= 0 ? entry : ~entry);
  return entry >= 0 ? m.bonds.j[b] : m.bonds.i[b];
}

}  // namespace

std::vector<std::uint64_t> morton_keys(const Packing& packing) {
  const Vec3 L = packing.box.size;
  constexpr double cells = double((1 << 21) - 1);
  auto cell = [&](double x, double length) {
    const double t = length > 0 ? std::clamp(x / length, 0.0, 1.0) : 0.0;
    return std::uint64_t(t * cells);
  };
  std::vector<std::uint64_t> keys(packing.size());
  for (std::size_t s = 0; s < packing.size(); ++s) {
    const Vec3 p = packing.position[s];
    keys[s] = spread_bits(cell(p.x, L.x)) | spread_bits(cell(p.y, L.y)) << 1 |
              spread_bits(cell(p.z, L.z)) << 2;
  }
  return keys;
}

std::vector<int> partition_spheres(const UcsModel& model, int parts) {
  if (parts < 1) throw std::invalid_argument("a partition needs at least one part");
  const std::size_t ns = model.spheres();
  const std::vector<std::uint64_t> keys = morton_keys(model.packing);
  std::vector<int> order(ns);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return keys[std::size_t(a)] != keys[std::size_t(b)]
               ? keys[std::size_t(a)] < keys[std::size_t(b)]
               : a < b;
  });
  double total = 0;
  for (std::size_t s = 0; s < ns; ++s) total += 1.0 + model.coordination[s];
  std::vector<int> owner(ns, 0);
  double before = 0;
  for (const int s : order) {
    const double w = 1.0 + model.coordination[std::size_t(s)];
    // The part whose share of the total holds this sphere's midpoint.
    owner[std::size_t(s)] = std::min(parts - 1, int((before + 0.5 * w) / total * parts));
    before += w;
  }
  return owner;
}

PartitionCost partition_cost(const UcsModel& model, const std::vector<int>& owner, int parts) {
  PartitionCost c;
  c.owned.assign(std::size_t(parts), 0);
  c.ghosts.assign(std::size_t(parts), 0);
  c.neighbours.assign(std::size_t(parts), 0);
  for (const int o : owner) ++c.owned[std::size_t(o)];
  // (part, foreign sphere) for every bond across parts, both ways; then each pair once.
  std::vector<std::uint64_t> ghost;
  for (std::size_t b = 0; b < model.bonds.size(); ++b) {
    const std::uint64_t i = std::uint64_t(model.bonds.i[b]), j = std::uint64_t(model.bonds.j[b]);
    const std::uint64_t oi = std::uint64_t(owner[i]), oj = std::uint64_t(owner[j]);
    if (oi == oj) continue;
    ghost.push_back(oi << 32 | j);
    ghost.push_back(oj << 32 | i);
  }
  std::sort(ghost.begin(), ghost.end());
  ghost.erase(std::unique(ghost.begin(), ghost.end()), ghost.end());
  std::vector<std::uint64_t> pairs;  // (part, the part that owns one of its ghosts)
  for (const std::uint64_t g : ghost) {
    const std::uint64_t part = g >> 32, sphere = g & 0xffffffffULL;
    ++c.ghosts[part];
    pairs.push_back(part << 32 | std::uint64_t(owner[sphere]));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  for (const std::uint64_t p : pairs) ++c.neighbours[p >> 32];
  return c;
}

ModelPart model_part(const UcsModel& whole, const std::vector<int>& owner, int rank) {
  const std::size_t ns = whole.spheres(), nb = whole.bonds.size();
  if (owner.size() != ns) throw std::invalid_argument("the partition does not match the model");
  ModelPart part;
  part.rank = rank;
  // 0: not here; 1: owned; 2: complete ghost (all its bonds here); 3: ghost.
  std::vector<char> role(ns, 0);
  for (std::size_t s = 0; s < ns; ++s)
    if (owner[s] == rank) role[s] = 1;
  auto mark_complete = [&](int s) {
    if (role[std::size_t(s)] == 0 || role[std::size_t(s)] == 3) role[std::size_t(s)] = 2;
  };
  const bool strain = whole.options.shear_source == ModelOptions::ShearSource::strain;
  for (std::size_t s = 0; s < ns; ++s) {
    if (role[s] != 1) continue;
    if (strain)
      for (int k = whole.sphere_bond_offset[s]; k < whole.sphere_bond_offset[s + 1]; ++k)
        mark_complete(other_end(whole, whole.sphere_bonds[std::size_t(k)]));
    if (!whole.stress_donor.empty() && whole.stress_donor[s] >= 0)
      mark_complete(whole.stress_donor[s]);
  }
  for (std::size_t s = 0; s < ns; ++s) {
    if (role[s] != 1 && role[s] != 2) continue;
    for (int k = whole.sphere_bond_offset[s]; k < whole.sphere_bond_offset[s + 1]; ++k) {
      const int o = other_end(whole, whole.sphere_bonds[std::size_t(k)]);
      if (role[std::size_t(o)] == 0) role[std::size_t(o)] = 3;
    }
  }
  for (std::size_t s = 0; s < ns; ++s)
    if (role[s] == 1) part.global_sphere.push_back(int(s));
  part.owned = part.global_sphere.size();
  for (std::size_t s = 0; s < ns; ++s)
    if (role[s] == 2 || role[s] == 3) part.global_sphere.push_back(int(s));
  std::vector<int> local(ns, -1);
  for (std::size_t k = 0; k < part.global_sphere.size(); ++k)
    local[std::size_t(part.global_sphere[k])] = int(k);
  for (std::size_t s = 0; s < ns; ++s) part.complete += role[s] == 1 || role[s] == 2;

  for (std::size_t b = 0; b < nb; ++b) {
    const int i = whole.bonds.i[b], j = whole.bonds.j[b];
    const bool needed = role[std::size_t(i)] == 1 || role[std::size_t(i)] == 2 ||
                        role[std::size_t(j)] == 1 || role[std::size_t(j)] == 2;
    if (!needed) continue;
    part.global_bond.push_back(int(b));
    part.owned_bond.push_back(role[std::size_t(i)] == 1);
  }

  UcsModel& m = part.model;
  const std::vector<int>& gs = part.global_sphere;
  const std::vector<int>& gb = part.global_bond;
  m.material = whole.material;
  m.options = whole.options;
  m.kernel = whole.kernel;
  m.platen_rule = whole.platen_rule;
  m.platen_gap = whole.platen_gap;
  m.packing.box = whole.packing.box;
  m.packing.kind = whole.packing.kind;
  m.packing.seed = whole.packing.seed;
  m.packing.position = pick(whole.packing.position, gs);
  m.packing.radius = pick(whole.packing.radius, gs);
  m.volume = pick(whole.volume, gs);
  m.inverse_fabric = pick(whole.inverse_fabric, gs);
  m.inverse_neighbour_fabric = pick(whole.inverse_neighbour_fabric, gs);
  m.mass = pick(whole.mass, gs);
  m.inertia = pick(whole.inertia, gs);
  m.platen = pick(whole.platen, gs);
  m.skin = pick(whole.skin, gs);

  m.bonds.i.reserve(gb.size());
  m.bonds.j.reserve(gb.size());
  for (const int b : gb) {
    m.bonds.i.push_back(local[std::size_t(whole.bonds.i[std::size_t(b)])]);
    m.bonds.j.push_back(local[std::size_t(whole.bonds.j[std::size_t(b)])]);
  }
  m.bonds.initial_length = pick(whole.bonds.initial_length, gb);
  m.bonds.initial_overlap = pick(whole.bonds.initial_overlap, gb);
  m.area = pick(whole.area, gb);
  m.kn = pick(whole.kn, gb);
  m.kt = pick(whole.kt, gb);
  m.branch_i = pick(whole.branch_i, gb);
  m.branch_j = pick(whole.branch_j, gb);
  m.dashpot_normal = pick(whole.dashpot_normal, gb);
  m.dashpot_tangential = pick(whole.dashpot_tangential, gb);
  m.bending_stiffness = pick(whole.bending_stiffness, gb);
  m.torsion_stiffness = pick(whole.torsion_stiffness, gb);
  m.dashpot_bending = pick(whole.dashpot_bending, gb);
  m.dashpot_torsion = pick(whole.dashpot_torsion, gb);

  // Each local sphere's bonds in local (= global) bond order, as make_ucs_model lists them. A
  // part's bonds to its ghosts do not keep i < j, so the kernel takes its plain two passes
  // (kernel_schedule returns no schedule), with the same bits.
  index_sphere_bonds(m);
  const std::size_t nl = gs.size();
  // An owned or complete sphere must have every bond it has in the whole model.
  for (std::size_t s = 0; s < nl; ++s) {
    const std::size_t g = std::size_t(gs[s]);
    const bool complete = role[g] == 1 || role[g] == 2;
    if (complete && m.coordination[s] != whole.coordination[g])
      throw std::logic_error("model_part: a complete sphere lost a bond");
  }

  m.sphere_wall_offset.assign(nl + 1, 0);
  for (std::size_t s = 0; s < nl; ++s) {
    const std::size_t g = std::size_t(gs[s]);
    for (int k = whole.sphere_wall_offset[g]; k < whole.sphere_wall_offset[g + 1]; ++k) {
      WallBond w = whole.wall_bonds[std::size_t(k)];
      w.sphere = int(s);
      m.wall_bonds.push_back(w);
      part.global_wall_bond.push_back(k);
    }
    m.sphere_wall_offset[s + 1] = int(m.wall_bonds.size());
  }

  if (!whole.stress_donor.empty()) {
    m.stress_donor.assign(nl, -1);
    for (std::size_t s = 0; s < nl; ++s) {
      const int donor = whole.stress_donor[std::size_t(gs[s])];
      // A ghost's donor may lie outside the part: its stress comes from its owner anyway.
      if (donor >= 0 && local[std::size_t(donor)] >= 0) {
        m.stress_donor[s] = local[std::size_t(donor)];
        m.donor_spheres.push_back(int(s));
      }
    }
  }
  for (std::size_t s = 0; s < part.owned; ++s) {
    const int donor = whole.stress_donor.empty() ? -1 : whole.stress_donor[std::size_t(gs[s])];
    if (donor >= 0 && !(role[std::size_t(donor)] == 1 || role[std::size_t(donor)] == 2))
      throw std::logic_error("model_part: an owned sphere's stress donor is not complete");
  }
  return part;
}

DemState part_state(const ModelPart& part, const DemState& whole) {
  DemState s;
  const std::vector<int>& gs = part.global_sphere;
  const std::vector<int>& gb = part.global_bond;
  s.u = pick(whole.u, gs);
  s.v = pick(whole.v, gs);
  s.force = pick(whole.force, gs);
  s.omega = pick(whole.omega, gs);
  s.moment = pick(whole.moment, gs);
  s.stress = pick(whole.stress, gs);
  s.shear_displacement = pick(whole.shear_displacement, gb);
  s.previous_spring = pick(whole.previous_spring, gb);
  s.normal_force = pick(whole.normal_force, gb);
  s.tangential_force = pick(whole.tangential_force, gb);
  s.bond_rotation = pick(whole.bond_rotation, gb);
  s.wall_normal_force = pick(whole.wall_normal_force, part.global_wall_bond);
  s.platen_travel = whole.platen_travel;
  return s;
}

}  // namespace demfem::dem
