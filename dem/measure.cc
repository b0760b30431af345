#include "dem/measure.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

namespace demfem::dem {

// Eq. 25
double macro_young_modulus(double reaction_force, double section, double strain) {
  return reaction_force / section / strain;
}

// Eq. 26
bool poisson_ratio_between(Vec3 initial, Vec3 final, double& nu) {
  const double xy_in = std::hypot(initial.x, initial.y), xy_fin = std::hypot(final.x, final.y);
  const double z_in = std::abs(initial.z), z_fin = std::abs(final.z);
  if (xy_in <= 0 || xy_fin <= 0 || z_in <= 0 || z_fin <= 0) return false;
  const double lateral = 1.0 - xy_in / xy_fin, axial = 1.0 - z_in / z_fin;
  if (axial == 0) return false;
  nu = -lateral / axial;
  return true;
}

double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(at)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - double(lo)) * (v[hi] - v[lo]);
}

namespace {

// The two most distant centres: candidates are the extreme spheres along the 13 lattice
// directions of a cube; the exact maximum is taken among them (the farthest pair of a point set
// lies on its convex hull, whose extreme points these directions sample).
std::pair<int, int> most_distant_pair(const std::vector<Vec3>& x) {
  static const double dirs[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1}, {1, 1, 0},  {1, -1, 0},
                                     {1, 0, 1},  {1, 0, -1}, {0, 1, 1}, {0, 1, -1}, {1, 1, 1},
                                     {1, 1, -1}, {1, -1, 1}, {-1, 1, 1}};
  std::vector<int> candidates;
  for (const auto& d : dirs) {
    const Vec3 dir{d[0], d[1], d[2]};
    auto key = [&](int k) { return dot(x[k], dir); };
    std::vector<int> order(x.size());
    std::iota(order.begin(), order.end(), 0);
    const std::size_t take = std::min<std::size_t>(4, x.size());
    std::partial_sort(order.begin(), order.begin() + take, order.end(),
                      [&](int a, int b) { return key(a) < key(b); });
    candidates.insert(candidates.end(), order.begin(), order.begin() + take);
    std::partial_sort(order.begin(), order.begin() + take, order.end(),
                      [&](int a, int b) { return key(a) > key(b); });
    candidates.insert(candidates.end(), order.begin(), order.begin() + take);
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  double best = -1;
  std::pair<int, int> pair{0, 0};
  for (std::size_t a = 0; a < candidates.size(); ++a)
    for (std::size_t b = a + 1; b < candidates.size(); ++b) {
      const Vec3 d = x[candidates[b]] - x[candidates[a]];
      const double l2 = dot(d, d);
      // Ties (opposite corners of a box) go to the lowest indices for reproducibility.
      if (l2 > best * (1 + 1e-12)) {
        best = l2;
        pair = {candidates[a], candidates[b]};
      }
    }
  return pair;
}

}  // namespace

