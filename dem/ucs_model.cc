#include "dem/ucs_model.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dem/contact_law.h"
#include "dem/rattlers.h"

namespace demfem::dem {

namespace {

// Pseudo-inverse of a symmetric 3x3 tensor: a sphere whose bonds do not span 3D (one bond, or
// coplanar bonds) gets nothing in the missing directions instead of an unbounded value.
std::array<double, 9> symmetric_pseudo_inverse(const SymTensor& f) {
  Eigen::Matrix3d a;
  a << f.xx, f.xy, f.xz, f.xy, f.yy, f.yz, f.xz, f.yz, f.zz;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
  const Eigen::Vector3d w = eig.eigenvalues();
  Eigen::Vector3d inv = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (w(k) > 1e-8 * w.cwiseAbs().maxCoeff()) inv(k) = 1.0 / w(k);
  const Eigen::Matrix3d p = eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
  std::array<double, 9> out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = p(r, c);
  return out;
}

// platen_contact = cells. Each cell's faces on the box planes close its Eq. 11 volume (a wall
// face at distance h adds A h / 3, as a bond's face does: Eq. 11 then is the cell's volume),
// and a cell that reaches a platen plane without its centre on it meets the platen there
// through a wall bond (the platen spheres are driven instead).
void add_wall_bonds(UcsModel& m, const Packing& packing, const Material& material,
                    const WallAreas& wall_areas) {
  const std::size_t ns = packing.size();
  const Vec3 L = packing.box.size;
  const double G = shear_modulus(material.E, material.nu);
  for (std::size_t s = 0; s < ns; ++s) {
    const Vec3 p = packing.position[s];
    const double R = packing.radius[s];
    const double to_plane[6] = {p.x, L.x - p.x, p.y, L.y - p.y, p.z, L.z - p.z};
    for (int k = 0; k < 6; ++k)
      m.volume[s] += volume_contribution(wall_areas[s][k], std::max(0.0, to_plane[k]));
    for (int k = 4; k < 6; ++k) {
      const double A = wall_areas[s][k], h = to_plane[k];
      // Round-off slivers of a cell that only touches the plane carry nothing.
      if (m.platen[s] != 0 || !(A > 1e-12 * R * R) || !(h > 0)) continue;
      WallBond w;
      w.sphere = int(s);
      w.side = k == 4 ? -1 : 1;
      w.area = A;
      w.gap = h;
      w.kn = normal_stiffness(A, material.E, h);
      w.kt = tangential_stiffness(A, G, h);
      m.wall_bonds.push_back(w);
    }
    m.sphere_wall_offset[s + 1] = int(m.wall_bonds.size());
  }
}

// A platen plane with no centre on it (a packing made inside walls) meets, with platen_contact =
// centres, the spheres whose ball reaches it: they are driven together, as a rigid platen
// touching them would drive them, and the platen acts at their mean centre height.
void outermost_platens(UcsModel& m, const Packing& packing, double tolerance) {
  const std::size_t ns = packing.size();
  double height[2] = {0.0, packing.box.size.z};
  for (int side : {-1, 1}) {
    bool any = false;
    for (std::size_t s = 0; s < ns && !any; ++s) any = m.platen[s] == side;
    if (any) continue;
    double sum = 0;
    long count = 0;
    for (std::size_t s = 0; s < ns; ++s)
      if (m.platen[s] == 0 && reaches_platen(packing, s, side, tolerance)) {
        m.platen[s] = std::int8_t(side);
        sum += packing.position[s].z;
        ++count;
      }
    if (count == 0) continue;
    m.platen_rule[side < 0 ? 0 : 1] = "outermost";
    height[side < 0 ? 0 : 1] = sum / double(count);
  }
  m.platen_gap = height[1] - height[0];
}

// A dashpot on every bond: c = 2 γ √(m k) with m the pair's reduced mass, for k_n and k_t.
void add_bond_dashpots(UcsModel& m, double ratio) {
  const std::size_t nb = m.bonds.size();
  m.dashpot_normal.resize(nb);
  m.dashpot_tangential.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const double mi = m.mass[std::size_t(m.bonds.i[b])], mj = m.mass[std::size_t(m.bonds.j[b])];
    const double reduced = mi * mj / (mi + mj);
    m.dashpot_normal[b] = 2.0 * ratio * std::sqrt(reduced * m.kn[b]);
    m.dashpot_tangential[b] = 2.0 * ratio * std::sqrt(reduced * m.kt[b]);
  }
  if (m.bending_stiffness.empty()) return;
  // The rotational springs get theirs from the reduced moment of inertia (the authors' code
  // writes the pair's reduced mass here, which is not a rotational inertia).
  m.dashpot_bending.resize(nb);
  m.dashpot_torsion.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const double Ii = m.inertia[std::size_t(m.bonds.i[b])];
    const double Ij = m.inertia[std::size_t(m.bonds.j[b])];
    const double reduced = Ii * Ij / (Ii + Ij);
    m.dashpot_bending[b] = 2.0 * ratio * std::sqrt(reduced * m.bending_stiffness[b]);
    m.dashpot_torsion[b] = 2.0 * ratio * std::sqrt(reduced * m.torsion_stiffness[b]);
  }
}

