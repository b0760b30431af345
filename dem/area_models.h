// Contact-area models (paper Section 3.3): the area A_i that enters k_n, k_t, the Poisson and
// shear terms and the sphere volume of Eq. 11. Swappable by name (dem.area_model).
#pragma once

#include <string>
#include <vector>

#include "dem/bonds.h"
#include "dem/packing.h"

namespace demfem::dem {

enum class AreaModel { alpha, min_radius, mean_radius, exact };
enum class InitialRadius { mean, min };  // r of the initial area π r²
// n < 4 or n > 20 (the paper is silent): the table's end values, the line through its last two
// rows, or the authors' 1.15 (docs/kratos-reading.md §1).
enum class AlphaOutsideTable { clamp, extrapolate, constant_1_15 };
// Skin spheres (the paper is silent): the cell completed by mirror images, Eq. 23 on the open
// cell as it is, or the authors' skin factor α(11) · n / 11 (docs/kratos-reading.md §2).
enum class AlphaBoundary { mirror, literal, skin_formula };
// A bond has two corrected ends: their mean, min or harmonic mean, or the authors' rule (the
// inner end's area when one end is skin and the other is not, else the mean).
enum class AreaCombine { mean, min, harmonic, inner_end };

struct AreaOptions {
  AreaModel model = AreaModel::alpha;
  InitialRadius initial_radius = InitialRadius::mean;
  AlphaOutsideTable outside_table = AlphaOutsideTable::clamp;
  AlphaBoundary boundary = AlphaBoundary::mirror;
  AreaCombine combine = AreaCombine::mean;
  // A centre within face_tolerance * R of a box face lies on that face (skin sphere).
  double face_tolerance = 0.05;
  // α only for spheres with at least this many bonds; the others keep the initial areas π r²
  // (the authors' gate: 6, older copies 4; 0 = every sphere).
  int min_faces = 0;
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

// The authors' skin factor (docs/kratos-reading.md §2): a skin sphere with n bonds gets
// α(11) · n / 11 in place of α(n), as if its open cell's faces were n of an 11-faced one.
double skin_alpha(int bond_count);

// The bond area from its two ends' corrected areas; `skin_i`, `skin_j` matter to inner_end only.
double combine_bond_ends(double a_i, double a_j, bool skin_i, bool skin_j, AreaCombine how);

// Per-bond areas for min_radius, mean_radius and alpha. (exact areas come from a file.)
// `skin` (per sphere, or empty) is read by boundary = skin_formula and combine = inner_end.
std::vector<double> bond_areas(const Packing& packing, const BondList& bonds,
                               const AreaOptions& options, const std::vector<char>& skin = {});

// Per-sphere corrected end areas of the α model before combining (for the α-versus-exact study):
// end_area[2*b] is sphere i's end of bond b, end_area[2*b+1] sphere j's.
std::vector<double> alpha_end_areas(const Packing& packing, const BondList& bonds,
                                    const AreaOptions& options, const std::vector<char>& skin = {});

AreaModel parse_area_model(const std::string& name);  // throws std::invalid_argument
const char* to_string(AreaModel m);

}  // namespace demfem::dem
