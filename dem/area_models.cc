#include "dem/area_models.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace demfem::dem {
namespace {

constexpr double pi = 3.14159265358979323846;

struct TableRow {
  double faces, alpha;
};
// Table 1 of the paper.
constexpr std::array<TableRow, 5> alpha_table{
    {{4, 3.30797}, {6, 1.90986}, {8, 1.65399}, {12, 1.32503}, {20, 1.20657}}};

double interpolate(const TableRow& a, const TableRow& b, double n) {
  return a.alpha + (b.alpha - a.alpha) * (n - a.faces) / (b.faces - a.faces);
}

// Which box faces a sphere centre lies on: bit 2k for the low face of axis k, 2k+1 for the high.
int faces_touched(const Vec3& p, double radius, const Box& box, double tolerance) {
  int mask = 0;
  for (int k = 0; k < 3; ++k) {
    if (p[k] <= tolerance * radius) mask |= 1 << (2 * k);
    if (p[k] >= box.size[k] - tolerance * radius) mask |= 1 << (2 * k + 1);
  }
  return mask;
}

// Axes whose box face the sphere lies on (a sphere can only lie on one face per axis unless
// the box is thinner than the tolerance).
std::array<bool, 3> mirror_axes(int face_mask) {
  return {(face_mask & 3) != 0, (face_mask & 12) != 0, (face_mask & 48) != 0};
}

// The box faces with no centre on them (a packing made inside walls, docs/dem.md "Packings inside
// walls"): bit 2k for the low face of axis k, 2k+1 for the high.
int walled_faces(const Packing& packing, double tolerance) {
  int on_face = 0;
  for (std::size_t s = 0; s < packing.size(); ++s)
    on_face |= faces_touched(packing.position[s], packing.radius[s], packing.box, tolerance);
  return ~on_face & 63;
}

}  // namespace

double alpha_for_face_count(double n, AlphaOutsideTable outside) {
  const auto& first = alpha_table.front();
  const auto& last = alpha_table.back();
  if (outside == AlphaOutsideTable::constant_1_15 && (n < first.faces || n > last.faces))
    return 1.15;
  if (n <= first.faces) {
    return outside == AlphaOutsideTable::clamp ? first.alpha
                                               : interpolate(alpha_table[0], alpha_table[1], n);
  }
  if (n >= last.faces) {
    return outside == AlphaOutsideTable::clamp ? last.alpha
                                               : interpolate(alpha_table[3], alpha_table[4], n);
  }
  for (std::size_t k = 0; k + 1 < alpha_table.size(); ++k)
    if (n <= alpha_table[k + 1].faces) return interpolate(alpha_table[k], alpha_table[k + 1], n);
  return last.alpha;
}

// Eq. 24
double effective_radius(double radius, const std::vector<double>& overlaps) {
  if (overlaps.empty()) return radius;
  double sum = 0;
  for (double g : overlaps) sum += radius - 0.5 * g;
  return sum / overlaps.size();
}

// Eq. 23
double corrected_area(double alpha, double effective_radius, double area, double total_area) {
  return alpha * 4.0 * pi * effective_radius * effective_radius * area / total_area;
}

double initial_bond_area(double r1, double r2, InitialRadius which) {
  const double r = which == InitialRadius::min ? std::min(r1, r2) : 0.5 * (r1 + r2);
  return pi * r * r;
}

double skin_alpha(int bond_count) {
  return alpha_for_face_count(11, AlphaOutsideTable::clamp) * bond_count / 11.0;
}

double combine_bond_ends(double a_i, double a_j, bool skin_i, bool skin_j, AreaCombine how) {
  if (how == AreaCombine::inner_end && skin_i != skin_j) return skin_i ? a_j : a_i;
  return combine_end_areas(a_i, a_j, how);
}

double combine_end_areas(double a1, double a2, AreaCombine how) {
  switch (how) {
    case AreaCombine::mean:
    case AreaCombine::inner_end:  // the same kind at both ends
      return 0.5 * (a1 + a2);
    case AreaCombine::min:
      return std::min(a1, a2);
    case AreaCombine::harmonic:
      return 2.0 * a1 * a2 / (a1 + a2);
  }
  return 0.5 * (a1 + a2);
}

