// DEM against FEM at the sphere centres: the field errors of one UCS run (docs/compare.md).
// The inputs are plain arrays, as the DEM and FEM stages wrote them (dem.h5, fem.h5): this file
// knows neither the DEM model nor deal.II, only the fields and the bond list.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/vec3.h"

namespace demfem::compare {

using Tensor3 = std::array<double, 9>;  // row-major 3x3

// What the DEM wrote: initial centres, final displacement, Eq. 10 sphere stress (tension
// positive) and the bonds with their Eq. 26 ν where it is defined.
struct DiscreteField {
  std::vector<Vec3> position, displacement;
  std::vector<Tensor3> stress;
  std::vector<double> radius;
  std::vector<std::array<std::int64_t, 2>> bonds;
  std::vector<double> bond_nu;
  std::vector<char> bond_inclined;
  Vec3 box;  // the specimen box the DEM ran in (dem.h5 attribute `box`)
};

// What the FEM wrote at the same centres.
struct ContinuumField {
  std::vector<Vec3> position, displacement;
  std::vector<Tensor3> strain, stress;
};

struct ComparisonOptions {
  Vec3 box;                    // [0,Lx]x[0,Ly]x[0,Lz]
  double interior_layers = 2;  // interior: at least this many mean diameters from every face
};

// A small rigid motion u = t + ω × x.
struct RigidMotion {
  Vec3 translation, rotation;
  Vec3 at(Vec3 x) const { return translation + cross(rotation, x); }
};

// Least-squares rigid motion of a displacement field: minimises Σ |d_i − (t + ω × x_i)|².
// The DEM's supports fix its rigid modes differently from the FEM's, so this part of the
// difference is not an error of the model.
RigidMotion fit_rigid_motion(const std::vector<Vec3>& position, const std::vector<Vec3>& d);

// Strain of each sphere from its bonded neighbours: the least-squares displacement gradient
// G = (Σ Δu ⊗ Δx)(Σ Δx ⊗ Δx)⁻¹ over its bonds, symmetrised. Exact for a linear field; a sphere
// whose branch vectors do not span 3D gets a zero strain and `valid` 0.
std::vector<Tensor3> neighbour_strain(const std::vector<Vec3>& position,
                                      const std::vector<Vec3>& displacement,
                                      const std::vector<std::array<std::int64_t, 2>>& bonds,
                                      std::vector<char>& valid);

// Error against distance from a boundary, in bins one half mean diameter wide.
struct Profile {
  std::vector<double> distance;  // bin centre, m
  std::vector<double> count;
  std::vector<double> strain_zz_ratio, stress_zz_ratio;  // bin mean DEM / bin mean FEM
  std::vector<double> strain_error, stress_error,
      displacement_error;  // RMS of the per-sphere errors
};

struct FieldComparison {
  RigidMotion rigid;
  double layer_thickness = 0;  // mean sphere diameter, m
  double interior_layers = 0;
  long interior_spheres = 0;
  // Relative L2 (root of the sum of squared errors over that of the FEM field) and relative max
  // (largest error over the largest FEM value), whole specimen and interior.
  double displacement_error_l2 = 0, displacement_error_max = 0;
  double displacement_error_l2_interior = 0, displacement_error_max_interior = 0;
  double strain_error_l2 = 0, strain_error_l2_interior = 0;
  double stress_error_l2 = 0, stress_error_l2_interior = 0;
  double stress_zz_mean_error = 0;  // mean σ_zz of the DEM spheres over that of the FEM − 1
  // The Poisson field (the paper's Fig. 9): Eq. 26 on every inclined bond, from the DEM and from
  // the FE displacement at the same two centres.
  double nu_field_mean = 0, nu_field_std = 0, nu_field_p05 = 0, nu_field_p95 = 0;
  double nu_field_fem_mean = 0, nu_field_error_rms = 0;
  long nu_field_bonds = 0;

  // Per sphere
  std::vector<Vec3> displacement_dem;  // rigid motion removed
  std::vector<Vec3> displacement_error;
  std::vector<double> displacement_error_relative, strain_error, stress_error;
  std::vector<Tensor3> strain_dem;
  std::vector<double> nu_dem, nu_fem, has_nu;
  std::vector<double> interior, platen_distance, side_distance;
  // Per bond
  std::vector<double> bond_nu_fem;
  Profile platen_profile, side_profile;
};

// Throws demfem::FileError when the two fields do not describe the same centres.
FieldComparison compare_fields(const DiscreteField& dem, const ContinuumField& fem,
                               const ComparisonOptions& options);

// dem.h5 and fem.h5 readers (docs/formats.md); throw demfem::FileError / h5::Error.
DiscreteField read_discrete_field(const std::string& dem_h5);
ContinuumField read_continuum_field(const std::string& fem_h5);

// RUN/compare.h5 + RUN/compare.xdmf (spheres coloured by error). Atomic.
void write_comparison(const std::string& directory, const DiscreteField& dem,
                      const ContinuumField& fem, const FieldComparison& c, Vec3 box);

}  // namespace demfem::compare
