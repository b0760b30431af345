// The scene file (JSON): what to run. Every key, unit and default is documented in
// docs/scene.md. Parsing validates everything before any output is written.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace demfem {

struct Scene {
  std::string name;         // defaults to the file's stem
  std::string source_path;  // the file it came from
  nlohmann::json json;      // the scene as read (recorded in every output)

  struct Specimen {
    std::array<double, 3> size{};  // m
    // kind = file without specimen.size: the size is the packing file's box, set once the file
    // is read (apply_packing_box)
    bool size_from_packing = false;
  } specimen;

  struct PackingSection {
    std::string kind;     // cartesian | staggered | random | file
    double diameter = 0;  // m (mean diameter for random)
    double spacing = 0;   // lattice spacing / constant, m (default: diameter)
    std::string file;  // packing file for kind = file (HDF5, text, LAMMPS; relative to the scene)
    std::string bonds = "gap";     // gap (bond_tolerance) | power_faces (power-diagram neighbours)
    double bond_tolerance = 1e-6;  // bond if gap <= tol * (R1 + R2) / 2
    // remove | refuse: spheres without a bond and pieces that do not reach both platens
    std::string rattlers = "remove";
    // random
    std::string distribution = "uniform";  // uniform | lognormal | discrete
    double spread = 0.25;                  // uniform: relative half-width; lognormal: std of ln d
    std::vector<std::pair<double, double>> discrete;  // (diameter m, number fraction)
    double porosity = 0.36;                           // target
    long count = 0;  // > 0: exactly this many spheres (overrides porosity)
    unsigned long long seed = 1;
  } packing;

  struct Material {
    double E = 0, nu = 0, density = 2500;
  } material;

  struct Dem {
    bool enabled = true;
    // demfem | kratos: the reading every choice of the law below defaults to (docs/dem.md,
    // "Readings"; reading_defaults)
    std::string reading = "demfem";
    std::string law = "improved";  // standard | improved
    bool poisson_term = true, shear_term = true;
    std::string area_model = "alpha";  // alpha | min_radius | mean_radius | exact
    std::string alpha_initial_radius = "mean", alpha_outside_table = "clamp",
                alpha_boundary = "mirror", alpha_combine = "mean";
    long alpha_min_faces = 0;  // α only for spheres with at least this many bonds
    double face_tolerance = 0.05;
    std::string area_file;  // exact areas file (default: computed by the areas stage)
    bool rotations = false;
    std::string solver = "explicit";  // explicit | static
    double static_tolerance = 1e-10;  // static: GMRES relative residual
    long static_max_iterations = 2000;
    long static_restart = 0;  // static: Krylov vectors kept between GMRES restarts (0: auto)
    std::string static_spring_solver = "auto";      // auto | direct | multigrid | ml
    std::string static_gain = "auto";               // auto | always | never
    std::string static_krylov = "auto";             // auto | flexible | fixed_point
    double static_preconditioner_tolerance = 1e-1;  // flexible: spring solves' tolerance
    long spectrum = 0;            // leading eigenvalues of the lagged update / explicit step
    long spectrum_steps = 200;    // explicit: steps per application of the step operator
    std::string mass = "sphere";  // sphere | representative
    double mass_scaling = 1.0;
    double time_step_factor = 0.3, damping_ratio = 1.0, ramp_periods = 1.0;
    double tolerance = 1e-6;
    long max_steps = 200000;
    bool stability_study = false;
    double stress_relaxation = 1.0;
    std::string stress_estimate = "volume";  // volume | fabric
    std::string shear_source = "stress";     // stress (the paper) | strain
    bool skin_extra_terms = true;            // extra terms on bonds of skin spheres
    std::string shear_clip = "none";         // none | norm | component (Eq. 18's correction)
    std::string symmetrisation = "mean";     // mean | max_magnitude (Eq. 10's Σ l ⊗ F)
    std::string skin_stress = "own";         // own | inner_neighbour
    std::string skin_rule = "ball";          // ball | centre | neighbours
    std::string volume_floor = "none";       // none | sphere (Eq. 11's V)
    double rotational_spring_factor = 0;     // bending/torsion springs (with rotations)
    double bond_damping_ratio = 0;           // γ of a dashpot 2γ√(m k) on every bond
    double global_damping = 0;               // D of the authors' non-viscous damping
    std::string time_step = "gershgorin";    // gershgorin | kratos
    std::string platen_contact = "auto";     // auto | centres | cells (cells: exact areas)
  } dem;

  struct Load {
    std::string kind = "ucs";              // ucs | pulse (Appendix B, docs/waves.md)
    std::string platens = "frictionless";  // frictionless | bonded
    // ucs: compressive, shortening positive. pulse: the pulse's peak strain v_peak / c.
    double strain = 1e-4;
    // pulse: the bar struck on z = 0 by v(t) = v_peak sin²(π t / T) (docs/waves.md)
    std::string direction = "axial";             // axial (P wave) | transverse (S wave)
    std::string constraint = "one_dimensional";  // one_dimensional | free_sides
    double duration = 0;                         // T, s (0: from `length`)
    double length = 0;    // c T, m: the pulse's length in the continuum (0: from `duration`)
    double end_time = 0;  // s (0: 1.2 Lz / c + T)
    std::vector<double> stations;  // receiver heights, m (empty: 0.1, 0.2, ... 0.5 Lz)
    double record_interval = 0;    // s between samples (0: T / 40)
  } load;

  struct Measure {
    double bond_inclination_min_deg = 10.0;
    double interior_layers = 2.0;
  } measure;

  nlohmann::json fem;  // validated by the FEM stage (docs/fem.md)
  bool fem_enabled = false;

  // Acceptance tolerances on |relative error| per figure (docs/scene.md, `verdict`); a figure
  // whose tolerance is null is not judged. In the order of verdict_figures().
  struct Verdict {
    std::vector<std::pair<std::string, double>> tolerance;  // NaN: not judged
  } verdict;

  struct Output {
    bool fields = true;  // HDF5 + XDMF fields
  } output;

  struct Limits {
    double memory_gib = 0;  // refuse a scene whose estimate exceeds it (0: available memory)
  } limits;
};

// The value each choice of the law takes under a reading (docs/dem.md, "Readings"), as the
// scene's `dem` object would write it; "demfem" or "kratos", throws std::out_of_range otherwise.
const nlohmann::json& reading_defaults(const std::string& reading);

// Every resolved choice of the law, as scene keys (summary.json's dem.choices).
nlohmann::json law_choices(const Scene::Dem& dem);

// The figures a verdict judges, with the summary.json key each reads and its default tolerance.
struct VerdictFigure {
  const char* name;     // the scene key under `verdict`
  const char* section;  // summary.json section: dem | compare
  const char* key;      // the relative error it judges
  double tolerance;     // default
};
const std::vector<VerdictFigure>& verdict_figures();

// Parses and validates; throws InputError (key path + value) or FileError (unreadable file).
Scene read_scene(const std::string& path);
Scene parse_scene(const nlohmann::json& json, const std::string& source_path);

}  // namespace demfem
