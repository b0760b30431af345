#include "dem/ucs_model.h"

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
      const double a = f.xx, b = f.xy, c = f.xz, d = f.yy, e = f.yz, g = f.zz;
      const double det = a * (d * g - e * e) - b * (b * g - e * c) + c * (b * e - d * c);
      // A sphere whose bonds barely span 3D (det below 5 % of the isotropic value, e.g. one or two
      // bonds) falls back to the Eq. 11 volume: its inverse fabric would amplify the feedback.
      const double scale = std::pow(std::abs(a + d + g) / 3.0, 3);
      if (!(det > 0.05 * scale)) {
        const double v = m.volume[s] > 0 ? 1.0 / m.volume[s] : 0.0;
        m.inverse_fabric[s] = {v, 0, 0, 0, v, 0, 0, 0, v};
        continue;
      }
      const double k = 1.0 / det;
      m.inverse_fabric[s] = {k * (d * g - e * e), k * (c * e - b * g), k * (b * e - c * d),
                             k * (c * e - b * g), k * (a * g - c * c), k * (b * c - a * e),
                             k * (b * e - c * d), k * (b * c - a * e), k * (a * d - b * b)};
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

}  // namespace demfem::dem
