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
  } specimen;

  struct PackingSection {
    std::string kind;              // cartesian | staggered | random | file
    double diameter = 0;           // m (mean diameter for random)
    double spacing = 0;            // lattice spacing / constant, m (default: diameter)
    std::string file;              // HDF5 packing for kind = file (relative to the scene)
    std::string bonds = "gap";     // gap (bond_tolerance) | power_faces (power-diagram neighbours)
    double bond_tolerance = 1e-6;  // bond if gap <= tol * (R1 + R2) / 2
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
    std::string law = "improved";  // standard | improved
    bool poisson_term = true, shear_term = true;
    std::string area_model = "alpha";  // alpha | min_radius | mean_radius | exact
    std::string alpha_initial_radius = "mean", alpha_outside_table = "clamp",
                alpha_boundary = "mirror", alpha_combine = "mean";
    double face_tolerance = 0.05;
    std::string area_file;  // exact areas file (default: computed by the areas stage)
    bool rotations = false;
    std::string solver = "explicit";  // explicit | static
    double static_tolerance = 1e-10;  // static: GMRES relative residual
    long static_max_iterations = 2000;
    std::string static_spring_solver = "auto";  // auto | direct | multigrid
    std::string static_gain = "auto";           // auto | always | never
    std::string mass = "sphere";                // sphere | representative
    double mass_scaling = 1.0;
    double time_step_factor = 0.3, damping_ratio = 1.0, ramp_periods = 1.0;
    double tolerance = 1e-6;
    long max_steps = 200000;
    bool stability_study = false;
    double stress_relaxation = 1.0;
    std::string stress_estimate = "volume";  // volume | fabric
    std::string shear_source = "stress";     // stress (the paper) | strain
    bool skin_extra_terms = true;            // extra terms on bonds of skin spheres
    bool bound_shear_term = false;           // bound Eq. 18's correction by |A tau|
    std::string platen_contact = "auto";     // auto | centres | cells (cells: exact areas)
  } dem;

  struct Load {
    std::string kind = "ucs";
    std::string platens = "frictionless";  // frictionless | bonded
    double strain = 1e-4;                  // compressive, shortening positive
  } load;

  struct Measure {
    double bond_inclination_min_deg = 10.0;
    double interior_layers = 2.0;
  } measure;

  nlohmann::json fem;  // validated by the FEM stage (docs/fem.md)
  bool fem_enabled = false;

  struct Output {
    bool fields = true;  // HDF5 + XDMF fields
  } output;
};

// Parses and validates; throws InputError (key path + value) or FileError (unreadable file).
Scene read_scene(const std::string& path);
Scene parse_scene(const nlohmann::json& json, const std::string& source_path);

}  // namespace demfem
