#include "compare/field_comparison.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "dem/measure.h"

namespace demfem::compare {
namespace {

double frobenius(const Tensor3& a) {
  double s = 0;
  for (double v : a) s += v * v;
  return std::sqrt(s);
}

Tensor3 difference(const Tensor3& a, const Tensor3& b) {
  Tensor3 d;
  for (int k = 0; k < 9; ++k) d[k] = a[k] - b[k];
  return d;
}

double root_mean_square(const std::vector<double>& v, const std::vector<char>& use) {
  double s = 0;
  long n = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (use[i]) s += v[i] * v[i], ++n;
  return n > 0 ? std::sqrt(s / n) : std::nan("");  // no spheres: no figure, not a zero error
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

// Distance from the nearer platen (z = 0 or Lz) and from the nearest side face.
double platen_distance(Vec3 x, Vec3 box) {
  return std::min(x.z, box.z - x.z);
}
double side_distance(Vec3 x, Vec3 box) {
  return std::min(std::min(x.x, box.x - x.x), std::min(x.y, box.y - x.y));
}

struct SphereErrors {
  const std::vector<double>& strain_error;
  const std::vector<double>& stress_error;
  const std::vector<double>& displacement_error;
  const std::vector<Tensor3>& strain_dem;
  const std::vector<char>& strain_valid;
  const ContinuumField& fem;
  const std::vector<Tensor3>& stress_dem;
};

// Bins of width `width` centred on 0, w, 2w, ...: lattice planes at multiples of half a
// diameter fall in the middle of a bin, not on an edge.
Profile boundary_profile(const std::vector<double>& distance, const std::vector<char>& include,
                         double width, const SphereErrors& e) {
  const double far = std::max(0.0, *std::max_element(distance.begin(), distance.end()));
  const std::size_t bins = std::size_t(std::floor(far / width + 0.5)) + 1;
  std::vector<double> n(bins), dem_strain(bins), fem_strain(bins), strain_n(bins), dem_stress(bins),
      fem_stress(bins), strain_sq(bins), stress_sq(bins), displacement_sq(bins);
  for (std::size_t i = 0; i < distance.size(); ++i) {
    if (!include[i]) continue;
    const double d = std::max(0.0, distance[i]);  // centres within the slack of a face
    const std::size_t k = std::min(bins - 1, std::size_t(std::floor(d / width + 0.5)));
    n[k] += 1;
    dem_stress[k] += e.stress_dem[i][8];
    fem_stress[k] += e.fem.stress[i][8];
    stress_sq[k] += e.stress_error[i] * e.stress_error[i];
    displacement_sq[k] += e.displacement_error[i] * e.displacement_error[i];
    if (e.strain_valid[i]) {
      strain_n[k] += 1;
      dem_strain[k] += e.strain_dem[i][8];
      fem_strain[k] += e.fem.strain[i][8];
      strain_sq[k] += e.strain_error[i] * e.strain_error[i];
    }
  }
  Profile p;
  const double nan = std::nan("");
  for (std::size_t k = 0; k < bins; ++k) {
    if (n[k] == 0) continue;
    p.distance.push_back(double(k) * width);
    p.count.push_back(n[k]);
    p.stress_zz_ratio.push_back(fem_stress[k] != 0 ? dem_stress[k] / fem_stress[k] : nan);
    p.stress_error.push_back(std::sqrt(stress_sq[k] / n[k]));
    p.displacement_error.push_back(std::sqrt(displacement_sq[k] / n[k]));
    p.strain_zz_ratio.push_back(
        strain_n[k] > 0 && fem_strain[k] != 0 ? dem_strain[k] / fem_strain[k] : nan);
    p.strain_error.push_back(strain_n[k] > 0 ? std::sqrt(strain_sq[k] / strain_n[k]) : nan);
  }
  return p;
}

void check_same_centres(const DiscreteField& dem, const ContinuumField& fem, Vec3 box) {
  if (fem.position.size() != dem.position.size())
    throw FileError("fem.h5 has " + std::to_string(fem.position.size()) +
                    " points but dem.h5 has " + std::to_string(dem.position.size()) +
                    " spheres: the two stages ran on different packings");
  const double tolerance = 1e-9 * std::max({box.x, box.y, box.z});
  for (std::size_t i = 0; i < dem.position.size(); ++i)
    if (!(norm(dem.position[i] - fem.position[i]) <= tolerance)) {
      std::ostringstream m;
      m << "fem.h5 point " << i << " is at (" << fem.position[i].x << ", " << fem.position[i].y
        << ", " << fem.position[i].z << ") but dem.h5 sphere " << i << " at (" << dem.position[i].x
        << ", " << dem.position[i].y << ", " << dem.position[i].z
        << "): the two stages ran on different packings";
      throw FileError(m.str());
    }
}

}  // namespace

RigidMotion fit_rigid_motion(const std::vector<Vec3>& position, const std::vector<Vec3>& d) {
  // Centred coordinates keep the 6x6 normal equations well conditioned.
  Vec3 centre;
  for (const Vec3& x : position) centre += x;
  centre = (1.0 / double(position.size())) * centre;
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  for (std::size_t i = 0; i < position.size(); ++i) {
    const Vec3 r = position[i] - centre;
    // u = t + ω × r = t − [r]× ω
    Eigen::Matrix<double, 3, 6> a;
    a << 1, 0, 0, 0, r.z, -r.y,  //
        0, 1, 0, -r.z, 0, r.x,   //
        0, 0, 1, r.y, -r.x, 0;
    normal += a.transpose() * a;
    rhs += a.transpose() * Eigen::Vector3d(d[i].x, d[i].y, d[i].z);
  }
  const Eigen::Matrix<double, 6, 1> p = normal.ldlt().solve(rhs);
  RigidMotion m;
  m.rotation = {p[3], p[4], p[5]};
  m.translation = Vec3{p[0], p[1], p[2]} - cross(m.rotation, centre);
  return m;
}

std::vector<Tensor3> neighbour_strain(const std::vector<Vec3>& position,
                                      const std::vector<Vec3>& displacement,
                                      const std::vector<std::array<std::int64_t, 2>>& bonds,
                                      std::vector<char>& valid) {
  const std::size_t n = position.size();
  std::vector<Eigen::Matrix3d> xx(n, Eigen::Matrix3d::Zero()), ux(n, Eigen::Matrix3d::Zero());
  for (const auto& [i, j] : bonds) {
    const Vec3 dx = position[j] - position[i], du = displacement[j] - displacement[i];
    const Eigen::Vector3d x(dx.x, dx.y, dx.z), u(du.x, du.y, du.z);
    const Eigen::Matrix3d outer_x = x * x.transpose(), outer_u = u * x.transpose();
    xx[i] += outer_x, xx[j] += outer_x;  // (−Δu)(−Δx)ᵀ = Δu Δxᵀ from the other end
    ux[i] += outer_u, ux[j] += outer_u;
  }
  std::vector<Tensor3> strain(n, Tensor3{});
  valid.assign(n, 0);
  for (std::size_t s = 0; s < n; ++s) {
    const double scale = xx[s].trace() / 3;
    if (!(scale > 0) || xx[s].determinant() < 1e-6 * scale * scale * scale) continue;
    const Eigen::Matrix3d g = ux[s] * xx[s].inverse();
    const Eigen::Matrix3d e = 0.5 * (g + g.transpose());
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) strain[s][3 * r + c] = e(r, c);
    valid[s] = 1;
  }
  return strain;
}

FieldComparison compare_fields(const DiscreteField& dem, const ContinuumField& fem,
                               const ComparisonOptions& options) {
  const Vec3 box = options.box;
  check_same_centres(dem, fem, box);
  const std::size_t n = dem.position.size(), nb = dem.bonds.size();
  if (n == 0) throw FileError("dem.h5 has no spheres");
  if (!(box.x > 0 && box.y > 0 && box.z > 0))
    throw FileError("dem.h5: the box must have positive sides");
  const double slack = 1e-9 * std::max({box.x, box.y, box.z});
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 x = dem.position[i];
    for (int k = 0; k < 3; ++k)
      if (!(x[k] >= -slack && x[k] <= box[k] + slack))
        throw FileError("dem.h5: sphere " + std::to_string(i) + " lies outside the box");
  }
  FieldComparison c;
  c.interior_layers = options.interior_layers;
  double radius_sum = 0;
  for (double r : dem.radius) {
    if (!(r > 0)) throw FileError("dem.h5: /spheres/radius must be positive");
    radius_sum += r;
  }
  c.layer_thickness = 2 * radius_sum / double(n);
  const double interior_distance = options.interior_layers * c.layer_thickness;

