// Verifying another DEM code (docs/compare.md, "Another code's result"): a DEM result written by
// another program in the foreign layout (docs/formats.md, "Foreign DEM results") is checked to
// belong to the scene's packing and material (the fingerprint), then put through the same FEM,
// comparison and verdict as demfem's own runs.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "apps/pipeline.h"

namespace demfem {

// Reads the foreign result, refuses one that does not belong to ctx.scene (FileError, one line:
// other centres or radii, other E, ν or strain, a shortening that is not the scene's strain),
// writes dem.h5 (demfem's layout), the FEM and the comparison into ctx.out_dir and returns the
// summary (sections packing, dem, fem, compare; the caller adds the verdict).
nlohmann::json compare_foreign_result(RunContext& ctx, const std::string& result_file);

}  // namespace demfem
