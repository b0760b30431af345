// The data flow of a run: scene -> packing -> bonds -> areas -> DEM solve -> FEM reference ->
// summary. Each stage writes what the next one reads into the run directory.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "common/scene.h"
#include "dem/bonds.h"
#include "dem/packing.h"
#include "dem/ucs_model.h"

namespace demfem {

struct RunContext {
  Scene scene;
  std::string out_dir;
  int mpi_rank = 0, mpi_size = 1;
  bool progress = false;  // terminal progress lines
  // Checkpoints of the explicit DEM (docs/cli.md): the file beside the output directory, the
  // interval in steps (0: only when a signal stops the run), whether to continue from it, the
  // flag a SIGINT/SIGTERM handler raises, and a fingerprint of the scene file it belongs to.
  std::string checkpoint_path;
  long checkpoint_every = 0;
  bool resume = false;
  const volatile int* stop = nullptr;
  std::string scene_fingerprint;
};

// JSON null instead of a non-finite number: no NaN ever reaches a table.
inline nlohmann::json finite_or_null(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}

// measured / expected − 1 (the difference itself where expected is 0).
inline double relative_error(double measured, double expected) {
  return expected != 0 ? measured / expected - 1.0 : measured - expected;
}

// Checks everything that can be checked before any output exists: the scene (done by
// read_scene), the FEM section, input files. Throws InputError / FileError.
void validate_run_inputs(const Scene& scene);

// The scene's packing: generated, or read from packing.file in any format
// dem/packing_import.h reads; then `source` (if given) says which format and where the box
// came from.
dem::Packing make_packing(const Scene& scene, nlohmann::json* source = nullptr);

// specimen.size from the packing's box where the scene leaves it to the file.
void apply_packing_box(Scene& scene, const dem::Packing& packing);

// The bonds of the packing (packing.bond_tolerance). Either way, a packing the platens cannot
// load (no ball reaches a platen, no bonded piece reaches both) is refused, naming packing.file
// (FileError) or packing.kind (InputError). packing.rattlers = refuse: refuses packings with
// spheres without bonds or in several pieces. remove: drops the rattlers from `packing`
// (dem/rattlers.h) and records them in `rattlers`; refuses several pieces reaching both
// platens.
dem::BondList bonded_packing(const Scene& scene, dem::Packing& packing,
                             nlohmann::json* rattlers = nullptr);

// The specimen the DEM solves (areas, stiffnesses, masses, platens, the law's components) from
// the scene's dem section; records what it built in `dem_summary`.
dem::UcsModel dem_model(const RunContext& ctx, const dem::Packing& packing, dem::BondList bonds,
                        nlohmann::json& dem_summary);

// Stages; each returns its part of summary.json and writes its files into ctx.out_dir.
nlohmann::json run_packing_stage(const RunContext& ctx, const dem::Packing& packing);
nlohmann::json run_areas_stage(const RunContext& ctx, const dem::Packing& packing);
nlohmann::json run_dem_stage(const RunContext& ctx, const dem::Packing& packing,
                             dem::BondList bonds);
nlohmann::json run_fem_stage(const RunContext& ctx, const dem::Packing& packing);
// DEM against FEM in a run directory that holds dem.h5, fem.h5 and the summary so far: writes
// compare.h5 + compare.xdmf there and returns the `compare` section (docs/compare.md).
nlohmann::json run_compare_stage(const std::string& run_dir, const Scene& scene,
                                 const nlohmann::json& summary);

// Provenance recorded in every output: scene, commit, compiler, threads, seed.
nlohmann::json provenance(const RunContext& ctx);

// Writes summary.json atomically (rank 0 only).
void write_summary(const RunContext& ctx, const nlohmann::json& summary);

}  // namespace demfem
