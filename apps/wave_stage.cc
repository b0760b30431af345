#include "apps/wave_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "common/json_reader.h"
#include "compare/wave_signals.h"
#include "dem/wave_solver.h"
#ifdef DEMFEM_HAVE_FEM
#include "fem/wave_fem.h"
#endif

namespace demfem {

using json = nlohmann::json;

namespace {

double mean_diameter(const dem::Packing& p) {
  double sum = 0;
  for (double r : p.radius) sum += 2 * r;
  return p.radius.empty() ? 0.0 : sum / double(p.radius.size());
}

// Before any reflection from the far end can reach station z, even at 1.4 times the continuum's
// speed (the sphere mass makes a cartesian lattice √(6/π) ≈ 1.38 times too fast): the window of
// the arrival picks.
double first_arrival_window(const WaveSetup& w, double z) {
  return std::min(w.end_time, (2.0 * w.bar_length - z) / (1.4 * w.speed));
}

std::vector<double> total_energy(const WaveHistories& h) {
  std::vector<double> e(h.time.size());
  for (std::size_t n = 0; n < e.size(); ++n) e[n] = h.kinetic_energy[n] + h.elastic_energy[n];
  return e;
}

// After the pulse the driver is still: kinetic + elastic must stay what the driver put in.
// drift: the largest change of the total after the pulse, over the total at its end; balance:
// the largest |total − work| after the pulse, over the work (during the pulse the two differ by
// the half-step offset of leapfrog's kinetic energy).
json energy_summary(const WaveHistories& h, const WavePulse& pulse) {
  if (h.time.empty()) return json::object();
  const std::vector<double> e = total_energy(h);
  std::size_t end = 0;
  while (end < h.time.size() && h.time[end] < pulse.duration) ++end;
  const double work = h.boundary_work.back();
  double drift = 0, balance = 0;
  if (end < e.size())
    for (std::size_t n = end; n < e.size(); ++n) drift = std::max(drift, std::abs(e[n] - e[end]));
  for (std::size_t n = end; n < e.size(); ++n)
    balance = std::max(balance, std::abs(e[n] - h.boundary_work[n]));
  json j;
  j["work"] = work;
  j["final_total"] = e.back();
  j["drift_after_pulse"] = end < e.size() && e[end] > 0 ? finite_or_null(drift / e[end]) : json();
  j["balance_error"] = work > 0 && end < e.size() ? finite_or_null(balance / work) : json();
  return j;
}

#ifdef DEMFEM_HAVE_FEM
struct WaveFemOptions {
  double cell_size = 0, time_step_factor = 0.5;
  int degree = 1;
};

// The scene's fem section for the struck bar (docs/waves.md): the UCS keys do not apply.
WaveFemOptions wave_fem_options(const Scene& s) {
  JsonReader r(s.fem, "fem");
  WaveFemOptions o;
  r.boolean("enabled", true);
  o.cell_size = r.number("cell_size", 0.0);
  JsonReader::require(
      o.cell_size >= 0, r.key_path("cell_size"),
      "must be >= 0 m (0: a twentieth of the pulse's length), got " + format_value(o.cell_size));
  o.time_step_factor = r.number("time_step_factor", 0.5);
  JsonReader::require(o.time_step_factor > 0 && o.time_step_factor <= 1,
                      r.key_path("time_step_factor"),
                      "must be in (0, 1], got " + format_value(o.time_step_factor));
  o.degree = int(r.integer("degree", 1));
  JsonReader::require(o.degree == 1 || o.degree == 2, r.key_path("degree"),
                      "must be 1 or 2, got " + std::to_string(o.degree));
  r.finish();
  return o;
}

// The deal.II bar of the scene: the same pulse, constraint and stations as the DEM's.
fem::WaveBarParameters fem_wave_parameters(const Scene& s, const WaveSetup& w) {
  const WaveFemOptions fo = wave_fem_options(s);
  fem::WaveBarParameters p;
  p.box = s.specimen.size;
  p.E = s.material.E;
  p.nu = s.material.nu;
  p.density = s.material.density;
  p.direction = w.direction;
  p.constraint = w.constraint;
  p.pulse = w.pulse;
  p.end_time = w.end_time;
  p.station_z = w.stations;
  // A fortieth of the pulse's length: about 2 % in the velocity histories (docs/fem.md), so that
  // the reference is not the larger error of a DEM-FEM comparison; a 1D bar is one cell across.
  p.cell_size = fo.cell_size > 0 ? fo.cell_size : w.speed * w.pulse.duration / 40;
  p.time_step_factor = fo.time_step_factor;
  p.record_interval = w.record_interval;
  p.degree = fo.degree;
  return p;
}
#endif

}  // namespace

WaveSetup wave_setup(const Scene& s) {
  WaveSetup w;
  const Scene::Load& l = s.load;
  w.direction = l.direction == "transverse" ? WaveDirection::transverse : WaveDirection::axial;
  w.constraint =
      l.constraint == "free_sides" ? WaveConstraint::free_sides : WaveConstraint::one_dimensional;
  w.speed = continuum_wave_speed(s.material.E, s.material.nu, s.material.density, w.direction,
                                 w.constraint);
  w.bar_length = s.specimen.size[2];
  const double L = w.bar_length;
  if (l.duration > 0)
    w.pulse.duration = l.duration;
  else if (l.length > 0)
    w.pulse.duration = l.length / w.speed;
  else if (s.packing.diameter > 0)
    w.pulse.duration = 10 * s.packing.diameter / w.speed;  // ten diameters long
  else
    throw InputError("load.length",
                     "the packing file gives no diameter: give the pulse's length (m) or duration "
                     "(s)");
  w.pulse.peak_velocity = l.strain * w.speed;  // the peak strain v / c
  w.end_time = l.end_time > 0 ? l.end_time : 1.2 * L / w.speed + w.pulse.duration;
  if (l.stations.empty())
    w.stations = {0.1 * L, 0.2 * L, 0.3 * L, 0.4 * L, 0.5 * L};
  else
    w.stations = l.stations;
  for (std::size_t k = 0; k < w.stations.size(); ++k)
    if (!(w.stations[k] >= 0 && w.stations[k] <= L))
      throw InputError("load.stations[" + std::to_string(k) + "]",
                       "must lie on the bar, in [0, " + format_value(L) + "] m, got " +
                           format_value(w.stations[k]));
  w.record_interval = l.record_interval > 0 ? l.record_interval : w.pulse.duration / 40;
  if (w.record_interval > 0.5 * w.end_time)
    throw InputError("load.record_interval", format_value(w.record_interval) +
                                                 " s leaves fewer than two samples in a run of " +
                                                 format_value(w.end_time) + " s");
  if (s.dem.platen_contact == "cells")
    throw InputError("dem.platen_contact", "\"cells\": a struck bar has no platens");
  if (s.fem_enabled) {
#ifdef DEMFEM_HAVE_FEM
    fem::validate(fem_wave_parameters(s, w));  // the mesh's size too, before any output
#else
    throw InputError("fem", "this build has no FEM (deal.II) stage");
#endif
  }
  return w;
}

void write_wave_histories(const std::string& path, const WaveHistories& h, const WaveSetup& w,
                          const std::string& model) {
  AtomicPath out(path);
  {
    h5::File f(out.temporary(), h5::File::Mode::create_truncate);
    const std::uint64_t ns = h.stations.size(), nt = h.time.size();
    f.write("/time", h.time, {nt});
    f.write("/stations/z", h.stations, {ns});
    std::vector<double> u, v;
    for (std::size_t k = 0; k < ns; ++k) {
      u.insert(u.end(), h.displacement[k].begin(), h.displacement[k].end());
      v.insert(v.end(), h.velocity[k].begin(), h.velocity[k].end());
    }
    f.write("/stations/displacement", u, {ns, nt});
    f.write("/stations/velocity", v, {ns, nt});
    f.write("/energy/kinetic", h.kinetic_energy, {nt});
    f.write("/energy/elastic", h.elastic_energy, {nt});
    f.write("/energy/boundary_work", h.boundary_work, {nt});
    f.write_attribute("/", "model", model);
    f.write_attribute("/", "direction",
                      w.direction == WaveDirection::axial ? "axial" : "transverse");
    f.write_attribute("/", "pulse_duration", std::vector<double>{w.pulse.duration});
    f.write_attribute("/", "pulse_peak_velocity", std::vector<double>{w.pulse.peak_velocity});
    f.write_attribute("/", "continuum_speed", std::vector<double>{w.speed});
  }
  out.commit();
}

WaveHistories read_wave_histories(const std::string& path) {
  h5::File f(path, h5::File::Mode::read);
  WaveHistories h;
  h.time = f.read_doubles("/time");
  h.stations = f.read_doubles("/stations/z");
  const std::size_t ns = h.stations.size(), nt = h.time.size();
  const std::vector<double> u = f.read_doubles("/stations/displacement"),
                            v = f.read_doubles("/stations/velocity");
  if (u.size() != ns * nt || v.size() != ns * nt)
    throw FileError(path + ": station histories of " + std::to_string(u.size()) + " values for " +
                    std::to_string(ns) + " stations x " + std::to_string(nt) + " samples");
  for (std::size_t k = 0; k < ns; ++k) {
    h.displacement.emplace_back(u.begin() + long(k * nt), u.begin() + long((k + 1) * nt));
    h.velocity.emplace_back(v.begin() + long(k * nt), v.begin() + long((k + 1) * nt));
  }
  h.kinetic_energy = f.read_doubles("/energy/kinetic");
  h.elastic_energy = f.read_doubles("/energy/elastic");
  h.boundary_work = f.read_doubles("/energy/boundary_work");
  return h;
}

json wave_speeds(const WaveHistories& h, const WaveSetup& w) {
  std::vector<double> half, peak, centroid;
  for (std::size_t k = 0; k < h.stations.size(); ++k) {
    const double window = first_arrival_window(w, h.stations[k]);
    half.push_back(compare::half_peak_arrival(h.time, h.velocity[k], window));
    peak.push_back(compare::peak_arrival(h.time, h.velocity[k], window));
    centroid.push_back(compare::centroid_arrival(h.time, h.velocity[k], window));
  }
  const double speed = compare::fitted_speed(h.stations, half),
               peak_speed = compare::fitted_speed(h.stations, peak),
               long_wave = compare::fitted_speed(h.stations, centroid);
  json j;
  json a = json::array(), b = json::array(), c = json::array();
  for (std::size_t k = 0; k < half.size(); ++k) {
    a.push_back(finite_or_null(half[k]));
    b.push_back(finite_or_null(centroid[k]));
    c.push_back(finite_or_null(peak[k]));
  }
  j["arrival_half_peak"] = a;
  j["arrival_centroid"] = b;
  j["arrival_peak"] = c;
  j["speed_peak"] = finite_or_null(peak_speed);
  j["speed_peak_error"] = finite_or_null(peak_speed / w.speed - 1);
  j["speed"] = finite_or_null(speed);
  j["speed_error"] = finite_or_null(speed / w.speed - 1);
  j["speed_long_wave"] = finite_or_null(long_wave);
  j["speed_long_wave_error"] = finite_or_null(long_wave / w.speed - 1);
  return j;
}

json run_wave_dem_stage(const RunContext& ctx, const dem::Packing& packing, dem::BondList bonds) {
  const auto start = std::chrono::steady_clock::now();
  const Scene& s = ctx.scene;
  const WaveSetup w = wave_setup(s);
  json j;
  const dem::UcsModel model = dem_model(ctx, packing, std::move(bonds), j);
  j["ranks"] = 1;  // the struck bar runs whole on every rank (docs/distributed.md)
  dem::WaveOptions o;
  o.direction = w.direction;
  o.constraint = w.constraint;
  o.pulse = w.pulse;
  o.end_time = w.end_time;
  o.station_z = w.stations;
  o.station_width = mean_diameter(packing);
  o.time_step_factor = s.dem.time_step_factor;
  o.stop = ctx.stop;
  o.record_interval = w.record_interval;
  const bool show = ctx.progress && ctx.mpi_rank == 0;
  auto progress = [show](long step, long total) {
    if (show) std::fprintf(stderr, "\rdem wave step %8ld of %ld   ", step, total);
  };
  dem::WaveResult r;
  try {
    r = dem::run_wave(model, o, progress);
  } catch (const std::invalid_argument& e) {
    throw InputError("load", e.what());
  }
  if (show) std::fprintf(stderr, "\n");
  if (r.interrupted) throw InterruptedError("interrupted at wave step " + std::to_string(r.steps));
  WaveHistories h{r.time,           w.stations,       r.displacement, r.velocity,
                  r.kinetic_energy, r.elastic_energy, r.boundary_work};
  if (ctx.mpi_rank == 0) write_wave_histories(ctx.out_dir + "/dem_wave.h5", h, w, "dem");
  j["mass"] = s.dem.mass;
  // The model's mass against the continuum's ρ V_box: 1 − porosity for the sphere mass, about 1
  // for Eq. 11's (Appendix B): the speed scales with its inverse square root.
  double total_mass = 0;
  for (double m : model.mass) total_mass += m;
  j["mass_ratio"] = total_mass / (s.material.density * model.packing.box.volume());
  j["driven_spheres"] = r.driven_spheres;
  j["station_spheres"] = r.station_spheres;
  j["time_step"] = r.time_step;
  j["critical_time_step"] = r.critical_time_step;
  j["time_step_factor"] = s.dem.time_step_factor;
  j["steps"] = r.steps;
  j["samples"] = r.time.size();
  j["stable"] = r.stable;
  if (!r.stable) {
    j["unstable_step"] = r.unstable_step;
    j["instability"] = r.instability;
  }
  j["solve_seconds"] = r.wall_seconds;
  j["bond_steps_per_second"] = r.bond_steps_per_second;
  j["pulse"] = {{"duration", w.pulse.duration},
                {"peak_velocity", w.pulse.peak_velocity},
                {"length", w.speed * w.pulse.duration},
                {"length_diameters", w.speed * w.pulse.duration / mean_diameter(packing)},
                {"direction", s.load.direction},
                {"constraint", s.load.constraint}};
  j["continuum_speed"] = w.speed;
  j["stations"] = w.stations;
  if (r.stable) j.update(wave_speeds(h, w));
  j["energy"] = energy_summary(h, w.pulse);
  j["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return j;
}

json run_wave_fem_stage(const RunContext& ctx) {
#ifdef DEMFEM_HAVE_FEM
  const Scene& s = ctx.scene;
  const WaveSetup w = wave_setup(s);
  fem::WaveBarParameters p = fem_wave_parameters(s, w);
  p.stop = ctx.stop;
  const fem::WaveBarResult r = fem::run_wave_bar(p, ctx.out_dir);
  WaveHistories h{r.time,           w.stations,       r.displacement, r.velocity,
                  r.kinetic_energy, r.elastic_energy, r.boundary_work};
  json j;
  j["cells"] = r.cells;
  j["dofs"] = r.dofs;
  j["steps"] = r.steps;
  j["time_step"] = r.time_step;
  j["stable_time_step"] = r.stable_time_step;
  j["degree"] = p.degree;
  j["cell_size"] = r.cell_size;
  j["mpi_ranks"] = r.n_ranks;
  j["wall_seconds"] = r.wall_seconds;
  j.update(wave_speeds(h, w));
  j["energy"] = energy_summary(h, w.pulse);
  return j;
#else
  (void)ctx;
  throw InputError("fem", "this build has no FEM (deal.II) stage");
#endif
}

json run_wave_compare_stage(const std::string& run_dir, const Scene& scene) {
  const WaveSetup w = wave_setup(scene);
  const WaveHistories dem = read_wave_histories(run_dir + "/dem_wave.h5");
  const bool with_fem = std::filesystem::exists(run_dir + "/fem_wave.h5");
  WaveHistories fem;
  if (with_fem) fem = read_wave_histories(run_dir + "/fem_wave.h5");
  const bool one_d = w.constraint == WaveConstraint::one_dimensional;
  json j, stations = json::array();
  double worst_u = 0, worst_v = 0, worst_exact_dem = 0, worst_exact_fem = 0;
  for (std::size_t k = 0; k < dem.stations.size(); ++k) {
    json row = {{"z", dem.stations[k]}};
    if (with_fem) {
      const double eu = compare::relative_l2_error(dem.time, dem.displacement[k], fem.time,
                                                   fem.displacement[k], w.end_time);
      const double ev = compare::relative_l2_error(dem.time, dem.velocity[k], fem.time,
                                                   fem.velocity[k], w.end_time);
      row["displacement_l2"] = finite_or_null(eu);
      row["velocity_l2"] = finite_or_null(ev);
      worst_u = std::max(worst_u, eu);
      worst_v = std::max(worst_v, ev);
    }
    if (one_d) {
      // d'Alembert at the DEM's (and the FEM's) sample times.
      auto exact_at = [&](const std::vector<double>& times) {
        std::vector<double> u(times.size());
        for (std::size_t n = 0; n < times.size(); ++n)
          u[n] =
              dalembert_bar_displacement(w.pulse, w.speed, w.bar_length, dem.stations[k], times[n]);
        return u;
      };
      const double ed = compare::relative_l2_error(dem.time, dem.displacement[k], dem.time,
                                                   exact_at(dem.time), w.end_time);
      row["dem_exact_displacement_l2"] = finite_or_null(ed);
      worst_exact_dem = std::max(worst_exact_dem, ed);
      if (with_fem) {
        const double ef = compare::relative_l2_error(fem.time, fem.displacement[k], fem.time,
                                                     exact_at(fem.time), w.end_time);
        row["fem_exact_displacement_l2"] = finite_or_null(ef);
        worst_exact_fem = std::max(worst_exact_fem, ef);
      }
    }
    stations.push_back(row);
  }
  j["stations"] = stations;
  if (with_fem) {
    j["displacement_l2_max"] = finite_or_null(worst_u);
    j["velocity_l2_max"] = finite_or_null(worst_v);
  }
  if (one_d) {
    j["dem_exact_displacement_l2_max"] = finite_or_null(worst_exact_dem);
    if (with_fem) j["fem_exact_displacement_l2_max"] = finite_or_null(worst_exact_fem);
  }
  return j;
}

}  // namespace demfem
