// Contact-area models (paper Section 3.3): the area A_i that enters k_n, k_t, the Poisson and
// shear terms and the sphere volume of Eq. 11. Swappable by name (dem.area_model).
#pragma once

#include <string>
#include <vector>

#include "dem/bonds.h"
#include "dem/packing.h"

namespace demfem::dem {

enum class AreaModel { alpha, min_radius, mean_radius, exact };
enum class InitialRadius { mean, min };               // r of the initial area π r²
enum class AlphaOutsideTable { clamp, extrapolate };  // n < 4 or n > 20 (paper is silent)
enum class AlphaBoundary { mirror, literal };         // skin spheres (paper is silent)
enum class AreaCombine { mean, min, harmonic };       // a bond has two corrected ends

struct AreaOptions {
  AreaModel model = AreaModel::alpha;
  InitialRadius initial_radius = InitialRadius::mean;
  AlphaOutsideTable outside_table = AlphaOutsideTable::clamp;
  AlphaBoundary boundary = AlphaBoundary::mirror;
  AreaCombine combine = AreaCombine::mean;
  // A centre within face_tolerance * R of a box face lies on that face (skin sphere).
  double face_tolerance = 0.05;
};

// Table 1: α = A_polyhedron / A_sphere of the regular polyhedron with n faces tangent to a
// sphere, interpolated linearly in n; outside 4..20 clamped or extrapolated.
double alpha_for_face_count(double n, AlphaOutsideTable outside);

// Eq. 24: R* = mean over the n_c bonds of (R − γ_i / 2), γ_i the initial overlap (gap < 0).
double effective_radius(double radius, const std::vector<double>& overlaps);

// Eq. 23: A_i* = α · 4π R*² · A_i / A_total.
double corrected_area(double alpha, double effective_radius, double area, double total_area);

// Initial area π r² with r the minimum or the mean radius (R1 + R2) / 2 (the paper's formula
// for the mean is a typo).
double initial_bond_area(double r1, double r2, InitialRadius which);

// Combines the two corrected end areas of a bond.
double combine_end_areas(double a1, double a2, AreaCombine how);

// Per-bond areas for min_radius, mean_radius and alpha. (exact areas come from a file.)
std::vector<double> bond_areas(const Packing& packing, const BondList& bonds,
                               const AreaOptions& options);

// Per-sphere corrected end areas of the α model before combining (for the α-versus-exact study):
// end_area[2*b] is sphere i's end of bond b, end_area[2*b+1] sphere j's.
std::vector<double> alpha_end_areas(const Packing& packing, const BondList& bonds,
                                    const AreaOptions& options);

AreaModel parse_area_model(const std::string& name);  // throws std::invalid_argument
const char* to_string(AreaModel m);

}  // namespace demfem::dem