UcsMeasurements measure_ucs(const UcsModel& model, const DemState& state,
                            const MeasureOptions& options) {
  UcsMeasurements m;
  const Packing& p = model.packing;
  const std::size_t ns = p.size(), nb = model.bonds.size();
  const Vec3 L = p.box.size;
  m.strain = options.strain;

  for (std::size_t i = 0; i < ns; ++i) {
    if (model.platen[i] > 0) m.reaction_top += state.force[i].z;     // pushed up by the specimen
    if (model.platen[i] < 0) m.reaction_bottom -= state.force[i].z;  // pushed down
  }
  // A wall bond in compression pushes its platen outwards.
  for (std::size_t k = 0; k < model.wall_bonds.size(); ++k)
    (model.wall_bonds[k].side > 0 ? m.reaction_top : m.reaction_bottom) +=
        state.wall_normal_force[k];
  m.E_macro =
      macro_young_modulus(0.5 * (m.reaction_top + m.reaction_bottom), L.x * L.y, options.strain);

  // Diagonal
  const auto [a, b] = most_distant_pair(p.position);
  m.diagonal_i = a;
  m.diagonal_j = b;
  {
    const Vec3 d0 = p.position[b] - p.position[a];
    const Vec3 d1 = d0 + state.u[b] - state.u[a];
    double nu = 0;
    m.nu_diagonal = poisson_ratio_between(d0, d1, nu) ? nu : std::nan("");
    if (std::isnan(m.nu_diagonal))
      m.undefined.emplace_back("nu_diagonal",
                               "the two most distant centres have no lateral or no axial "
                               "projection");
  }

  // Bonds
  const double sin_min = std::sin(options.bond_inclination_min_deg * 3.14159265358979323846 / 180);
  m.nu_per_bond.assign(nb, 0.0);
  m.bond_inclined.assign(nb, 0);
  std::vector<double> sphere_sum(ns, 0.0);
  std::vector<int> sphere_count(ns, 0);
  double sum = 0;
  std::vector<double> inclined_nu;
  double lateral_num = 0, lateral_den = 0, axial_num = 0, axial_den = 0;
  for (std::size_t k = 0; k < nb; ++k) {
    const int i = model.bonds.i[k], j = model.bonds.j[k];
    const Vec3 d0 = model.offset0(k);
    const double len = norm(d0);
    const double nz = std::abs(d0.z) / len, nxy = std::hypot(d0.x, d0.y) / len;
    if (nz < sin_min || nxy < sin_min) continue;
    double nu = 0;
    if (!poisson_ratio_between(d0, d0 + state.u[j] - state.u[i], nu)) continue;
    m.nu_per_bond[k] = nu;
    m.bond_inclined[k] = 1;
    inclined_nu.push_back(nu);
    const Vec3 d1 = d0 + state.u[j] - state.u[i];
    const double xy0 = std::hypot(d0.x, d0.y), z0 = std::abs(d0.z);
    lateral_num += (std::hypot(d1.x, d1.y) - xy0) * xy0;
    lateral_den += xy0 * xy0;
    axial_num += (std::abs(d1.z) - z0) * z0;
    axial_den += z0 * z0;
    sum += nu;
    ++m.inclined_bonds;
    sphere_sum[i] += nu;
    sphere_sum[j] += nu;
    ++sphere_count[i];
    ++sphere_count[j];
  }
  m.nu_bonds = m.inclined_bonds > 0 ? sum / m.inclined_bonds : 0.0;
  if (m.inclined_bonds == 0)
    m.undefined.emplace_back("nu_bonds", "no bond is inclined by more than " +
                                             std::to_string(options.bond_inclination_min_deg) +
                                             " degrees from the axes");
  if (m.inclined_bonds > 0) {
    m.nu_bonds_median = quantile(inclined_nu, 0.5);
    m.nu_bonds_p10 = quantile(inclined_nu, 0.1);
    m.nu_bonds_p90 = quantile(inclined_nu, 0.9);
    const double lateral = lateral_num / lateral_den, axial = axial_num / axial_den;
    m.nu_bonds_fit = axial != 0 ? -lateral / axial : 0.0;
  }
  m.nu_per_sphere.assign(ns, 0.0);
  for (std::size_t i = 0; i < ns; ++i)
    if (sphere_count[i] > 0) m.nu_per_sphere[i] = sphere_sum[i] / sphere_count[i];

  // Side faces: mean lateral displacement of the spheres on x = 0, x = Lx, y = 0, y = Ly.
  double lateral_strain_sum = 0;
  int measured_axes = 0;
  for (int axis = 0; axis < 2; ++axis) {
    double u_sum[2] = {0, 0}, x_sum[2] = {0, 0};
    long count[2] = {0, 0};
    bool outermost[2] = {false, false};
    for (int end = 0; end < 2; ++end) {
      // The centres on the face, or failing them the balls that reach it.
      for (double reach : {options.face_tolerance, 1.0 + options.face_tolerance}) {
        for (std::size_t i = 0; i < ns; ++i) {
          const double x = p.position[i][axis], r = reach * p.radius[i];
          if (end == 0 ? x <= r : x >= L[axis] - r) {
            u_sum[end] += state.u[i][axis];
            x_sum[end] += x;
            ++count[end];
          }
        }
        if (count[end] > 0) break;
        outermost[end] = true;
      }
      m.side_face_spheres[std::size_t(2 * axis + end)] = count[end];
      if (outermost[end]) m.side_face_rule[std::size_t(2 * axis + end)] = "outermost";
    }
    if (count[0] == 0 || count[1] == 0) continue;
    const double gauge =
        outermost[0] || outermost[1] ? x_sum[1] / count[1] - x_sum[0] / count[0] : L[axis];
    lateral_strain_sum += (u_sum[1] / count[1] - u_sum[0] / count[0]) / gauge;
    ++measured_axes;
  }
  if (measured_axes == 2) {
    m.nu_faces = 0.5 * lateral_strain_sum / options.strain;
  } else if (measured_axes == 1) {
    m.nu_faces = lateral_strain_sum / options.strain;
    m.undefined.emplace_back("nu_faces_axes",
                             "one pair of side faces has no sphere on or touching it: nu_faces "
                             "is the other pair's");
  } else {
    m.nu_faces = std::nan("");
    m.undefined.emplace_back("nu_faces", "no pair of side faces has spheres on or touching both");
  }

  // Interior fit u ≈ u0 + ∇u x over spheres away from every face.
  double mean_d = 0;
  for (double r : p.radius) mean_d += 2 * r;
  mean_d /= std::max<std::size_t>(1, ns);
  const double margin = options.interior_layers * mean_d;
  Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> atb = Eigen::Matrix<double, 4, 3>::Zero();
  double stress_zz = 0;
  for (std::size_t i = 0; i < ns; ++i) {
    const Vec3 x = p.position[i];
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && x[k] >= margin && x[k] <= L[k] - margin;
    if (!inside) continue;
    ++m.interior_spheres;
    const Eigen::Vector4d row(1.0, x.x - 0.5 * L.x, x.y - 0.5 * L.y, x.z - 0.5 * L.z);
    ata += row * row.transpose();
    for (int k = 0; k < 3; ++k) atb.col(k) += row * state.u[i][k];
    stress_zz += state.stress[i].zz;
  }
  m.nu_interior = m.E_interior = std::nan("");
  if (m.interior_spheres < 8) {
    const std::string why = std::to_string(m.interior_spheres) +
                            " sphere(s) lie at least measure.interior_layers mean diameters "
                            "from every face; the interior fit needs 8";
    m.undefined.emplace_back("E_interior", why);
    m.undefined.emplace_back("nu_interior", why);
  } else {
    const Eigen::Matrix<double, 4, 3> coef = ata.ldlt().solve(atb);
    const double exx = coef(1, 0), eyy = coef(2, 1), ezz = coef(3, 2);
    if (ezz == 0) {
      m.undefined.emplace_back("E_interior", "the interior spheres show no axial strain");
      m.undefined.emplace_back("nu_interior", "the interior spheres show no axial strain");
    } else {
      m.nu_interior = -0.5 * (exx + eyy) / ezz;
      // In equilibrium every horizontal section carries the platen force: the interior modulus
      // is that stress over the interior's own strain (soft or stiff skin layers drop out).
      m.E_interior = 0.5 * (m.reaction_top + m.reaction_bottom) / (L.x * L.y) / -ezz;
      m.interior_mean_stress_zz = stress_zz / m.interior_spheres;
      m.interior_strain_zz = -ezz;
    }
  }
  return m;
}

}  // namespace demfem::dem