  std::vector<Vec3> difference_field(n);
  for (std::size_t i = 0; i < n; ++i)
    difference_field[i] = dem.displacement[i] - fem.displacement[i];
  c.rigid = fit_rigid_motion(dem.position, difference_field);

  std::vector<char> all(n, 1), inside(n, 0);
  c.interior.assign(n, 0);
  c.platen_distance.resize(n);
  c.side_distance.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    c.platen_distance[i] = platen_distance(dem.position[i], box);
    c.side_distance[i] = side_distance(dem.position[i], box);
    inside[i] =
        std::min(c.platen_distance[i], c.side_distance[i]) >= interior_distance;  // as dem/measure
    c.interior[i] = inside[i];
    c.interior_spheres += inside[i];
  }

  // Displacement
  c.displacement_dem.resize(n);
  c.displacement_error.resize(n);
  c.displacement_error_relative.resize(n);
  double fem_max = 0, fem_max_interior = 0, err_max = 0, err_max_interior = 0;
  double fem_sq = 0, fem_sq_interior = 0, err_sq = 0, err_sq_interior = 0;
  for (std::size_t i = 0; i < n; ++i) {
    c.displacement_dem[i] = dem.displacement[i] - c.rigid.at(dem.position[i]);
    c.displacement_error[i] = c.displacement_dem[i] - fem.displacement[i];
    const double e = norm(c.displacement_error[i]), f = norm(fem.displacement[i]);
    fem_max = std::max(fem_max, f), err_max = std::max(err_max, e);
    fem_sq += f * f, err_sq += e * e;
    if (inside[i]) {
      fem_max_interior = std::max(fem_max_interior, f),
      err_max_interior = std::max(err_max_interior, e);
      fem_sq_interior += f * f, err_sq_interior += e * e;
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    c.displacement_error_relative[i] = fem_max > 0 ? norm(c.displacement_error[i]) / fem_max : 0.0;
  auto ratio = [](double a, double b) { return b > 0 ? a / b : std::nan(""); };
  c.displacement_error_l2 = ratio(std::sqrt(err_sq), std::sqrt(fem_sq));
  c.displacement_error_max = ratio(err_max, fem_max);
  c.displacement_error_l2_interior = ratio(std::sqrt(err_sq_interior), std::sqrt(fem_sq_interior));
  c.displacement_error_max_interior = ratio(err_max_interior, fem_max_interior);

  // Strain and stress, each relative to the RMS of the FEM field's norm
  std::vector<char> strain_valid;
  c.strain_dem = neighbour_strain(dem.position, c.displacement_dem, dem.bonds, strain_valid);
  c.strain_error.assign(n, std::nan(""));  // NaN where the bonds do not span 3D
  c.stress_error.assign(n, 0.0);
  std::vector<double> fem_strain_norm(n), fem_stress_norm(n);
  for (std::size_t i = 0; i < n; ++i) {
    fem_strain_norm[i] = frobenius(fem.strain[i]);
    fem_stress_norm[i] = frobenius(fem.stress[i]);
  }
  std::vector<char> strain_inside(n);
  for (std::size_t i = 0; i < n; ++i) strain_inside[i] = strain_valid[i] && inside[i];
  const double strain_scale = root_mean_square(fem_strain_norm, strain_valid);
  const double stress_scale = root_mean_square(fem_stress_norm, all);
  double dem_szz = 0, fem_szz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (strain_valid[i] && strain_scale > 0)
      c.strain_error[i] = frobenius(difference(c.strain_dem[i], fem.strain[i])) / strain_scale;
    if (stress_scale > 0)
      c.stress_error[i] = frobenius(difference(dem.stress[i], fem.stress[i])) / stress_scale;
    dem_szz += dem.stress[i][8], fem_szz += fem.stress[i][8];
  }
  c.strain_error_l2 = root_mean_square(c.strain_error, strain_valid);
  c.strain_error_l2_interior = root_mean_square(c.strain_error, strain_inside);
  c.stress_error_l2 = root_mean_square(c.stress_error, all);
  c.stress_error_l2_interior = root_mean_square(c.stress_error, inside);
  c.stress_zz_mean_error = fem_szz != 0 ? dem_szz / fem_szz - 1.0 : std::nan("");

  // Poisson field: Eq. 26 per inclined bond, DEM against the FE displacement on the same bond
  c.bond_nu_fem.assign(nb, 0.0);
  std::vector<double> dem_values, fem_values, sphere_dem(n, 0.0), sphere_fem(n, 0.0),
      sphere_count(n, 0.0);
  double diff_sq = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    if (!dem.bond_inclined[b]) continue;
    const auto [i, j] = dem.bonds[b];
    const Vec3 initial = dem.position[j] - dem.position[i];
    const Vec3 final = initial + fem.displacement[j] - fem.displacement[i];
    double nu_fem = 0;
    if (!dem::poisson_ratio_between(initial, final, nu_fem)) continue;
    c.bond_nu_fem[b] = nu_fem;
    dem_values.push_back(dem.bond_nu[b]);
    fem_values.push_back(nu_fem);
    diff_sq += (dem.bond_nu[b] - nu_fem) * (dem.bond_nu[b] - nu_fem);
    for (std::int64_t s : {i, j}) {
      sphere_dem[s] += dem.bond_nu[b];
      sphere_fem[s] += nu_fem;
      sphere_count[s] += 1;
    }
  }
  c.nu_field_bonds = long(dem_values.size());
  c.nu_field_mean = c.nu_field_std = c.nu_field_p05 = c.nu_field_p95 = std::nan("");
  c.nu_field_fem_mean = c.nu_field_error_rms = std::nan("");
  if (!dem_values.empty()) {
    const double m = std::accumulate(dem_values.begin(), dem_values.end(), 0.0) / dem_values.size();
    double var = 0;
    for (double v : dem_values) var += (v - m) * (v - m);
    c.nu_field_mean = m;
    c.nu_field_std = std::sqrt(var / dem_values.size());
    c.nu_field_p05 = percentile(dem_values, 0.05);
    c.nu_field_p95 = percentile(dem_values, 0.95);
    c.nu_field_fem_mean =
        std::accumulate(fem_values.begin(), fem_values.end(), 0.0) / fem_values.size();
    c.nu_field_error_rms = std::sqrt(diff_sq / dem_values.size());
  }
  c.nu_dem.assign(n, 0.0);
  c.nu_fem.assign(n, 0.0);
  c.has_nu.assign(n, 0.0);
  for (std::size_t s = 0; s < n; ++s)
    if (sphere_count[s] > 0) {
      c.nu_dem[s] = sphere_dem[s] / sphere_count[s];
      c.nu_fem[s] = sphere_fem[s] / sphere_count[s];
      c.has_nu[s] = 1.0;
    }

  // Boundary layers: against the platens over all spheres; against the side faces over the
  // spheres away from the platens, so that the two layers do not mix.
  const SphereErrors errors{c.strain_error, c.stress_error, c.displacement_error_relative,
                            c.strain_dem,   strain_valid,   fem,
                            dem.stress};
  c.platen_profile = boundary_profile(c.platen_distance, all, c.layer_thickness / 2, errors);
  std::vector<char> away_from_platens(n);
  for (std::size_t i = 0; i < n; ++i)
    away_from_platens[i] = c.platen_distance[i] >= interior_distance;
  if (std::any_of(away_from_platens.begin(), away_from_platens.end(), [](char v) { return v; }))
    c.side_profile =
        boundary_profile(c.side_distance, away_from_platens, c.layer_thickness / 2, errors);
  return c;
}

