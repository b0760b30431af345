// Packings made elsewhere: plain text / CSV (`x y z r`, YADE's export.text), LAMMPS / LIGGGHTS
// dump files and demfem's HDF5, the format told from the file's content (docs/formats.md,
// "Imported packings"). Every reader ends in the same checks as read_packing; a bad file is
// refused with a FileError naming the file and the line.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dem/packing.h"

namespace demfem::dem {

enum class PackingFormat { hdf5, text, lammps };

// From the first bytes: the HDF5 signature, a line starting with "ITEM:" (LAMMPS), else text.
PackingFormat detect_packing_format(const std::string& path);
const char* format_name(PackingFormat format);

struct ImportedPacking {
  Packing packing;  // shifted so that the box is [0,Lx]x[0,Ly]x[0,Lz]
  PackingFormat format = PackingFormat::hdf5;
  // Where the box came from: "file" (HDF5 attribute, LAMMPS box bounds), "scene"
  // (specimen.size, centred on the packing's extent) or "extent" (the packing's extent).
  std::string box_source;
  Vec3 shift;  // added to every centre read from the file, m
};

// Reads any of the formats. `scene_box`: the scene's specimen.size if it gives one. A file box
// and a scene box that differ are refused (FileError naming both).
ImportedPacking import_packing(const std::string& path, const std::optional<Vec3>& scene_box);

// The packing's extent per axis: min and max of x − r and x + r (the walls it was made in).
void packing_extent(const Packing& packing, Vec3& lower, Vec3& upper);

}  // namespace demfem::dem