// Bending and torsion springs of a bond of area A and length L0, the authors' (docs/kratos-
// reading.md §11): E I / L0 and G J / L0 with the second moments of the circle of that area,
// I = A² / (4π), J = 2 I, on the relative rotation scaled by (R1 + R2) / L0, times the factor.
void add_rotational_springs(UcsModel& m) {
  constexpr double pi = 3.14159265358979323846;
  const std::size_t nb = m.bonds.size();
  const double G = shear_modulus(m.material.E, m.material.nu);
  m.bending_stiffness.resize(nb);
  m.torsion_stiffness.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const double I = m.area[b] * m.area[b] / (4.0 * pi), L0 = m.bonds.initial_length[b];
    const double scale = (m.packing.radius[std::size_t(m.bonds.i[b])] +
                          m.packing.radius[std::size_t(m.bonds.j[b])]) /
                         L0;
    const double factor = m.options.rotational_spring_factor * scale;
    m.bending_stiffness[b] = factor * m.material.E * I / L0;
    m.torsion_stiffness[b] = factor * G * 2.0 * I / L0;
  }
}

}  // namespace

// skin_stress = inner_neighbour, the authors' rule (docs/kratos-reading.md §8): each skin sphere
// takes the stress of its first inner (non-skin) neighbour in bond order; a skin sphere without
// one takes it from its first neighbour served that way, and in a third pass from one served in
// the second. Every donor is then an inner sphere (a served neighbour's stress is its donor's).
// A skin sphere reached by none of the three keeps its own.
void choose_stress_donors(UcsModel& m) {
  m.donor_spheres.clear();
  const std::size_t ns = m.spheres();
  m.stress_donor.assign(ns, -1);
  std::vector<int> served_in(ns, 0);  // the pass that served a skin sphere (0: not yet)
  for (int pass = 1; pass <= 3; ++pass)
    for (std::size_t s = 0; s < ns; ++s) {
      if (!m.skin[s] || served_in[s] != 0) continue;
      for (int k = m.sphere_bond_offset[s]; k < m.sphere_bond_offset[s + 1]; ++k) {
        const int entry = m.sphere_bonds[std::size_t(k)];
        const int b = entry >= 0 ? entry : ~entry;
        const std::size_t other =
            std::size_t(entry >= 0 ? m.bonds.j[std::size_t(b)] : m.bonds.i[std::size_t(b)]);
        const bool donor = pass == 1 ? !m.skin[other] : served_in[other] == pass - 1;
        if (!donor) continue;
        m.stress_donor[s] = pass == 1 ? int(other) : m.stress_donor[other];
        served_in[s] = pass;
        break;
      }
    }
  for (std::size_t s = 0; s < ns; ++s)
    if (m.stress_donor[s] >= 0) m.donor_spheres.push_back(int(s));
}

Vec3 wall_bond_force(const WallBond& w, const UcsModel& model, Vec3 u, double platen_uz,
                     const SymTensor& stress, double& fn) {
  const Vec3 n = wall_normal(w.side);
  const bool extra = model.options.skin_extra_terms || !model.skin[std::size_t(w.sphere)];
  const double indentation = dot(u - Vec3{0.0, 0.0, platen_uz}, n);
  fn = normal_force(w.kn, indentation,
                    model.options.law.poisson_term && extra
                        ? poisson_force(w.area, model.material.nu, stress, n)
                        : 0.0);
  Vec3 f = -fn * n;
  // A bonded platen holds the far end in place: the spring pulls the sphere back.
  if (model.options.platens == Platens::bonded) f -= w.kt * (u - dot(u, n) * n);
  return f;
}