namespace {

// Every field read is checked to be finite as it is read: a corrupt run directory is one line,
// not NaN figures.
std::vector<double> read_finite(const h5::File& f, const std::string& name) {
  std::vector<double> v = f.read_doubles(name);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw FileError(f.path() + ": " + name + " has a non-finite value at entry " +
                      std::to_string(i));
  return v;
}

std::vector<Vec3> read_vectors(const h5::File& f, const std::string& name, std::size_t rows) {
  const auto shape = f.shape(name);
  if (shape.size() != 2 || shape[1] != 3 || (rows != std::size_t(-1) && shape[0] != rows))
    throw FileError(f.path() + ": " + name + " must have shape (" +
                    (rows == std::size_t(-1) ? std::string("N") : std::to_string(rows)) + ", 3)");
  return unflatten_vectors(read_finite(f, name));
}

std::vector<Tensor3> read_tensors(const h5::File& f, const std::string& name, std::size_t rows) {
  const auto shape = f.shape(name);
  if (shape.size() != 2 || shape[1] != 9 || shape[0] != rows)
    throw FileError(f.path() + ": " + name + " must have shape (" + std::to_string(rows) + ", 9)");
  const std::vector<double> v = read_finite(f, name);
  std::vector<Tensor3> out(rows);
  for (std::size_t i = 0; i < rows; ++i) std::copy(&v[9 * i], &v[9 * i] + 9, out[i].begin());
  return out;
}

std::vector<double> read_scalars(const h5::File& f, const std::string& name, std::size_t rows) {
  const auto shape = f.shape(name);
  if (shape.size() != 1 || shape[0] != rows)
    throw FileError(f.path() + ": " + name + " must have shape (" + std::to_string(rows) + ")");
  return read_finite(f, name);
}

}  // namespace

