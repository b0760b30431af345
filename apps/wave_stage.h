// The struck bar (load.kind = pulse, Appendix B): the setup every model of it shares, the DEM
// and FEM stages and their comparison (docs/waves.md). Each stage writes what the next reads:
// dem_wave.h5 and fem_wave.h5 (station histories and energies), read back by the comparison.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/pipeline.h"
#include "common/struck_bar.h"

namespace demfem {

struct WaveSetup {
  WaveDirection direction = WaveDirection::axial;
  WaveConstraint constraint = WaveConstraint::one_dimensional;
  double speed = 0;  // the continuum's, m/s
  WavePulse pulse;
  double end_time = 0, record_interval = 0;  // s
  std::vector<double> stations;              // heights, m
  double bar_length = 0;                     // Lz, m
};

// The scene's load section with its defaults resolved against the box and the material; throws
// InputError naming the load.* key (a station outside the bar, a record interval longer than the
// run, ...).
WaveSetup wave_setup(const Scene& scene);

// Whether the scene asks for the struck bar.
inline bool is_wave_scene(const Scene& scene) {
  return scene.load.kind == "pulse";
}

// Station histories as both stages write them (dem_wave.h5, fem_wave.h5).
struct WaveHistories {
  std::vector<double> time, stations;
  std::vector<std::vector<double>> displacement, velocity;  // [station][sample]
  std::vector<double> kinetic_energy, elastic_energy, boundary_work;
};
void write_wave_histories(const std::string& path, const WaveHistories& h, const WaveSetup& setup,
                          const std::string& model);
WaveHistories read_wave_histories(const std::string& path);

// Arrival times at the stations (compare/wave_signals.h's rules), the fitted speeds and their
// errors against the continuum's, as a summary section's part.
nlohmann::json wave_speeds(const WaveHistories& h, const WaveSetup& setup);

nlohmann::json run_wave_dem_stage(const RunContext& ctx, const dem::Packing& packing,
                                  dem::BondList bonds);
nlohmann::json run_wave_fem_stage(const RunContext& ctx);
// DEM against FEM (and both against d'Alembert where the bar is one-dimensional), read from the
// run directory's dem_wave.h5 and fem_wave.h5.
nlohmann::json run_wave_compare_stage(const std::string& run_dir, const Scene& scene);

}  // namespace demfem
