// HDF5 + XDMF input/output of the DEM stage (formats in docs/formats.md).
#pragma once

#include <string>

#include "common/h5file.h"
#include "dem/explicit_solver.h"
#include "dem/measure.h"
#include "dem/packing.h"
#include "dem/ucs_model.h"

namespace demfem::dem {

// Atomic. Throws h5::Error.
void write_packing(const std::string& path, const Packing& packing);
// Validates shapes, finite values, positive radii, centres inside the box, no duplicate
// centres; throws demfem::FileError with a one-line message.
Packing read_packing(const std::string& path);

// RUN/dem.h5 + RUN/dem.xdmf (spheres) + RUN/dem_bonds.xdmf (bonds as lines): spheres (initial
// position, radius, displacement, stress tensor, ν, coordination, volume, platen flag) and bonds
// (pairs, area, forces, ν). Atomic. With `parallel`, every rank of its communicator calls this
// with the same whole model and state, and each writes its block of every dataset through
// MPI-IO: the file a serial run writes (docs/distributed.md).
void write_dem_fields(const std::string& directory, const UcsModel& model, const DemState& state,
                      const UcsMeasurements& measurements, const h5::Parallel* parallel = nullptr);

}  // namespace demfem::dem
