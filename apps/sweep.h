// A sweep: one base scene and the values to vary (docs/sweep.md). `demfem sweep SWEEP.json`
// expands it into cases, validates every case before running any, runs them in order and
// writes sweep.json + sweep.csv: one row per case with every scalar of its summary.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace demfem {

struct SweepCase {
  std::string id;            // "003"
  nlohmann::json overrides;  // {"dem.time_step_factor": 0.6, ...}
  nlohmann::json scene;      // the base scene with the overrides applied
};

struct Sweep {
  std::string name, description, source_path;
  std::vector<std::string> varied;  // the dotted keys, in the file's order
  nlohmann::json report;            // passed to the report unchanged ("map", "pareto", ...)
  std::vector<SweepCase> cases;
};

// Reads and expands SWEEP.json; every case scene is parsed and checked (InputError names the
// case and the key). Relative file paths in the scenes are made absolute.
Sweep read_sweep(const std::string& path);

// One row of sweep.json/csv: the case's overrides and every scalar of its summary's dem, fem and
// compare sections ("dem.E_error", ...).
nlohmann::json sweep_row(const SweepCase& c, const nlohmann::json& summary, double seconds);

// sweep.json (the sweep, its cases and rows) and sweep.csv (the rows), atomically.
void write_sweep_tables(const std::string& directory, const Sweep& sweep,
                        const std::vector<nlohmann::json>& rows);

}  // namespace demfem
