#include "apps/pipeline.h"
#include "apps/wave_stage.h"

#include <mpi.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <optional>
#include <unordered_map>

#include "common/atomic_file.h"
#include "common/content_hash.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "common/interrupt.h"
#include "compare/field_comparison.h"
#include "dem/area_models.h"
#include "dem/bonds.h"
#include "dem/explicit_solver.h"
#include "dem/io.h"
#include "dem/measure.h"
#include "dem/packing_import.h"
#include "dem/partition.h"
#include "dem/random_packing.h"
#include "dem/rattlers.h"
#include "dem/stability.h"
#include "dem/static_solver.h"
#include "dem/ucs_model.h"
#ifdef DEMFEM_HAVE_DISTRIBUTED_DEM
#include "dem/distributed_explicit.h"
#endif
#ifdef DEMFEM_HAVE_FEM
#include "fem/ucs_fem.h"
#endif
#ifdef DEMFEM_HAVE_CGAL
#include "compare/power_diagram.h"
#endif

// The commit the binary was built from (commit_id.cc, written at every build).
extern const char* const demfem_git_commit;

namespace demfem {
namespace {

using nlohmann::json;

#ifdef DEMFEM_HAVE_FEM
std::vector<std::array<double, 3>> centres_of(const dem::Packing& p) {
  std::vector<std::array<double, 3>> c(p.size());
  for (std::size_t s = 0; s < p.size(); ++s)
    c[s] = {p.position[s].x, p.position[s].y, p.position[s].z};
  return c;
}
#endif

// Spheres without bonds and specimens in several pieces cannot carry a load: refuse them.
void check_connectivity(const dem::Packing& packing, const dem::BondList& bonds) {
  const std::size_t n = packing.size();
  std::vector<int> coordination = dem::coordination(bonds, n);
  std::size_t isolated = 0, first = 0;
  for (std::size_t s = 0; s < n; ++s)
    if (coordination[s] == 0 && isolated++ == 0) first = s;
  if (isolated > 0)
    throw FileError("packing: " + std::to_string(isolated) + " sphere(s) have no bond (first: " +
                    std::to_string(first) + "); raise packing.bond_tolerance or fix the packing");
  std::vector<std::size_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t b = 0; b < bonds.size(); ++b) parent[find(bonds.i[b])] = find(bonds.j[b]);
  std::size_t pieces = 0;
  for (std::size_t s = 0; s < n; ++s) pieces += find(s) == s;
  if (pieces > 1)
    throw FileError("packing: the bonded specimen falls apart into " + std::to_string(pieces) +
                    " disconnected pieces; raise packing.bond_tolerance or fix the packing");
}

// packing.rattlers = remove: what was dropped (summary.json's packing.rattlers).
json rattler_summary(const dem::Rattlers& r) {
  return {{"removed", r.spheres.size()},
          {"unbonded", r.unbonded},
          {"detached", r.detached},
          {"volume_fraction", r.volume_fraction},
          {"spheres", r.spheres}};
}

dem::AreaOptions area_options(const Scene& s) {
  dem::AreaOptions o;
  o.model = dem::parse_area_model(s.dem.area_model);
  o.initial_radius =
      s.dem.alpha_initial_radius == "min" ? dem::InitialRadius::min : dem::InitialRadius::mean;
  o.outside_table = s.dem.alpha_outside_table == "extrapolate" ? dem::AlphaOutsideTable::extrapolate
                    : s.dem.alpha_outside_table == "constant"
                        ? dem::AlphaOutsideTable::constant_1_15
                        : dem::AlphaOutsideTable::clamp;
  o.boundary = s.dem.alpha_boundary == "literal"        ? dem::AlphaBoundary::literal
               : s.dem.alpha_boundary == "skin_formula" ? dem::AlphaBoundary::skin_formula
                                                        : dem::AlphaBoundary::mirror;
  o.combine = s.dem.alpha_combine == "min"         ? dem::AreaCombine::min
              : s.dem.alpha_combine == "harmonic"  ? dem::AreaCombine::harmonic
              : s.dem.alpha_combine == "inner_end" ? dem::AreaCombine::inner_end
                                                   : dem::AreaCombine::mean;
  o.face_tolerance = s.dem.face_tolerance;
  o.min_faces = int(s.dem.alpha_min_faces);
  return o;
}

dem::SkinRule skin_rule(const std::string& name) {
  return name == "centre"       ? dem::SkinRule::centre
         : name == "neighbours" ? dem::SkinRule::neighbours
                                : dem::SkinRule::ball;
}

class TerminalProgress {
 public:
  explicit TerminalProgress(bool enabled, const char* label) : enabled_(enabled), label_(label) {}
  ~TerminalProgress() {
    if (enabled_ && printed_) std::fprintf(stderr, "\n");
  }
  void operator()(long step, double ratio, long steps_left, double seconds_per_step) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (printed_ && now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    printed_ = true;
    if (steps_left >= 0)
      std::fprintf(stderr, "\r%s step %8ld  unbalanced %.2e  ~%.0f s left   ", label_, step, ratio,
                   steps_left * seconds_per_step);
    else
      std::fprintf(stderr, "\r%s step %8ld  unbalanced %.2e                ", label_, step, ratio);
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  const char* label_;
  bool printed_ = false;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace

namespace {

// The pairs whose power cells share a face: the neighbours the exact areas define.
dem::BondList power_face_bonds(const dem::Packing& packing) {
#ifdef DEMFEM_HAVE_CGAL
  const compare::PowerDiagram d =
      compare::compute_power_diagram(centres_of(packing), packing.radius,
                                     {packing.box.size.x, packing.box.size.y, packing.box.size.z});
  if (!d.invariants_ok) throw SolverError("power diagram for packing.bonds: " + d.diagnostics);
  dem::BondList bonds;
  for (const compare::PowerFace& f : d.faces) {
    const double L0 = norm(packing.position[f.j] - packing.position[f.i]);
    bonds.i.push_back(std::int32_t(f.i));
    bonds.j.push_back(std::int32_t(f.j));
    bonds.initial_length.push_back(L0);
    bonds.initial_overlap.push_back(packing.radius[f.i] + packing.radius[f.j] - L0);
  }
  return bonds;
#else
  (void)packing;
  throw InputError("packing.bonds", "\"power_faces\" needs a build with CGAL (compare/)");
#endif
}

}  // namespace

namespace {

// A packing the platens cannot load, refused before any work (the run would go to dem.max_steps
// and report E = 0): named by where it comes from, packing.file (exit 3) or the generator's
// packing.kind (exit 2).
[[noreturn]] void refuse_unloadable(const Scene& scene, const std::string& why) {
  if (scene.packing.kind == "file")
    throw FileError("packing.file: " + scene.packing.file + ": " + why);
  throw InputError("packing.kind", "the \"" + scene.packing.kind + "\" packing: " + why);
}

std::string metres(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", x);
  return text;
}

// Some sphere's ball reaches each platen plane, and some bonded piece reaches both (the
// rattlers' rule, dem/rattlers.h: within (1 + dem.face_tolerance) R of the plane).
void check_platens_reached(const Scene& scene, const dem::Packing& packing,
                           const dem::Rattlers& r) {
  const double tolerance = scene.dem.face_tolerance;
  for (const int side : {-1, +1}) {
    if ((side < 0 ? r.bottom_spheres : r.top_spheres) > 0) continue;
    double nearest = side < 0 ? INFINITY : -INFINITY;  // the ball's end nearest the plane
    for (std::size_t s = 0; s < packing.size(); ++s) {
      const double reach = (1 + tolerance) * packing.radius[s];
      nearest = side < 0 ? std::min(nearest, packing.position[s].z - reach)
                         : std::max(nearest, packing.position[s].z + reach);
    }
    refuse_unloadable(scene,
                      std::string("no sphere reaches the ") +
                          (side < 0 ? "bottom platen z = 0" : "top platen z = ") +
                          (side < 0 ? "" : metres(packing.box.size.z)) +
                          " m (the nearest ball, R x (1 + dem.face_tolerance), ends at z = " +
                          metres(nearest) + " m); the platens would load nothing");
  }
  if (r.spanning_pieces == 0)
    refuse_unloadable(scene, "no bonded piece reaches both platens (" + std::to_string(r.pieces) +
                                 " pieces: " + std::to_string(r.bottom_pieces) +
                                 " reach the bottom, " + std::to_string(r.top_pieces) +
                                 " the top); raise packing.bond_tolerance or fix the packing");
}

}  // namespace

dem::BondList bonded_packing(const Scene& scene, dem::Packing& packing, json* rattlers) {
  dem::BondList bonds = scene.packing.bonds == "power_faces"
                            ? power_face_bonds(packing)
                            : dem::find_bonds(packing, scene.packing.bond_tolerance);
  const dem::Rattlers r = dem::find_rattlers(packing, bonds, scene.dem.face_tolerance);
  if (scene.packing.rattlers == "refuse") {
    check_connectivity(packing, bonds);
    check_platens_reached(scene, packing, r);
    return bonds;
  }
  check_platens_reached(scene, packing, r);
  if (r.spanning_pieces > 1)
    throw FileError("packing: the bonded specimen falls apart into " +
                    std::to_string(r.spanning_pieces) +
                    " pieces that each reach both platens; raise packing.bond_tolerance or fix "
                    "the packing");
  dem::remove_spheres(r, packing, bonds);
  if (rattlers) *rattlers = rattler_summary(r);
  return bonds;
}

void validate_run_inputs(const Scene& scene) {
  if (is_wave_scene(scene)) wave_setup(scene);  // the struck bar's keys, its fem section too
#ifdef DEMFEM_HAVE_FEM
  if (scene.fem_enabled && !is_wave_scene(scene))
    fem::fem_parameters_from_json(scene.fem, scene.specimen.size, scene.material.E,
                                  scene.material.nu, scene.load.strain,
                                  scene.load.platens == "bonded");
#else
  if (scene.fem_enabled) throw InputError("fem", "this build has no FEM (deal.II) stage");
#endif
  if (scene.dem.static_spring_solver == "ml" && !dem::MlSpringSolver::available())
    throw InputError("dem.static_spring_solver",
                     "\"ml\" needs Trilinos ML, which this build was configured without");
#ifndef DEMFEM_HAVE_CGAL
  if (scene.dem.area_model == "exact" && scene.dem.area_file.empty())
    throw InputError("dem.area_model",
                     "\"exact\" needs dem.area_file or a build with CGAL (compare/)");
#endif
}

dem::Packing make_packing(const Scene& s, json* source) {
  const dem::Box box{{s.specimen.size[0], s.specimen.size[1], s.specimen.size[2]}};
  const auto& p = s.packing;
  dem::Packing packing;
  if (p.kind == "cartesian") {
    packing = dem::cartesian_packing(box, p.diameter, p.spacing);
  } else if (p.kind == "staggered") {
    packing = dem::staggered_packing(box, p.diameter, p.spacing);
  } else if (p.kind == "random") {
    dem::RandomPackingParameters r;
    r.box = box;
    r.mean_diameter = p.diameter;
    r.distribution = p.distribution == "lognormal"  ? dem::SizeDistribution::lognormal
                     : p.distribution == "discrete" ? dem::SizeDistribution::discrete
                                                    : dem::SizeDistribution::uniform;
    r.spread = p.spread;
    r.discrete = p.discrete;
    r.target_porosity = p.porosity;
    r.sphere_count = std::size_t(p.count);
    r.seed = p.seed;
    // Gap bonds: no sphere of the generated packing is left without one (docs/packings.md).
    r.settle_rattlers = p.bonds == "gap";
    r.bond_gap_tolerance = p.bond_tolerance;
    packing = dem::random_packing(r);
  } else {
    std::optional<Vec3> scene_box;
    if (!s.specimen.size_from_packing) scene_box = box.size;
    const dem::ImportedPacking imported = dem::import_packing(p.file, scene_box);
    packing = imported.packing;
    if (source)
      *source = {{"file", p.file},
                 {"format", dem::format_name(imported.format)},
                 {"box_source", imported.box_source},
                 {"shift", {imported.shift.x, imported.shift.y, imported.shift.z}},
                 {"box", {packing.box.size.x, packing.box.size.y, packing.box.size.z}}};
  }
  return packing;
}

void apply_packing_box(Scene& scene, const dem::Packing& packing) {
  if (!scene.specimen.size_from_packing) return;
  for (int k = 0; k < 3; ++k) scene.specimen.size[std::size_t(k)] = packing.box.size[k];
}

json provenance(const RunContext& ctx) {
  json p;
  p["scene_file"] = ctx.scene.source_path;
  p["scene"] = ctx.scene.json;
  p["commit"] = demfem_git_commit;
#if defined(__clang__)
  p["compiler"] = std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  p["compiler"] = std::string("gcc ") + __VERSION__;
#endif
#ifdef _OPENMP
  p["threads"] = omp_get_max_threads();  // the explicit DEM's OpenMP threads (OMP_NUM_THREADS)
#else
  p["threads"] = 1;
#endif
  p["mpi_ranks"] = ctx.mpi_size;
  p["seed"] = ctx.scene.packing.seed;
  return p;
}

void write_summary(const RunContext& ctx, const json& summary) {
  if (ctx.mpi_rank != 0) return;
  write_file_atomically(ctx.out_dir + "/summary.json", summary.dump(2) + "\n");
}

json run_packing_stage(const RunContext& ctx, const dem::Packing& packing) {
  if (ctx.mpi_rank == 0) dem::write_packing(ctx.out_dir + "/packing.h5", packing);
  json j;
  j["kind"] = packing.kind;
  j["spheres"] = packing.size();
  j["file"] = "packing.h5";
  return j;
}

json run_areas_stage(const RunContext& ctx, const dem::Packing& packing) {
#ifdef DEMFEM_HAVE_CGAL
  const auto start = std::chrono::steady_clock::now();
  const compare::PowerDiagram d =
      compare::compute_power_diagram(centres_of(packing), packing.radius,
                                     {packing.box.size.x, packing.box.size.y, packing.box.size.z});
  if (ctx.mpi_rank == 0) compare::write_power_diagram(ctx.out_dir + "/areas.h5", d);
  // Every rank reads areas.h5 next (the DEM stage): not before rank 0 has written it.
  if (ctx.mpi_size > 1) MPI_Barrier(MPI_COMM_WORLD);
  json j;
  j["faces"] = d.faces.size();
  j["hidden"] = d.hidden_count;
  j["volume_error"] = d.volume_error;
  j["wall_area_error"] = d.wall_area_error;
  j["invariants_ok"] = d.invariants_ok;
  if (!d.diagnostics.empty()) j["diagnostics"] = d.diagnostics;
  j["build_seconds"] = d.build_seconds;
  j["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return j;
#else
  (void)ctx;
  (void)packing;
  throw InputError("dem.area_model", "this build has no CGAL areas stage");
#endif
}

namespace {

std::vector<double> flatten(const std::vector<SymTensor>& v) {
  std::vector<double> out;
  out.reserve(6 * v.size());
  for (const SymTensor& t : v) out.insert(out.end(), {t.xx, t.yy, t.zz, t.yz, t.xz, t.xy});
  return out;
}
std::vector<SymTensor> tensors(const std::vector<double>& d) {
  std::vector<SymTensor> out(d.size() / 6);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = {d[6 * i], d[6 * i + 1], d[6 * i + 2], d[6 * i + 3], d[6 * i + 4], d[6 * i + 5]};
  return out;
}

// What a checkpoint belongs to: the scene file, the packing, the bonds, the areas and what the
// model made of them (stiffnesses, masses, wall bonds).
std::string model_hash(const RunContext& ctx, const dem::UcsModel& m) {
  ContentHash h;
  h.add(ctx.scene_fingerprint);
  h.add(m.packing.position);
  h.add(m.packing.radius);
  h.add(m.bonds.i);
  h.add(m.bonds.j);
  h.add(m.bonds.initial_length);
  h.add(m.area);
  h.add(m.kn);
  h.add(m.kt);
  h.add(m.mass);
  h.add(std::uint64_t(m.wall_bonds.size()));
  for (const dem::WallBond& w : m.wall_bonds) {
    h.add(std::uint64_t(w.sphere));
    h.add(double(w.side));
    h.add(w.area);
    h.add(w.gap);
  }
  return h.hex();
}

// The checkpoint's own arrays, in the order they are written.
std::string state_hash(const dem::DemState& s, long step) {
  ContentHash h;
  for (const auto* v : {&s.u, &s.v, &s.omega, &s.shear_displacement, &s.previous_spring}) h.add(*v);
  h.add(s.stress);
  h.add(std::uint64_t(step));
  h.add(s.platen_travel);
  return h.hex();
}

// Written to a temporary name and renamed: a kill during the write leaves the previous
// checkpoint.
void save_checkpoint(const RunContext& ctx, const std::string& model, const dem::DemState& s,
                     long step) {
  const ForcedExitHoldOff whole_checkpoint;
  const std::string tmp = ctx.checkpoint_path + ".tmp";
  {
    h5::File f(tmp, h5::File::Mode::create_truncate);
    auto vec = [&](const char* name, const std::vector<Vec3>& v) {
      f.write(std::string("/") + name, flatten(v), {v.size(), 3});
    };
    vec("u", s.u);
    vec("v", s.v);
    if (!s.omega.empty()) vec("omega", s.omega);
    f.write("/stress", flatten(s.stress), {s.stress.size(), 6});
    vec("shear_displacement", s.shear_displacement);
    vec("previous_spring", s.previous_spring);
    f.write_attribute("/", "step", std::vector<double>{double(step)});
    f.write_attribute("/", "platen_travel", std::vector<double>{s.platen_travel});
    f.write_attribute("/", "scene_fingerprint", ctx.scene_fingerprint);
    f.write_attribute("/", "model_hash", model);
    f.write_attribute("/", "state_hash", state_hash(s, step));
  }
  std::filesystem::rename(tmp, ctx.checkpoint_path);
}

dem::DemState load_checkpoint(const RunContext& ctx, const dem::UcsModel& model, long& step) {
  const std::string& path = ctx.checkpoint_path;
  if (!std::filesystem::exists(path))
    throw FileError(path + ": no checkpoint to resume from (run without --resume)");
  h5::File f(path, h5::File::Mode::read);
  if (f.read_attribute_string("/", "scene_fingerprint") != ctx.scene_fingerprint)
    throw FileError(path + ": the checkpoint belongs to another scene file");
  if (!f.has_attribute("/", "model_hash") || !f.has_attribute("/", "state_hash"))
    throw FileError(path + ": the checkpoint has no content hashes (written by an older demfem)");
  if (f.read_attribute_string("/", "model_hash") != model_hash(ctx, model))
    throw FileError(path +
                    ": the checkpoint belongs to another model (the packing, bonds or areas "
                    "changed since it was written)");
  dem::DemState s = dem::initial_state(model);
  auto vec = [&](const char* name, std::vector<Vec3>& v) {
    std::vector<Vec3> r = unflatten_vectors(f.read_doubles(std::string("/") + name));
    if (r.size() != v.size())
      throw FileError(path + ": /" + name + " has " + std::to_string(r.size()) +
                      " entries, the model " + std::to_string(v.size()));
    v = std::move(r);
  };
  vec("u", s.u);
  vec("v", s.v);
  if (!s.omega.empty()) vec("omega", s.omega);
  vec("shear_displacement", s.shear_displacement);
  vec("previous_spring", s.previous_spring);
  std::vector<SymTensor> stress = tensors(f.read_doubles("/stress"));
  if (stress.size() != s.stress.size()) throw FileError(path + ": /stress has the wrong size");
  s.stress = std::move(stress);
  const double stored_step = f.read_attribute_doubles("/", "step").at(0);
  if (!(stored_step >= 0 && stored_step <= double(ctx.scene.dem.max_steps)) ||
      stored_step != std::floor(stored_step))
    throw FileError(path + ": step " + std::to_string(stored_step) +
                    " is not a step of this run (0.." + std::to_string(ctx.scene.dem.max_steps) +
                    ")");
  step = long(stored_step);
  if (f.has_attribute("/", "platen_travel"))
    s.platen_travel = f.read_attribute_doubles("/", "platen_travel").at(0);
  else if (!model.wall_bonds.empty())
    throw FileError(path + ": the checkpoint has no platen_travel (written before wall bonds)");
  if (f.read_attribute_string("/", "state_hash") != state_hash(s, step))
    throw FileError(path +
                    ": the checkpoint's arrays or step do not match its content hash "
                    "(altered or damaged)");
  const auto finite = [](const std::vector<Vec3>& v) {
    return std::all_of(v.begin(), v.end(), [](const Vec3& x) {
      return std::isfinite(x.x) && std::isfinite(x.y) && std::isfinite(x.z);
    });
  };
  if (!finite(s.u) || !finite(s.v) || !finite(s.omega) || !std::isfinite(s.platen_travel))
    throw FileError(path + ": the checkpoint holds non-finite values");
  return s;
}

}  // namespace

namespace {

// The per-bond areas (α or another model, or the exact faces read from the areas file) and,
// for platen contact through the cells, each sphere's wall areas. Records what it found in `j`.
std::vector<double> dem_areas(const RunContext& ctx, const dem::Packing& packing,
                              const dem::BondList& bonds, const std::vector<char>& skin,
                              dem::WallAreas& wall_areas, json& j) {
  const Scene& s = ctx.scene;
  const dem::AreaOptions ao = area_options(s);
  if (ao.model != dem::AreaModel::exact) return dem::bond_areas(packing, bonds, ao, skin);
#ifdef DEMFEM_HAVE_CGAL
  const bool cells = s.dem.platen_contact == "cells";
  const std::string file = s.dem.area_file.empty() ? ctx.out_dir + "/areas.h5" : s.dem.area_file;
  const compare::PowerDiagram d = compare::read_power_diagram(file);
  if (d.cell_volume.size() != packing.size())
    throw FileError(file + ": has " + std::to_string(d.cell_volume.size()) +
                    " spheres, the packing " + std::to_string(packing.size()));
  std::unordered_map<std::uint64_t, double> face;
  face.reserve(d.faces.size() * 2);
  for (const auto& f : d.faces) face[std::uint64_t(f.i) << 32 | std::uint64_t(f.j)] = f.area;
  std::vector<double> areas(bonds.size(), 0.0);
  long without_face = 0;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    auto it = face.find(std::uint64_t(bonds.i[b]) << 32 | std::uint64_t(bonds.j[b]));
    if (it == face.end()) {
      ++without_face;
    } else {
      areas[b] = it->second;
    }
  }
  if (cells && d.wall_area_by_plane.size() != packing.size())
    throw FileError(file +
                    ": has no /spheres/wall_area_by_plane (written before it), which "
                    "dem.platen_contact = \"cells\" needs: rerun demfem areas");
  if (cells) wall_areas = d.wall_area_by_plane;
  j["bonds_without_face"] = without_face;
  j["faces_without_bond"] = long(d.faces.size()) - (long(bonds.size()) - without_face);
  return areas;
#else
  (void)ctx, (void)packing, (void)bonds, (void)skin, (void)wall_areas, (void)j;
  throw InputError("dem.area_model", "\"exact\" needs a build with CGAL (compare/)");
#endif
}

dem::ModelOptions model_options(const Scene& scene) {
  const Scene::Dem& d = scene.dem;
  dem::ModelOptions mo;
  mo.law.poisson_term = d.poisson_term;
  mo.law.shear_term = d.shear_term;
  mo.law.rotations = d.rotations;
  mo.mass = d.mass == "representative" ? dem::MassModel::representative : dem::MassModel::sphere;
  mo.mass_scaling = d.mass_scaling;
  mo.platens = scene.load.platens == "bonded" ? dem::Platens::bonded : dem::Platens::frictionless;
  mo.face_tolerance = d.face_tolerance;
  mo.stress_relaxation = d.stress_relaxation;
  mo.stress_estimate = d.stress_estimate == "fabric" ? dem::ModelOptions::StressEstimate::fabric
                                                     : dem::ModelOptions::StressEstimate::volume;
  mo.skin_extra_terms = d.skin_extra_terms;
  mo.shear_source = d.shear_source == "strain" ? dem::ModelOptions::ShearSource::strain
                                               : dem::ModelOptions::ShearSource::stress;
  mo.shear_clip = d.shear_clip == "norm"        ? dem::ShearClip::norm
                  : d.shear_clip == "component" ? dem::ShearClip::component
                                                : dem::ShearClip::none;
  mo.symmetrisation = d.symmetrisation == "max_magnitude" ? dem::Symmetrisation::max_magnitude
                                                          : dem::Symmetrisation::mean;
  mo.skin_stress =
      d.skin_stress == "inner_neighbour" ? dem::SkinStress::inner_neighbour : dem::SkinStress::own;
  mo.skin_rule = skin_rule(d.skin_rule);
  mo.volume_floor = d.volume_floor == "sphere" ? dem::VolumeFloor::sphere : dem::VolumeFloor::none;
  mo.rotational_spring_factor = d.rotational_spring_factor;
  mo.bond_damping_ratio = d.bond_damping_ratio;
  mo.platen_contact =
      d.platen_contact == "cells" ? dem::PlatenContact::cells : dem::PlatenContact::centres;
  // The static UCS solve never runs the explicit kernel (the struck bar always does).
  mo.kernel_data = !(d.solver == "static" && scene.load.kind == "ucs");
  return mo;
}

}  // namespace

// The specimen the DEM solves: areas, stiffnesses, masses, platens and the law's components.
dem::UcsModel dem_model(const RunContext& ctx, const dem::Packing& packing, dem::BondList bonds,
                        json& j) {
  const Scene& s = ctx.scene;
  const dem::ModelOptions mo = model_options(s);
  const std::vector<char> skin =
      dem::skin_spheres(packing, bonds, mo.skin_rule, s.dem.face_tolerance);
  dem::WallAreas wall_areas;
  std::vector<double> areas = dem_areas(ctx, packing, bonds, skin, wall_areas, j);
  const dem::Material material{s.material.E, s.material.nu, s.material.density};
  dem::UcsModel model =
      dem::make_ucs_model(packing, std::move(bonds), std::move(areas), material, mo, wall_areas);
  j["spheres"] = packing.size();
  j["bonds"] = model.bonds.size();
  j["coordination"] = 2.0 * double(model.bonds.size()) / double(packing.size());
  j["law"] = s.dem.law;
  j["poisson_term"] = s.dem.poisson_term;
  j["shear_term"] = s.dem.shear_term;
  j["area_model"] = s.dem.area_model;
  j["solver"] = s.dem.solver;
  j["mass_scaling"] = s.dem.mass_scaling;
  j["stress_relaxation"] = s.dem.stress_relaxation;
  j["stress_estimate"] = s.dem.stress_estimate;
  j["skin_extra_terms"] = s.dem.skin_extra_terms;
  j["shear_source"] = s.dem.shear_source;
  j["shear_clip"] = s.dem.shear_clip;
  j["platen_contact"] = s.dem.platen_contact;
  j["wall_bonds"] = model.wall_bonds.size();
  j["reading"] = s.dem.reading;
  j["choices"] = law_choices(s.dem);
  j["components"] = {{"normal", model.kernel.normal},
                     {"tangential", model.kernel.tangential},
                     {"extra_terms_at_skin", model.kernel.skin_terms},
                     {"symmetrisation", model.kernel.symmetrisation},
                     {"rotation", model.kernel.rotation},
                     {"dashpot", model.kernel.dashpot}};
  long skin_count = 0;
  for (char k : model.skin) skin_count += k != 0;
  j["skin_spheres"] = skin_count;
  j["stress_donors"] = model.donor_spheres.size();
  return model;
}

namespace {

// The static fixed point (dem.solver = static). Returns why nothing can be measured, or "".
std::string solve_static(const RunContext& ctx, const dem::UcsModel& model, dem::DemState& state,
                         json& j) {
  const Scene& s = ctx.scene;
  dem::StaticOptions so;
  so.strain = s.load.strain;
  so.tolerance = s.dem.static_tolerance;
  so.max_iterations = int(s.dem.static_max_iterations);
  so.restart = int(s.dem.static_restart);
  so.spring_solver = s.dem.static_spring_solver == "direct"      ? dem::SpringSolverKind::direct
                     : s.dem.static_spring_solver == "multigrid" ? dem::SpringSolverKind::multigrid
                     : s.dem.static_spring_solver == "ml"        ? dem::SpringSolverKind::ml
                                                                 : dem::SpringSolverKind::automatic;
  so.gain = s.dem.static_gain == "always"  ? dem::GainEstimate::always
            : s.dem.static_gain == "never" ? dem::GainEstimate::never
                                           : dem::GainEstimate::automatic;
  so.krylov = s.dem.static_krylov == "fixed_point" ? dem::StaticKrylov::fixed_point
              : s.dem.static_krylov == "flexible"  ? dem::StaticKrylov::flexible
                                                   : dem::StaticKrylov::automatic;
  so.preconditioner_tolerance = s.dem.static_preconditioner_tolerance;
  so.spectrum = int(s.dem.spectrum);
  // On several ranks ML's spring solves spread over them, each rank owning the rows of its
  // Morton part; the fixed-point iteration around them runs whole on every rank
  // (docs/distributed.md).
  if (ctx.mpi_size > 1 && dem::MlSpringSolver::available()) {
    so.ml.across_ranks = true;
    so.ml.sphere_rank = dem::partition_spheres(model, ctx.mpi_size);
  }
  dem::StaticResult r;
  try {
    r = dem::run_ucs_static(model, so);
  } catch (const std::exception& e) {  // a singular network, a failed multigrid solve
    throw SolverError(std::string("dem.solver = \"static\": ") + e.what());
  }
  j["converged"] = r.converged;
  j["stable"] = r.converged;
  j["static_iterations"] = r.iterations;
  j["static_residual"] = finite_or_null(r.residual);
  j["static_equations"] = r.equations;
  j["static_matrix_nonzeros"] = r.matrix_nonzeros;
  j["static_factor_nonzeros"] = r.factor_nonzeros;
  j["static_factor_flops"] = r.factor_flops;
  j["static_spring_solver"] = r.spring_solver;
  j["ranks"] = r.ranks;
  j["static_multigrid_levels"] = r.multigrid_levels;
  j["static_multigrid_complexity"] = r.multigrid_complexity;
  j["static_spring_solves"] = r.spring_solves;
  j["static_cg_iterations"] = r.cg_iterations;
  j["static_gmres_seconds"] = r.solve_seconds;
  j["static_gain_seconds"] = r.gain_seconds;
  j["feedback_gain"] = r.feedback_gain >= 0 ? finite_or_null(r.feedback_gain) : json(nullptr);
  j["feedback_gain_converged"] = r.feedback_gain_converged;
  j["unbalanced_ratio"] = finite_or_null(r.unbalanced_ratio);
  j["factor_seconds"] = r.factor_seconds;
  j["solve_seconds"] = r.wall_seconds;
  if (!r.spectrum.empty()) {
    // The fixed point exists (and is unique) unless 1 is an eigenvalue of the lagged update;
    // the lagged iteration reaches it only if the spectral radius is below 1.
    json list = json::array();
    double margin = INFINITY;
    for (std::size_t k = 0; k < r.spectrum.size(); ++k) {
      const std::complex<double> l = r.spectrum[k];
      list.push_back({{"re", l.real()},
                      {"im", l.imag()},
                      {"abs", std::abs(l)},
                      {"residual", finite_or_null(r.spectrum_residual[k])}});
      margin = std::min(margin, std::abs(1.0 - l));
    }
    j["spectrum"] = list;
    j["spectral_radius"] = std::abs(r.spectrum.front());
    j["fixed_point_margin"] = finite_or_null(margin);
    j["spectrum_converged"] = r.spectrum_converged;
    j["spectrum_seconds"] = r.spectrum_seconds;
  }
  state = std::move(r.state);
  if (r.converged) return "";
  j["instability"] = r.failure;
  return "the static solver did not converge: " + r.failure;
}

// dem.spectrum with the explicit solver: the multipliers of the linearised one-step operator
// about the last state within twice the imposed displacement (dem/stability.h), and the growth
// they predict beside the growth the run showed.
void add_step_spectrum(const RunContext& ctx, const dem::UcsModel& model,
                       const dem::ExplicitOptions& eo, const dem::ExplicitResult& r, json& j) {
  // Keeping the larger of T_ab, T_ba switches at a symmetric tensor, and the lagged stresses sit
  // next to one: the finite-difference "linearisation" is then no linear operator and Arnoldi's
  // multipliers mean nothing (seen: |mu| = 0.09 on a run that exploded in 40 steps).
  if (ctx.scene.dem.symmetrisation == "max_magnitude") {
    j["step_spectrum"] = nullptr;
    j["predicted_growth_per_step"] = nullptr;
    j["step_spectrum_reason"] =
        "not computed: the max-magnitude symmetrisation is not differentiable at a symmetric "
        "stress, so the one-step map has no linearisation there";
    return;
  }
  const dem::DemState& reference = r.reference_step >= 0 ? r.reference_state : r.state;
  dem::StepSpectrumOptions so;
  so.wanted = int(ctx.scene.dem.spectrum);
  so.krylov = std::max(16, 4 * so.wanted);
  so.max_restarts = 2;  // the leading multipliers to ~1e-4 within a few thousand steps
  so.steps_per_application = int(ctx.scene.dem.spectrum_steps);
  const auto start = std::chrono::steady_clock::now();
  const dem::StepSpectrum sp = dem::explicit_step_spectrum(model, eo, reference, so);
  json list = json::array();
  for (std::size_t k = 0; k < sp.multipliers.size(); ++k) {
    const std::complex<double> m = sp.multipliers[k];
    list.push_back({{"re", m.real()},
                    {"im", m.imag()},
                    {"abs", std::abs(m)},
                    {"growth_per_step", std::log(std::abs(m))},
                    {"residual", finite_or_null(sp.residuals[k])}});
  }
  j["step_spectrum"] = list;
  j["step_spectrum_converged"] = sp.converged;
  j["step_spectrum_reference_step"] = r.reference_step;
  j["predicted_growth_per_step"] = finite_or_null(sp.growth_per_step());
  j["step_spectrum_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The ranks the explicit DEM runs on: all of them for a UCS run built with the distributed
// solver, otherwise 1 (each rank runs the DEM whole, rank 0 writes). The static solver says
// itself whether its spring solves spread over the ranks.
int dem_ranks(const RunContext& ctx) {
#ifdef DEMFEM_HAVE_DISTRIBUTED_DEM
  if (ctx.mpi_size > 1 && ctx.scene.dem.solver != "static" && ctx.scene.dem.spectrum == 0)
    return ctx.mpi_size;
#endif
  (void)ctx;
  return 1;
}

// Damped explicit dynamics with checkpoints (dem.solver = explicit). Returns why nothing can be
// measured, or "".
std::string solve_explicit(const RunContext& ctx, const dem::UcsModel& model, dem::DemState& state,
                           json& j) {
  const Scene& s = ctx.scene;
  dem::ExplicitOptions eo;
  eo.strain = s.load.strain;
  eo.time_step_factor = s.dem.time_step_factor;
  eo.time_step_rule =
      s.dem.time_step == "kratos" ? dem::TimeStepRule::kratos : dem::TimeStepRule::gershgorin;
  eo.damping_ratio = s.dem.damping_ratio;
  eo.global_damping = s.dem.global_damping;
  eo.ramp_periods = s.dem.ramp_periods;
  eo.tolerance = s.dem.tolerance;
  eo.max_steps = s.dem.max_steps;
  eo.keep_reference_state = s.dem.spectrum > 0;
  TerminalProgress bar(ctx.progress && ctx.mpi_rank == 0, "dem");
  const auto solve_start = std::chrono::steady_clock::now();
  auto progress = [&](long step, double ratio, long left) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - solve_start).count();
    bar(step, ratio, left, elapsed / double(std::max(1L, step)));
  };
  // On several ranks the DEM itself is distributed (docs/distributed.md), except for the step
  // spectrum, which needs the whole model on one rank: then every rank runs it whole.
  const bool distributed = dem_ranks(ctx) > 1;
  dem::CheckpointHooks hooks;
  dem::DemState resumed;
  if (ctx.mpi_rank == 0 || distributed) {
    // A distributed run gathers the state on every rank to save it; rank 0 writes it.
    hooks.interval = ctx.checkpoint_every;
    hooks.stop = ctx.stop;
    const std::string model_id = model_hash(ctx, model);
    hooks.save = [&ctx, model_id](const dem::DemState& st, long step) {
      if (ctx.mpi_rank == 0) save_checkpoint(ctx, model_id, st, step);
    };
    if (ctx.resume) {
      resumed = load_checkpoint(ctx, model, hooks.resume_step);
      hooks.resume_state = &resumed;
    }
  }
  dem::ExplicitResult r;
#ifdef DEMFEM_HAVE_DISTRIBUTED_DEM
  if (distributed) {
    dem::DistributedStats stats;
    r = dem::run_ucs_explicit_distributed(model, eo, MPI_COMM_WORLD,
                                          ctx.mpi_rank == 0 ? progress : dem::ProgressCallback{},
                                          hooks, &stats);
    j["ranks_owned_spheres"] = stats.owned_spheres;
    j["ranks_ghost_spheres"] = stats.ghost_spheres;
    j["ranks_bonds"] = stats.bonds;
    j["exchange_seconds"] = stats.exchange_seconds;
    j["exchange_bytes_per_step"] = stats.bytes_per_step;
  }
#endif
  if (!distributed) r = dem::run_ucs_explicit(model, eo, progress, hooks);
  j["ranks"] = distributed ? ctx.mpi_size : 1;
  if (r.interrupted)
    throw InterruptedError("interrupted at step " + std::to_string(r.steps) +
                           "; checkpoint written to " + ctx.checkpoint_path +
                           " (continue with --resume)");
  if (ctx.resume) j["resumed_from_step"] = hooks.resume_step;
  j["steps"] = r.steps;
  j["stable"] = r.stable;
  j["converged"] = r.converged;
  j["unbalanced_ratio"] = finite_or_null(r.unbalanced_ratio);
  j["time_step"] = r.time_step;
  j["critical_time_step"] = r.critical_time_step;
  j["fundamental_omega"] = r.fundamental_omega;
  j["damping"] = r.damping;
  j["time_step_factor"] = s.dem.time_step_factor;
  j["damping_ratio"] = s.dem.damping_ratio;
  j["solve_seconds"] = r.wall_seconds;
  j["bond_steps_per_second"] = r.bond_steps_per_second;
  j["ramp_finished"] = r.ramp_finished;
  if (!r.stable)  // null: fewer than three checks while it grew
    j["measured_growth_per_step"] = finite_or_null(dem::measured_growth_per_step(r.history, 0.02));
  if (s.dem.spectrum > 0) add_step_spectrum(ctx, model, eo, r, j);
  state = std::move(r.state);
  if (!r.stable) {
    j["unstable_step"] = r.unstable_step;
    j["instability"] = r.instability;
    return r.instability;
  }
  if (!r.ramp_finished) {
    j["note"] = "dem.max_steps reached before the load ramp ended: nothing to measure";
    return j["note"];
  }
  return "";
}

// How the platens and the side faces found their spheres, and why each measure that is null
// has no value (docs/dem.md, "Packings inside walls").
void add_measure_rules(const dem::UcsModel& model, const dem::UcsMeasurements& m, json& j) {
  j["platen_rule"] = {{"bottom", model.platen_rule[0]}, {"top", model.platen_rule[1]}};
  if (model.platen_gap != model.packing.box.size.z) j["platen_gap"] = model.platen_gap;
  json faces = json::object();
  const char* names[4] = {"x0", "x1", "y0", "y1"};
  for (std::size_t k = 0; k < 4; ++k)
    faces[names[k]] = {{"rule", m.side_face_rule[k]}, {"spheres", m.side_face_spheres[k]}};
  j["side_faces"] = faces;
  json undefined = json::object();
  for (const auto& [key, why] : m.undefined) undefined[key] = why;
  j["undefined"] = undefined;
}

// Eqs. 25-26 and the interior diagnostics of a solved state, into `j`; the fields to dem.h5.
void measure_dem(const RunContext& ctx, const dem::UcsModel& model, const dem::DemState& state,
                 json& j) {
  const Scene& s = ctx.scene;
  dem::MeasureOptions mopt;
  mopt.strain = s.load.strain;
  mopt.bond_inclination_min_deg = s.measure.bond_inclination_min_deg;
  mopt.interior_layers = s.measure.interior_layers;
  mopt.face_tolerance = s.dem.face_tolerance;
  const dem::UcsMeasurements m = dem::measure_ucs(model, state, mopt);
  const double E = s.material.E, nu = s.material.nu;
  j["strain"] = m.strain;
  j["reaction_top"] = m.reaction_top;
  j["reaction_bottom"] = m.reaction_bottom;
  j["E_macro"] = finite_or_null(m.E_macro);
  j["E_error"] = finite_or_null(relative_error(m.E_macro, E));
  j["nu_diagonal"] = finite_or_null(m.nu_diagonal);
  j["nu_diagonal_error"] = finite_or_null(relative_error(m.nu_diagonal, nu));
  j["nu_bonds"] = m.inclined_bonds > 0 ? finite_or_null(m.nu_bonds) : json(nullptr);
  j["nu_bonds_error"] =
      m.inclined_bonds > 0 ? finite_or_null(relative_error(m.nu_bonds, nu)) : json(nullptr);
  j["inclined_bonds"] = m.inclined_bonds;
  for (const auto& [key, value] :
       {std::pair{"nu_bonds_median", m.nu_bonds_median}, std::pair{"nu_bonds_p10", m.nu_bonds_p10},
        std::pair{"nu_bonds_p90", m.nu_bonds_p90}, std::pair{"nu_bonds_fit", m.nu_bonds_fit}}) {
    j[key] = m.inclined_bonds > 0 ? finite_or_null(value) : json(nullptr);
    j[std::string(key) + "_error"] =
        m.inclined_bonds > 0 ? finite_or_null(relative_error(value, nu)) : json(nullptr);
  }
  j["nu_faces"] = finite_or_null(m.nu_faces);
  j["nu_faces_error"] = finite_or_null(relative_error(m.nu_faces, nu));
  j["interior_spheres"] = m.interior_spheres;
  j["E_interior"] = finite_or_null(m.E_interior);
  j["E_interior_error"] = finite_or_null(relative_error(m.E_interior, E));
  j["nu_interior"] = finite_or_null(m.nu_interior);
  j["nu_interior_error"] = finite_or_null(relative_error(m.nu_interior, nu));
  add_measure_rules(model, m, j);
  if (s.output.fields && j.value("ranks", 1) > 1) {
    // Every rank holds the gathered state: each writes its block of dem.h5 through MPI-IO.
    const h5::Parallel parallel{MPI_COMM_WORLD, ctx.mpi_rank, ctx.mpi_size};
    dem::write_dem_fields(ctx.out_dir, model, state, m, &parallel);
  } else if (s.output.fields && ctx.mpi_rank == 0) {
    dem::write_dem_fields(ctx.out_dir, model, state, m);
  }
}

}  // namespace

json run_dem_stage(const RunContext& ctx, const dem::Packing& packing, dem::BondList bonds) {
  const auto start = std::chrono::steady_clock::now();
  json j;
  const dem::UcsModel model = dem_model(ctx, packing, std::move(bonds), j);
  dem::DemState state;
  const std::string not_measured = ctx.scene.dem.solver == "static"
                                       ? solve_static(ctx, model, state, j)
                                       : solve_explicit(ctx, model, state, j);
  if (!j.contains("ranks")) j["ranks"] = 1;
  if (not_measured.empty()) {
    measure_dem(ctx, model, state, j);
  } else {
    json undefined = json::object();
    for (const char* key : {"E_macro", "E_error", "nu_diagonal", "nu_bonds", "nu_faces"}) {
      j[key] = nullptr;
      undefined[key] = "not measured: " + not_measured;
    }
    j["undefined"] = undefined;
  }
  j["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return j;
}

json run_fem_stage(const RunContext& ctx, const dem::Packing& packing) {
#ifdef DEMFEM_HAVE_FEM
  const Scene& s = ctx.scene;
  fem::FemParameters params =
      fem::fem_parameters_from_json(s.fem, s.specimen.size, s.material.E, s.material.nu,
                                    s.load.strain, s.load.platens == "bonded");
  params.stop = ctx.stop;
  const fem::FemResult r = fem::solve_ucs(params, centres_of(packing), ctx.out_dir);
  json j;
  j["E_macro"] = finite_or_null(r.E_macro);
  j["E_error"] = finite_or_null(relative_error(r.E_macro, s.material.E));
  j["nu"] = finite_or_null(r.nu);
  j["nu_error"] = finite_or_null(relative_error(r.nu, s.material.nu));
  j["dofs"] = r.dofs;
  j["cells"] = r.cells;
  j["refinements"] = r.refinements;
  j["converged"] = r.converged;
  j["degree"] = params.degree;
  j["wall_seconds"] = r.wall_seconds;
  j["setup_seconds"] = r.setup_seconds;
  j["assembly_seconds"] = r.assembly_seconds;
  j["solve_seconds"] = r.solve_seconds;
  j["cg_iterations"] = r.cg_iterations;
  j["solver"] = r.solver;  // "amg" or "gmg" (fem.solver resolved)
  j["mpi_ranks"] = r.n_ranks;
  json table = json::array();
  for (const auto& row : r.convergence)
    table.push_back({{"cycle", row.cycle},
                     {"dofs", row.dofs},
                     {"cells", row.cells},
                     {"E_macro", row.E_macro},
                     {"nu", row.nu},
                     {"E_change", row.E_change},
                     {"field_change", row.field_change}});
  j["convergence"] = table;
  return j;
#else
  (void)ctx;
  (void)packing;
  throw InputError("fem", "this build has no FEM (deal.II) stage");
#endif
}

namespace {

json vector_json(Vec3 v) {
  return json::array({v.x, v.y, v.z});
}

// Macro errors of the DEM against the input and against the FEM: E (Eq. 25) and each ν measure;
// the FEM's ν is its side faces' lateral strain.
void add_macro_errors(json& j, const json& dem, const json& fem, double E, double nu) {
  auto error = [](const json& measured, double expected) {
    return measured.is_number() ? finite_or_null(relative_error(measured.get<double>(), expected))
                                : json(nullptr);
  };
  auto number = [](const json& section, const char* key) {
    return section.contains(key) && section[key].is_number() ? section[key].get<double>()
                                                             : std::nan("");
  };
  const double fem_E = number(fem, "E_macro"), fem_nu = number(fem, "nu");
  const json dem_E = dem.contains("E_macro") ? dem["E_macro"] : json(nullptr);
  j["E_error_vs_input"] = error(dem_E, E);
  j["E_error_vs_fem"] = error(dem_E, fem_E);
  for (const char* key : {"nu_diagonal", "nu_bonds", "nu_faces", "nu_interior"}) {
    const json value = dem.contains(key) ? dem[key] : json(nullptr);
    j[std::string(key) + "_error_vs_input"] = error(value, nu);
    j[std::string(key) + "_error_vs_fem"] = error(value, fem_nu);
  }
}

}  // namespace

json run_compare_stage(const std::string& run_dir, const Scene& scene, const json& summary) {
  for (const char* section : {"dem", "fem"})
    if (!summary.contains(section) || !summary[section].is_object())
      throw FileError(run_dir + "/summary.json has no " + section +
                      " section: compare needs a run with both the DEM and the FEM stage");
  const json& dem_summary = summary["dem"];
  if (!dem_summary.value("stable", false))
    throw FileError(run_dir + ": the DEM run is not stable or did not converge (" +
                    dem_summary.value("instability", std::string("no field")) +
                    "): there is no field to compare");
  const std::string dem_file = run_dir + "/dem.h5", fem_file = run_dir + "/fem.h5";
  for (const std::string& f : {dem_file, fem_file})
    if (!std::filesystem::exists(f)) throw FileError(f + " does not exist");
  const compare::DiscreteField dem = compare::read_discrete_field(dem_file);
  const compare::ContinuumField fem = compare::read_continuum_field(fem_file);
  compare::ComparisonOptions options;
  options.box = dem.box;
  options.interior_layers = scene.measure.interior_layers;
  const compare::FieldComparison c = compare::compare_fields(dem, fem, options);
  compare::write_comparison(run_dir, dem, fem, c, options.box);

  json j;
  j["file"] = "compare.h5";
  j["rigid_translation"] = vector_json(c.rigid.translation);
  j["rigid_rotation"] = vector_json(c.rigid.rotation);
  j["layer_thickness"] = c.layer_thickness;
  j["interior_layers"] = c.interior_layers;
  j["interior_spheres"] = c.interior_spheres;
  j["displacement_error_l2"] = finite_or_null(c.displacement_error_l2);
  j["displacement_error_max"] = finite_or_null(c.displacement_error_max);
  j["displacement_error_l2_interior"] = finite_or_null(c.displacement_error_l2_interior);
  j["displacement_error_max_interior"] = finite_or_null(c.displacement_error_max_interior);
  j["strain_error_l2"] = finite_or_null(c.strain_error_l2);
  j["strain_error_l2_interior"] = finite_or_null(c.strain_error_l2_interior);
  j["stress_error_l2"] = finite_or_null(c.stress_error_l2);
  j["stress_error_l2_interior"] = finite_or_null(c.stress_error_l2_interior);
  j["stress_zz_mean_error"] = finite_or_null(c.stress_zz_mean_error);
  j["nu_field_bonds"] = c.nu_field_bonds;
  j["nu_field_mean"] = finite_or_null(c.nu_field_mean);
  j["nu_field_std"] = finite_or_null(c.nu_field_std);
  j["nu_field_p05"] = finite_or_null(c.nu_field_p05);
  j["nu_field_p95"] = finite_or_null(c.nu_field_p95);
  j["nu_field_fem_mean"] = finite_or_null(c.nu_field_fem_mean);
  j["nu_field_error_rms"] = finite_or_null(c.nu_field_error_rms);
  add_macro_errors(j, dem_summary, summary["fem"], scene.material.E, scene.material.nu);
  return j;
}

}  // namespace demfem