std::vector<double> alpha_end_areas(const Packing& packing, const BondList& bonds,
                                    const AreaOptions& options, const std::vector<char>& skin) {
  if (options.boundary == AlphaBoundary::skin_formula && skin.size() != packing.size())
    throw std::invalid_argument("the skin formula needs each sphere's skin flag");
  const std::size_t n = packing.size();
  // Bonds of each sphere (CSR), with the direction from the sphere to its neighbour.
  std::vector<std::size_t> start(n + 1, 0);
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    ++start[bonds.i[b] + 1];
    ++start[bonds.j[b] + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::size_t> fill(start.begin(), start.end() - 1), entry(start.back());
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    entry[fill[bonds.i[b]]++] = 2 * b;
    entry[fill[bonds.j[b]]++] = 2 * b + 1;
  }

  std::vector<double> end_area(2 * bonds.size(), 0.0);
  struct End {
    double initial_area;  // π r² of Eq. 23's A_i
    int images;           // 1, or 2 per box face the sphere lies on that the bond leaves
    double share;         // 1, or 1/2 per box face plane the bond lies in
  };
  std::vector<End> ends;
  std::vector<double> overlaps;  // one per face of the completed cell, for Eq. 24
  const int walled =
      options.boundary == AlphaBoundary::mirror ? walled_faces(packing, options.face_tolerance) : 0;
  for (std::size_t s = 0; s < n; ++s) {
    const double R = packing.radius[s];
    const int bond_count = int(start[s + 1] - start[s]);
    if (bond_count < options.min_faces) {  // below the gate: the initial areas, uncorrected
      for (std::size_t e = start[s]; e < start[s + 1]; ++e) {
        const std::size_t b = entry[e] / 2;
        const int other = entry[e] % 2 == 0 ? bonds.j[b] : bonds.i[b];
        end_area[entry[e]] = initial_bond_area(R, packing.radius[other], options.initial_radius);
      }
      continue;
    }
    const bool skin_formula = options.boundary == AlphaBoundary::skin_formula && skin[s];
    const int mask =
        options.boundary == AlphaBoundary::mirror
            ? faces_touched(packing.position[s], R, packing.box, options.face_tolerance)
            : 0;
    const auto mirrored = mirror_axes(mask);
    // With the mirror treatment a skin sphere's cell is completed by reflecting its bonds across
    // the faces it lies on: a bond that is not in a face plane gains an image per such face, and
    // a bond lying in the plane keeps only its half (quarter at an edge) of the closed cell's face.
    ends.clear();
    overlaps.clear();
    double total_area = 0;
    for (std::size_t e = start[s]; e < start[s + 1]; ++e) {
      const std::size_t b = entry[e] / 2;
      const int other = entry[e] % 2 == 0 ? bonds.j[b] : bonds.i[b];
      const Vec3 d = packing.position[other] - packing.position[s];
      End end{initial_bond_area(R, packing.radius[other], options.initial_radius), 1, 1.0};
      for (int k = 0; k < 3; ++k) {
        if (!mirrored[k]) continue;
        if (std::abs(d[k]) > options.face_tolerance * R)
          end.images *= 2;
        else
          end.share *= 0.5;
      }
      ends.push_back(end);
      total_area += end.images * end.initial_area;
      overlaps.insert(overlaps.end(), end.images, bonds.initial_overlap[b]);
    }
    // A wall closes the cell of a sphere whose ball reaches it: one more face, to the sphere's
    // own image across the wall (gap 2h), which counts in α and in the area shared out.
    for (int f = 0; f < 6; ++f) {
      if (!(walled & (1 << f)) || overlaps.empty()) continue;
      const int k = f / 2;
      const double h =
          f % 2 == 0 ? packing.position[s][k] : packing.box.size[k] - packing.position[s][k];
      if (h > (1 + options.face_tolerance) * R) continue;
      total_area += initial_bond_area(R, R, options.initial_radius);
      overlaps.push_back(2 * R - 2 * h);
    }
    if (overlaps.empty()) continue;
    const double r_star = effective_radius(R, overlaps);  // over the completed cell
    const double alpha = skin_formula
                             ? skin_alpha(bond_count)
                             : alpha_for_face_count(double(overlaps.size()), options.outside_table);
    for (std::size_t e = start[s]; e < start[s + 1]; ++e) {
      const End& end = ends[e - start[s]];
      end_area[entry[e]] = end.share * corrected_area(alpha, r_star, end.initial_area, total_area);
    }
  }
  return end_area;
}

std::vector<double> bond_areas(const Packing& packing, const BondList& bonds,
                               const AreaOptions& options, const std::vector<char>& skin) {
  std::vector<double> area(bonds.size());
  switch (options.model) {
    case AreaModel::min_radius:
    case AreaModel::mean_radius: {
      const auto which =
          options.model == AreaModel::min_radius ? InitialRadius::min : InitialRadius::mean;
      for (std::size_t b = 0; b < bonds.size(); ++b)
        area[b] = initial_bond_area(packing.radius[bonds.i[b]], packing.radius[bonds.j[b]], which);
      return area;
    }
    case AreaModel::alpha: {
      if (options.combine == AreaCombine::inner_end && skin.size() != packing.size())
        throw std::invalid_argument("combining by the inner end needs each sphere's skin flag");
      const std::vector<double> ends = alpha_end_areas(packing, bonds, options, skin);
      for (std::size_t b = 0; b < bonds.size(); ++b) {
        const bool si = !skin.empty() && skin[bonds.i[b]], sj = !skin.empty() && skin[bonds.j[b]];
        area[b] = combine_bond_ends(ends[2 * b], ends[2 * b + 1], si, sj, options.combine);
      }
      return area;
    }
    case AreaModel::exact:
      throw std::invalid_argument("exact areas are read from a power-diagram file");
  }
  return area;
}

AreaModel parse_area_model(const std::string& name) {
  if (name == "alpha") return AreaModel::alpha;
  if (name == "min_radius") return AreaModel::min_radius;
  if (name == "mean_radius") return AreaModel::mean_radius;
  if (name == "exact") return AreaModel::exact;
  throw std::invalid_argument(name);
}

const char* to_string(AreaModel m) {
  switch (m) {
    case AreaModel::alpha:
      return "alpha";
    case AreaModel::min_radius:
      return "min_radius";
    case AreaModel::mean_radius:
      return "mean_radius";
    case AreaModel::exact:
      return "exact";
  }
  return "?";
}

}  // namespace demfem::dem
