// Sphere packings in the specimen box [0,Lx]x[0,Ly]x[0,Lz] and their generators.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dem/vec3.h"

namespace demfem::dem {

// The specimen box. The box faces pass through the centres of the boundary spheres
// (method notes §1): the stress section is Lx*Ly and the strain is measured between
// the centre planes of the top and bottom layers.
struct Box {
  Vec3 size;  // [Lx, Ly, Lz] in metres
  double volume() const { return size.x * size.y * size.z; }
};

struct Packing {
  Box box;
  std::vector<Vec3> position;  // sphere centres, metres
  std::vector<double> radius;  // metres
  std::string kind;            // "cartesian", "staggered", "random", "file"
  std::uint64_t seed = 0;      // generator seed (random packings), recorded for reproducibility
  std::size_t size() const { return position.size(); }
};

// Simple cubic lattice of spacing `spacing`, spheres of diameter `diameter`, centres on the
// box faces. Fails (std::invalid_argument) unless each box side is a whole number of spacings.
Packing cartesian_packing(const Box& box, double diameter, double spacing);

// Body-centred cubic lattice of constant `lattice_constant`: the corner lattice with centres on
// the box faces plus one sphere at the centre of every lattice cell.
Packing staggered_packing(const Box& box, double diameter, double lattice_constant);

// Number of lattice intervals of `spacing` in `length`; throws if not an integer (to 1e-9).
int lattice_intervals(double length, double spacing, const char* what);

}  // namespace demfem::dem