DiscreteField read_discrete_field(const std::string& dem_h5) {
  h5::File f(dem_h5, h5::File::Mode::read);
  DiscreteField d;
  const std::vector<double> box = f.read_attribute_doubles("/", "box");
  if (box.size() != 3) throw FileError(dem_h5 + ": attribute box must hold 3 numbers");
  d.box = {box[0], box[1], box[2]};
  d.position = read_vectors(f, "/spheres/position", std::size_t(-1));
  const std::size_t n = d.position.size();
  d.displacement = read_vectors(f, "/spheres/displacement", n);
  d.stress = read_tensors(f, "/spheres/stress", n);
  d.radius = read_scalars(f, "/spheres/radius", n);
  const auto pair_shape = f.shape("/bonds/pairs");
  if (pair_shape.size() != 2 || pair_shape[1] != 2)
    throw FileError(dem_h5 + ": /bonds/pairs must have shape (M, 2)");
  const std::size_t nb = pair_shape[0];
  const std::vector<std::int64_t> pairs = f.read_integers("/bonds/pairs");
  d.bonds.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const std::int64_t i = pairs[2 * b], j = pairs[2 * b + 1];
    if (i < 0 || j < 0 || std::size_t(i) >= n || std::size_t(j) >= n || i == j)
      throw FileError(dem_h5 + ": /bonds/pairs row " + std::to_string(b) +
                      " names a sphere outside 0.." + std::to_string(n - 1));
    d.bonds[b] = {i, j};
  }
  d.bond_nu = read_scalars(f, "/bonds/nu", nb);
  const std::vector<double> inclined = read_scalars(f, "/bonds/inclined", nb);
  d.bond_inclined.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) d.bond_inclined[b] = inclined[b] != 0;
  return d;
}

