// The cases of a sweep over the ranks of MPI_COMM_WORLD (`mpirun -np N demfem sweep ...`; one
// rank without mpirun). Rank 0 hands out one case at a time to whichever rank asks, and a rank
// asks when it is idle, so long and short cases balance; rank 0 runs cases too, between
// messages. Every rank runs its cases as child processes (apps/case_process.h), so a case that
// dies loses only itself, and a case's FEM never calls a collective of the sweep's ranks.
#pragma once

#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/case_process.h"

namespace demfem {

struct SweepJob {
  std::size_t index = 0;
  std::string scene_file, case_dir;
};

struct CaseReport {
  std::size_t index = 0;
  int rank = 0;
  CaseOutcome outcome;
  nlohmann::json summary;  // the case's summary.json when it finished
};

// Rank 0: runs every job somewhere and gives each report to `on_report` as the case ends.
// Returns false when the sweep was interrupted (SIGINT/SIGTERM here, or a case that stopped on
// one), after every rank has stopped its case; `running` then names the cases that were cut.
bool distribute_cases(const std::vector<SweepJob>& jobs,
                      const std::function<void(const CaseReport&)>& on_report,
                      std::vector<std::size_t>& running);

// Ranks > 0: run what rank 0 hands out until it says stop.
void serve_cases();

}  // namespace demfem
