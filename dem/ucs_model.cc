#include "dem/ucs_model.h"

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

#include "dem/contact_law.h"

namespace demfem::dem {

UcsModel make_ucs_model(Packing packing, BondList bonds, std::vector<double> areas,
                        const Material& material, const ModelOptions& options) {
  if (areas.size() != bonds.size())
    throw std::invalid_argument("area count does not match bond count");
  UcsModel m;
  m.material = material;
  m.options = options;
  const std::size_t nb = bonds.size(), ns = packing.size();
  const double G = shear_modulus(material.E, material.nu);
  m.kn.resize(nb);
  m.kt.resize(nb);
  m.branch_i.resize(nb);
  m.branch_j.resize(nb);
  m.offset0.resize(nb);
  m.volume.assign(ns, 0.0);
  for (std::size_t b = 0; b < nb; ++b) {
    const int i = bonds.i[b], j = bonds.j[b];
    const double L0 = bonds.initial_length[b];
    m.kn[b] = normal_stiffness(areas[b], material.E, L0);
    m.kt[b] = tangential_stiffness(areas[b], G, L0);
    m.branch_i[b] = branch_length(packing.radius[i], bonds.initial_overlap[b]);
    m.branch_j[b] = branch_length(packing.radius[j], bonds.initial_overlap[b]);
    m.offset0[b] = packing.position[j] - packing.position[i];
    m.volume[i] += volume_contribution(areas[b], m.branch_i[b]);
    m.volume[j] += volume_contribution(areas[b], m.branch_j[b]);
  }
  if (options.stress_estimate == ModelOptions::StressEstimate::fabric) {
    std::vector<SymTensor> fabric(ns);
    for (std::size_t b = 0; b < nb; ++b) {
      const Vec3 n = (1.0 / bonds.initial_length[b]) * m.offset0[b];
      const SymTensor nn = symmetric_outer(n, n);
      fabric[bonds.i[b]] += (areas[b] * m.branch_i[b]) * nn;
      fabric[bonds.j[b]] += (areas[b] * m.branch_j[b]) * nn;
    }
    m.inverse_fabric.resize(ns);
    for (std::size_t s = 0; s < ns; ++s) {
      const SymTensor& f = fabric[s];
      Eigen::Matrix3d a;
      a << f.xx, f.xy, f.xz, f.xy, f.yy, f.yz, f.xz, f.yz, f.zz;
      // Pseudo-inverse: a sphere whose bonds do not span 3D (one bond, or coplanar bonds) has
      // no stress in the missing directions, instead of an unbounded one.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
      const Eigen::Vector3d w = eig.eigenvalues();
      Eigen::Vector3d inv = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k)
        if (w(k) > 1e-8 * w.cwiseAbs().maxCoeff()) inv(k) = 1.0 / w(k);
      const Eigen::Matrix3d p =
          eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) m.inverse_fabric[s][3 * r + c] = p(r, c);
    }
  }
  constexpr double pi = 3.14159265358979323846;
  m.mass.resize(ns);
  m.inertia.resize(ns);
  m.platen.assign(ns, 0);
  for (std::size_t s = 0; s < ns; ++s) {
    const double R = packing.radius[s];
    const double sphere_volume = 4.0 / 3.0 * pi * R * R * R;
    const double v =
        options.mass == MassModel::representative && m.volume[s] > 0 ? m.volume[s] : sphere_volume;
    m.mass[s] = material.density * v * options.mass_scaling;
    m.inertia[s] = 0.4 * m.mass[s] * R * R;
    const double z = packing.position[s].z;
    if (z <= options.face_tolerance * R) m.platen[s] = -1;
    if (z >= packing.box.size.z - options.face_tolerance * R) m.platen[s] = 1;
  }
  m.coordination = coordination(bonds, ns);
  m.area = std::move(areas);
  m.bonds = std::move(bonds);
  m.packing = std::move(packing);
  return m;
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