void index_sphere_bonds(UcsModel& m) {
  const std::size_t ns = m.spheres(), nb = m.bonds.size();
  m.coordination = coordination(m.bonds, ns);
  m.sphere_bond_offset.assign(ns + 1, 0);
  for (std::size_t s = 0; s < ns; ++s)
    m.sphere_bond_offset[s + 1] = m.sphere_bond_offset[s] + m.coordination[s];
  m.sphere_bonds.resize(2 * nb);
  std::vector<int> next(m.sphere_bond_offset.begin(), m.sphere_bond_offset.end() - 1);
  for (std::size_t b = 0; b < nb; ++b) {
    const int ki = next[std::size_t(m.bonds.i[b])]++, kj = next[std::size_t(m.bonds.j[b])]++;
    m.sphere_bonds[std::size_t(ki)] = int(b);
    m.sphere_bonds[std::size_t(kj)] = ~int(b);
  }
  if (!m.options.kernel_data) return;
  m.sphere_bond_ends.resize(2 * nb);
  for (std::size_t k = 0; k < 2 * nb; ++k) {
    const int entry = m.sphere_bonds[k];
    const std::size_t b = std::size_t(entry >= 0 ? entry : ~entry);
    m.sphere_bond_ends[k] = entry >= 0 ? SphereBondEnd{int(b), 1.0f, m.branch_i[b]}
                                       : SphereBondEnd{int(b), -1.0f, m.branch_j[b]};
  }
  m.bond_records.resize(nb);
  for (std::size_t b = 0; b < nb; ++b)
    m.bond_records[b] = {m.bonds.i[b], m.bonds.j[b], m.offset0(b), m.bonds.initial_length[b],
                         m.area[b],    m.kn[b],      m.kt[b]};
  m.schedule = kernel_schedule(m.bonds, ns);
}

UcsModel make_ucs_model(Packing packing, BondList bonds, std::vector<double> areas,
                        const Material& material, const ModelOptions& options,
                        const WallAreas& wall_areas) {
  if (areas.size() != bonds.size())
    throw std::invalid_argument("area count does not match bond count");
  const bool cells = options.platen_contact == PlatenContact::cells;
  if (cells && wall_areas.size() != packing.size())
    throw std::invalid_argument(
        "platen contact through the cells needs each sphere's wall areas (exact areas)");
  UcsModel m;
  m.material = material;
  m.options = options;
  m.kernel = resolve_bond_kernel(options);
  const std::size_t nb = bonds.size(), ns = packing.size();
  const double G = shear_modulus(material.E, material.nu);
  // UcsModel::offset0 before the packing and bonds are moved into the model.
  auto offset0 = [&packing, &bonds](std::size_t b) {
    return packing.position[std::size_t(bonds.j[b])] - packing.position[std::size_t(bonds.i[b])];
  };
  m.kn.resize(nb);
  m.kt.resize(nb);
  m.branch_i.resize(nb);
  m.branch_j.resize(nb);
  m.volume.assign(ns, 0.0);
  for (std::size_t b = 0; b < nb; ++b) {
    const int i = bonds.i[b], j = bonds.j[b];
    const double L0 = bonds.initial_length[b];
    m.kn[b] = normal_stiffness(areas[b], material.E, L0);
    m.kt[b] = tangential_stiffness(areas[b], G, L0);
    m.branch_i[b] = branch_length(packing.radius[i], bonds.initial_overlap[b]);
    m.branch_j[b] = branch_length(packing.radius[j], bonds.initial_overlap[b]);
    m.volume[i] += volume_contribution(areas[b], m.branch_i[b]);
    m.volume[j] += volume_contribution(areas[b], m.branch_j[b]);
  }
  m.platen.assign(ns, 0);
  for (std::size_t s = 0; s < ns; ++s) {
    const double z = packing.position[s].z, R = packing.radius[s];
    if (z <= options.face_tolerance * R) m.platen[s] = -1;
    if (z >= packing.box.size.z - options.face_tolerance * R) m.platen[s] = 1;
  }
  m.platen_gap = packing.box.size.z;
  if (!cells) outermost_platens(m, packing, options.face_tolerance);
  m.sphere_wall_offset.assign(ns + 1, 0);
  if (cells) add_wall_bonds(m, packing, material, wall_areas);
  if (options.stress_estimate == ModelOptions::StressEstimate::fabric) {
    std::vector<SymTensor> fabric(ns);
    for (std::size_t b = 0; b < nb; ++b) {
      const Vec3 n = (1.0 / bonds.initial_length[b]) * offset0(b);
      const SymTensor nn = symmetric_outer(n, n);
      fabric[bonds.i[b]] += (areas[b] * m.branch_i[b]) * nn;
      fabric[bonds.j[b]] += (areas[b] * m.branch_j[b]) * nn;
    }
    for (const WallBond& w : m.wall_bonds) {
      const Vec3 n = wall_normal(w.side);
      fabric[std::size_t(w.sphere)] += (w.area * w.gap) * symmetric_outer(n, n);
    }
    m.inverse_fabric.resize(ns);
    for (std::size_t s = 0; s < ns; ++s) m.inverse_fabric[s] = symmetric_pseudo_inverse(fabric[s]);
  }
  if (options.shear_source == ModelOptions::ShearSource::strain) {
    std::vector<SymTensor> dd(ns);
    for (std::size_t b = 0; b < nb; ++b) {
      const SymTensor t = symmetric_outer(offset0(b), offset0(b));
      dd[bonds.i[b]] += t;
      dd[bonds.j[b]] += t;
    }
    m.inverse_neighbour_fabric.resize(ns);
    for (std::size_t s = 0; s < ns; ++s)
      m.inverse_neighbour_fabric[s] = symmetric_pseudo_inverse(dd[s]);
  }
  constexpr double pi = 3.14159265358979323846;
  m.mass.resize(ns);
  m.inertia.resize(ns);
  for (std::size_t s = 0; s < ns; ++s) {
    const double R = packing.radius[s];
    const double sphere_volume = 4.0 / 3.0 * pi * R * R * R;
    if (options.volume_floor == VolumeFloor::sphere)
      m.volume[s] = std::max(m.volume[s], sphere_volume);
    const double v =
        options.mass == MassModel::representative && m.volume[s] > 0 ? m.volume[s] : sphere_volume;
    m.mass[s] = material.density * v * options.mass_scaling;
    m.inertia[s] = 0.4 * m.mass[s] * R * R;
  }
  m.skin = skin_spheres(packing, bonds, options.skin_rule, options.face_tolerance);
  m.area = std::move(areas);
  m.bonds = std::move(bonds);
  m.packing = std::move(packing);
  index_sphere_bonds(m);
  if (options.skin_stress == SkinStress::inner_neighbour) choose_stress_donors(m);
  if (options.rotational_spring_factor > 0) add_rotational_springs(m);
  if (options.bond_damping_ratio > 0) add_bond_dashpots(m, options.bond_damping_ratio);
  return m;
}

