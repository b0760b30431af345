// The explicit UCS run on several MPI ranks (docs/distributed.md). Each rank steps its part of
// the specimen (dem/partition.h) with the unchanged kernel; the ghosts' state comes from their
// owners through an Epetra importer after every step, the checks are reduced over the ranks.
// The trajectory is the serial one, bit for bit: every owned sphere gathers the same bonds in the
// same order from the same values. Only the unbalanced-force ratio is summed in another order
// (rank by rank), a difference of round-off that decides the stopping step only if the ratio
// lands within round-off of the tolerance.
#pragma once

#include <mpi.h>

#include <vector>

#include "dem/explicit_solver.h"

namespace demfem::dem {

struct DistributedStats {
  int ranks = 1;
  std::vector<long> owned_spheres, ghost_spheres, bonds;  // per rank (bonds: local, duplicates too)
  double exchange_seconds = 0;                            // rank 0's time in the ghost exchange
  double bytes_per_step = 0;  // ghost values imported per step, all ranks together
};

// Every rank of `comm` calls this with the same whole model; every rank gets the whole final
// state. `progress` and a checkpoint's `save` are called on the ranks that pass them (saving
// gathers the state, a collective step: every rank must pass `save` or none); the stop flag is
// agreed over the ranks at every step.
ExplicitResult run_ucs_explicit_distributed(const UcsModel& whole, const ExplicitOptions& options,
                                            MPI_Comm comm, const ProgressCallback& progress,
                                            const CheckpointHooks& checkpoints,
                                            DistributedStats* stats = nullptr);

}  // namespace demfem::dem