ContinuumField read_continuum_field(const std::string& fem_h5) {
  h5::File f(fem_h5, h5::File::Mode::read);
  ContinuumField c;
  c.position = read_vectors(f, "/points/position", std::size_t(-1));
  const std::size_t n = c.position.size();
  c.displacement = read_vectors(f, "/points/displacement", n);
  c.strain = read_tensors(f, "/points/strain", n);
  c.stress = read_tensors(f, "/points/stress", n);
  return c;
}

namespace {

std::vector<double> flatten(const std::vector<Tensor3>& v) {
  std::vector<double> out(9 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i) std::copy(v[i].begin(), v[i].end(), &out[9 * i]);
  return out;
}

void write_profile(h5::File& f, const std::string& group, const Profile& p) {
  const std::vector<std::uint64_t> shape{p.distance.size()};
  f.write(group + "/distance", p.distance, shape);
  f.write(group + "/count", p.count, shape);
  f.write(group + "/strain_zz_ratio", p.strain_zz_ratio, shape);
  f.write(group + "/stress_zz_ratio", p.stress_zz_ratio, shape);
  f.write(group + "/strain_error", p.strain_error, shape);
  f.write(group + "/stress_error", p.stress_error, shape);
  f.write(group + "/displacement_error", p.displacement_error, shape);
}

}  // namespace