void displacement_gradients(const UcsModel& model, const std::vector<Vec3>& u,
                            std::vector<std::array<double, 9>>& gradient) {
  const std::size_t ns = model.spheres();
  // Σ Δu ⊗ d accumulates in `gradient` itself (its storage is reused from call to call), then
  // each sphere's sum is turned into its gradient in place.
  gradient.assign(ns, std::array<double, 9>{});
  for (std::size_t b = 0; b < model.bonds.size(); ++b) {
    const int i = model.bonds.i[b], j = model.bonds.j[b];
    const Vec3 du = u[j] - u[i], d = model.offset0(b);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const double t = du[r] * d[c];  // the same for both ends: (−Δu) ⊗ (−d)
        gradient[i][3 * r + c] += t;
        gradient[j][3 * r + c] += t;
      }
  }
  for (std::size_t s = 0; s < ns; ++s) {
    const std::array<double, 9> sum = gradient[s];
    const auto& k = model.inverse_neighbour_fabric[s];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        gradient[s][3 * r + c] =
            sum[3 * r] * k[c] + sum[3 * r + 1] * k[3 + c] + sum[3 * r + 2] * k[6 + c];
  }
}

Vec3 strain_shear_correction(const std::array<double, 9>& gradient_i,
                             const std::array<double, 9>& gradient_j, Vec3 n, double area,
                             double G) {
  Vec3 g{};  // H̄ᵀ n: g_b = Σ_a H̄_ab n_a, whose tangential part is ∂u_n/∂x_t
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c)
      g[c] += 0.5 * (gradient_i[3 * a + c] + gradient_j[3 * a + c]) * n[a];
  return (area * G) * (g - dot(g, n) * n);
}

SymTensor sphere_stress(const UcsModel& model, std::size_t s, const SymTensor& sum) {
  if (!model.inverse_fabric.empty()) {
    const auto& k = model.inverse_fabric[s];
    // sym(K T), K and T symmetric
    const double m[3][3] = {
        {sum.xx, sum.xy, sum.xz}, {sum.xy, sum.yy, sum.yz}, {sum.xz, sum.yz, sum.zz}};
    double p[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        p[r][c] = k[3 * r] * m[0][c] + k[3 * r + 1] * m[1][c] + k[3 * r + 2] * m[2][c];
    return {p[0][0],
            p[1][1],
            p[2][2],
            0.5 * (p[1][2] + p[2][1]),
            0.5 * (p[0][2] + p[2][0]),
            0.5 * (p[0][1] + p[1][0])};
  }
  return model.volume[s] > 0 ? (1.0 / model.volume[s]) * sum : SymTensor{};
}

}  // namespace demfem::dem