void write_comparison(const std::string& directory, const DiscreteField& dem,
                      const ContinuumField& fem, const FieldComparison& c, Vec3 box) {
  using u64 = std::uint64_t;
  const u64 n = dem.position.size(), nb = dem.bonds.size();
  {
    AtomicPath target(directory + "/compare.h5");
    {
      h5::File f(target.temporary(), h5::File::Mode::create_truncate);
      f.write("/spheres/position", flatten(dem.position), {n, 3});
      std::vector<std::int64_t> index(n);
      std::iota(index.begin(), index.end(), std::int64_t{0});
      f.write("/spheres/index", index, {n});
      f.write("/spheres/displacement_dem", flatten(c.displacement_dem), {n, 3});
      f.write("/spheres/displacement_fem", flatten(fem.displacement), {n, 3});
      f.write("/spheres/displacement_error", flatten(c.displacement_error), {n, 3});
      f.write("/spheres/displacement_error_relative", c.displacement_error_relative, {n});
      f.write("/spheres/strain_dem", flatten(c.strain_dem), {n, 9});
      f.write("/spheres/strain_fem", flatten(fem.strain), {n, 9});
      f.write("/spheres/strain_error", c.strain_error, {n});
      f.write("/spheres/stress_error", c.stress_error, {n});
      f.write("/spheres/nu_dem", c.nu_dem, {n});
      f.write("/spheres/nu_fem", c.nu_fem, {n});
      f.write("/spheres/has_nu", c.has_nu, {n});
      f.write("/spheres/interior", c.interior, {n});
      f.write("/spheres/platen_distance", c.platen_distance, {n});
      f.write("/spheres/side_distance", c.side_distance, {n});
      std::vector<std::int64_t> pairs(2 * nb);
      std::vector<double> nu_dem(nb), inclined(nb);
      for (u64 b = 0; b < nb; ++b) {
        pairs[2 * b] = dem.bonds[b][0], pairs[2 * b + 1] = dem.bonds[b][1];
        nu_dem[b] = dem.bond_nu[b], inclined[b] = dem.bond_inclined[b];
      }
      f.write("/bonds/pairs", pairs, {nb, 2});
      f.write("/bonds/nu_dem", nu_dem, {nb});
      f.write("/bonds/nu_fem", c.bond_nu_fem, {nb});
      f.write("/bonds/inclined", inclined, {nb});
      write_profile(f, "/profiles/platen", c.platen_profile);
      write_profile(f, "/profiles/side", c.side_profile);
      f.write_attribute("/", "box", std::vector<double>{box.x, box.y, box.z});
      f.write_attribute("/", "layer_thickness", std::vector<double>{c.layer_thickness});
      f.write_attribute("/", "interior_layers", std::vector<double>{c.interior_layers});
    }
    target.commit();
  }
  // ParaView: the spheres as points, coloured by any of the errors.
  auto item = [&](const std::string& dataset, u64 cols) {
    std::ostringstream s;
    s << "<DataItem Dimensions=\"" << n;
    if (cols > 1) s << " " << cols;
    s << "\" NumberType=\"" << (dataset == "/spheres/index" ? "Int" : "Float")
      << "\" Precision=\"8\" Format=\"HDF\">compare.h5:" << dataset << "</DataItem>";
    return s.str();
  };
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n";
  x << "  <Grid Name=\"comparison\" GridType=\"Uniform\">\n";
  x << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
    << "\" NodesPerElement=\"1\">" << item("/spheres/index", 1) << "</Topology>\n";
  x << "   <Geometry GeometryType=\"XYZ\">" << item("/spheres/position", 3) << "</Geometry>\n";
  const std::pair<const char*, u64> fields[] = {{"displacement_dem", 3},
                                                {"displacement_fem", 3},
                                                {"displacement_error", 3},
                                                {"displacement_error_relative", 1},
                                                {"strain_error", 1},
                                                {"stress_error", 1},
                                                {"nu_dem", 1},
                                                {"nu_fem", 1},
                                                {"has_nu", 1},
                                                {"interior", 1},
                                                {"strain_dem", 9},
                                                {"strain_fem", 9}};
  for (const auto& [name, cols] : fields) {
    const char* type = cols == 1 ? "Scalar" : (cols == 3 ? "Vector" : "Tensor");
    x << "   <Attribute Name=\"" << name << "\" AttributeType=\"" << type << "\" Center=\"Node\">"
      << item(std::string("/spheres/") + name, cols) << "</Attribute>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomically(directory + "/compare.xdmf", x.str());
}

}  // namespace demfem::compare
