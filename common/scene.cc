#include "common/scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/errors.h"
#include "common/json_reader.h"
#include "common/numeric_range.h"
#include "common/strict_json.h"

namespace demfem {

const nlohmann::json& reading_defaults(const std::string& reading) {
  // demfem: this harness's reading of the paper (docs/dem.md). kratos: the authors' code of the
  // paper's era, spheric_continuum_particle.cpp c6e70688 with DEM_KDEM_CL.cpp 021d8e77
  // (docs/kratos-reading.md; the section of each choice is given beside it).
  static const nlohmann::json demfem = {{"alpha",
                                         {{"initial_radius", "mean"},
                                          {"outside_table", "clamp"},
                                          {"boundary", "mirror"},
                                          {"combine", "mean"},
                                          {"min_faces", 0}}},
                                        {"skin_rule", "ball"},
                                        {"skin_extra_terms", true},
                                        {"skin_stress", "own"},
                                        {"symmetrisation", "mean"},
                                        {"shear_clip", "none"},
                                        {"volume_floor", "none"},
                                        {"mass", "sphere"},
                                        {"rotations", false},
                                        {"rotational_spring_factor", 0.0},
                                        {"damping_ratio", 1.0},
                                        {"bond_damping_ratio", 0.0},
                                        {"global_damping", 0.0},
                                        {"time_step", "gershgorin"},
                                        {"time_step_factor", 0.3}};
  static const nlohmann::json kratos = {
      {"alpha",
       {{"initial_radius", "mean"},         // §3: π((R1 + R2)/2)²
        {"outside_table", "constant"},      // §1: 1.15 outside the table
        {"boundary", "skin_formula"},       // §2: α(11) n / 11 at the skin
        {"combine", "inner_end"},           // §3
        {"min_faces", 6}}},                 // §1: no α below 6 bonds (older copies: 4)
      {"skin_rule", "centre"},              // §14: the mesher marks the boundary nodes
      {"skin_extra_terms", true},           // §9, §10: skipped at the skin only from ac2e6edb on
      {"skin_stress", "inner_neighbour"},   // §8
      {"symmetrisation", "max_magnitude"},  // §7
      {"shear_clip", "component"},          // §10
      {"volume_floor", "sphere"},           // §5
      {"mass", "representative"},           // §5: m = ρ V
      {"rotations", true},                  // §11
      {"rotational_spring_factor", 1.0},    // §11: full springs (later a coefficient, default 0)
      {"damping_ratio", 0.0},               // no mass-proportional damping
      {"bond_damping_ratio", 0.233},        // §12: γ of e = 0.5 (Hertz), their KDEM test
      {"global_damping", 0.0},              // §12: D = 0 by default
      {"time_step", "kratos"},              // §13: 0.34 √(m / (E π R)), halved with rotations
      {"time_step_factor", 1.0}};           // §13: safety factor 1
  if (reading == "demfem") return demfem;
  if (reading == "kratos") return kratos;
  throw std::out_of_range("unknown reading " + reading);
}

nlohmann::json law_choices(const Scene::Dem& d) {
  return {{"reading", d.reading},
          {"law", d.law},
          {"poisson_term", d.poisson_term},
          {"shear_term", d.shear_term},
          {"area_model", d.area_model},
          {"alpha",
           {{"initial_radius", d.alpha_initial_radius},
            {"outside_table", d.alpha_outside_table},
            {"boundary", d.alpha_boundary},
            {"combine", d.alpha_combine},
            {"min_faces", d.alpha_min_faces}}},
          {"skin_rule", d.skin_rule},
          {"skin_extra_terms", d.skin_extra_terms},
          {"skin_stress", d.skin_stress},
          {"symmetrisation", d.symmetrisation},
          {"shear_source", d.shear_source},
          {"shear_clip", d.shear_clip},
          {"stress_estimate", d.stress_estimate},
          {"stress_relaxation", d.stress_relaxation},
          {"volume_floor", d.volume_floor},
          {"branch_length", "R + gap/2"},  // the same in both readings
          {"mass", d.mass},
          {"rotations", d.rotations},
          {"rotational_spring_factor", d.rotational_spring_factor},
          {"damping_ratio", d.damping_ratio},
          {"bond_damping_ratio", d.bond_damping_ratio},
          {"global_damping", d.global_damping},
          {"time_step", d.time_step},
          {"time_step_factor", d.time_step_factor},
          {"platen_contact", d.platen_contact}};
}

Scene read_scene(const std::string& path) {
  return parse_scene(read_json_file_strictly(path, "scene file"), path);
}

const std::vector<VerdictFigure>& verdict_figures() {
  static const std::vector<VerdictFigure> figures = {
      {"E", "dem", "E_error", 0.02},
      {"E_interior", "dem", "E_interior_error", 0.05},
      {"nu_diagonal", "dem", "nu_diagonal_error", 0.10},
      {"nu_bonds", "dem", "nu_bonds_error", 0.10},
      {"nu_faces", "dem", "nu_faces_error", 0.05},
      {"nu_interior", "dem", "nu_interior_error", 0.05},
      {"displacement_l2", "compare", "displacement_error_l2", 0.05},
      {"displacement_l2_interior", "compare", "displacement_error_l2_interior", 0.05},
      {"stress_l2", "compare", "stress_error_l2", 0.30},
      {"stress_l2_interior", "compare", "stress_error_l2_interior", 0.20},
  };
  return figures;
}

namespace {

// load.kind = pulse: the struck bar's keys (docs/waves.md). What needs the box (stations inside
// it) is checked once the box is known (validate_run_inputs).
void read_pulse(JsonReader& r, Scene& s) {
  Scene::Load& l = s.load;
  JsonReader::require(!r.has("platens"), r.key_path("platens"),
                      "a struck bar has no platens: its end z = 0 follows the pulse");
  l.direction = r.choice("direction", {"axial", "transverse"}, "axial");
  l.constraint = r.choice("constraint", {"one_dimensional", "free_sides"}, "one_dimensional");
  JsonReader::require(!(l.constraint == "free_sides" && l.direction == "transverse"),
                      r.key_path("constraint"),
                      "\"free_sides\" carries only an axial pulse (a transverse pulse on a free "
                      "bar is a bending wave, not an S wave)");
  JsonReader::require(!(r.has("duration") && r.has("length")), r.key_path("duration"),
                      "give the pulse's duration or its length, not both");
  l.duration = r.number("duration", 0.0);
  l.length = r.number("length", 0.0);
  if (r.has("duration"))
    JsonReader::require(l.duration > 0, r.key_path("duration"),
                        "must be > 0 s, got " + format_value(l.duration));
  if (r.has("length"))
    JsonReader::require(l.length > 0, r.key_path("length"),
                        "must be > 0 m, got " + format_value(l.length));
  l.end_time = r.number("end_time", 0.0);
  if (r.has("end_time"))
    JsonReader::require(l.end_time > 0, r.key_path("end_time"),
                        "must be > 0 s, got " + format_value(l.end_time));
  if (r.has("stations")) {
    const nlohmann::json& a = r.raw("stations");
    JsonReader::require(a.is_array() && !a.empty(), r.key_path("stations"),
                        "must be a non-empty array of heights (m), got " + a.dump());
    for (std::size_t k = 0; k < a.size(); ++k) {
      JsonReader::require(a[k].is_number(), r.key_path("stations") + "[" + std::to_string(k) + "]",
                          "must be a height in m, got " + a[k].dump());
      l.stations.push_back(a[k].get<double>());
    }
  }
  l.record_interval = r.number("record_interval", 0.0);
  if (r.has("record_interval"))
    JsonReader::require(l.record_interval > 0, r.key_path("record_interval"),
                        "must be > 0 s, got " + format_value(l.record_interval));
}

}  // namespace

Scene parse_scene(const nlohmann::json& json, const std::string& source_path) {
  Scene s;
  s.source_path = source_path;
  s.json = json;
  JsonReader root(json, "");
  // Unknown top-level keys first: a misspelt section must not read as a missing one.
  JsonReader(json, "").finish({"name", "description", "specimen", "packing", "material", "dem",
                               "load", "measure", "fem", "verdict", "output", "limits"});
  s.name = root.text("name", std::filesystem::path(source_path).stem().string());
  root.text("description", "");

  auto positive = [](JsonReader& r, const std::string& key, double v) {
    JsonReader::require(v > 0, r.key_path(key), "must be > 0, got " + format_value(v));
  };

  {
    // A packing file may carry its own box (docs/scene.md, "Imported packings"): then the size
    // may be left out and is taken from the file.
    const bool from_file = json.is_object() && json.contains("packing") &&
                           json["packing"].is_object() && json["packing"].contains("kind") &&
                           json["packing"]["kind"] == "file";
    JsonReader r = root.child("specimen");
    if (from_file && !r.has("size")) {
      s.specimen.size_from_packing = true;
    } else {
      const auto size = r.numbers("size", 3);
      for (int k = 0; k < 3; ++k) {
        JsonReader::require(size[k] > 0, r.key_path("size"),
                            "every side must be > 0, got " + format_value(size[k]));
        // Volumes (side^3), areas and stresses must stay normal doubles: no denormal or huge box.
        JsonReader::require(
            size[k] >= 1e-100 && size[k] <= 1e100, r.key_path("size"),
            "every side must lie in [1e-100, 1e100] m, got " + format_value(size[k]));
        s.specimen.size[k] = size[k];
      }
    }
    r.finish();
  }
  const double shortest = std::min({s.specimen.size[0], s.specimen.size[1], s.specimen.size[2]});

  {
    JsonReader r = root.child("packing");
    auto& p = s.packing;
    p.kind = r.choice("kind", {"cartesian", "staggered", "random", "file"}, "");
    if (p.kind == "file") {
      p.file = r.required_text("file");
      if (!p.file.empty() && std::filesystem::path(p.file).is_relative())
        p.file = (std::filesystem::path(source_path).parent_path() / p.file).string();
    } else {
      p.diameter = r.required_number("diameter");
      positive(r, "diameter", p.diameter);
      JsonReader::require(p.diameter <= shortest, r.key_path("diameter"),
                          "sphere of " + format_value(p.diameter) +
                              " m is larger than the box's shortest side " +
                              format_value(shortest) + " m");
    }
    p.spacing = r.number("spacing", p.diameter);
    if (p.kind == "cartesian" || p.kind == "staggered") {
      positive(r, "spacing", p.spacing);
      for (int k = 0; k < 3; ++k) {
        const double ratio = s.specimen.size[k] / p.spacing;
        JsonReader::require(
            std::abs(ratio - std::round(ratio)) < 1e-9 * ratio && ratio >= 1, r.key_path("spacing"),
            format_value(p.spacing) + " m does not divide specimen.size[" + std::to_string(k) +
                "] = " + format_value(s.specimen.size[k]) + " m into whole lattice intervals");
      }
    }
    p.bonds = r.choice("bonds", {"gap", "power_faces"}, "gap");
    p.rattlers = r.choice("rattlers", {"remove", "refuse"}, "remove");
    p.bond_tolerance = r.number("bond_tolerance", p.kind == "random" ? 0.05 : 1e-6);
    JsonReader::require(p.bond_tolerance > -1 && p.bond_tolerance < 1, r.key_path("bond_tolerance"),
                        "must be in (-1, 1), got " + format_value(p.bond_tolerance));
    p.distribution = r.choice("distribution", {"uniform", "lognormal", "discrete"}, "uniform");
    p.spread = r.number("spread", 0.25);
    JsonReader::require(p.spread >= 0 && p.spread < 1, r.key_path("spread"),
                        "must be in [0, 1), got " + format_value(p.spread));
    p.porosity = r.number("porosity", 0.36);
    JsonReader::require(p.porosity > 0 && p.porosity < 1, r.key_path("porosity"),
                        "must be in (0, 1), got " + format_value(p.porosity));
    p.count = r.integer("count", 0);
    JsonReader::require(p.count >= 0, r.key_path("count"),
                        "must be >= 0, got " + std::to_string(p.count));
    const long seed = r.integer("seed", 1);
    JsonReader::require(seed >= 0, r.key_path("seed"), "must be >= 0, got " + std::to_string(seed));
    p.seed = static_cast<unsigned long long>(seed);
    if (r.has("discrete")) {
      const auto& list = r.raw("discrete");
      JsonReader::require(list.is_array() && !list.empty(), r.key_path("discrete"),
                          "expected [[diameter, fraction], ...], got " + list.dump());
      for (const auto& item : list) {
        JsonReader::require(item.is_array() && item.size() == 2 && item[0].is_number() &&
                                item[1].is_number() && item[0].get<double>() > 0 &&
                                item[1].get<double>() > 0,
                            r.key_path("discrete"),
                            "each entry must be [diameter > 0, fraction > 0], got " + item.dump());
        p.discrete.emplace_back(item[0].get<double>(), item[1].get<double>());
      }
    }
    r.finish();
  }

  {
    JsonReader r = root.child("material");
    auto& m = s.material;
    m.E = r.required_number("E");
    positive(r, "E", m.E);
    m.nu = r.required_number("nu");
    m.density = r.number("density", 2500);
    positive(r, "density", m.density);
    r.finish();
  }

  {
    JsonReader r = root.child("dem");
    auto& d = s.dem;
    d.enabled = r.boolean("enabled", true);
    d.reading = r.choice("reading", {"demfem", "kratos"}, "demfem");
    const nlohmann::json& def = reading_defaults(d.reading);  // each choice's default
    d.law = r.choice("law", {"standard", "improved"}, "improved");
    d.poisson_term = r.boolean("poisson_term", d.law == "improved");
    d.shear_term = r.boolean("shear_term", d.law == "improved");
    d.area_model = r.choice("area_model", {"alpha", "min_radius", "mean_radius", "exact"}, "alpha");
    {
      JsonReader a = r.child("alpha");
      const nlohmann::json& ad = def["alpha"];
      d.alpha_initial_radius = a.choice("initial_radius", {"mean", "min"}, ad["initial_radius"]);
      d.alpha_outside_table =
          a.choice("outside_table", {"clamp", "extrapolate", "constant"}, ad["outside_table"]);
      d.alpha_boundary =
          a.choice("boundary", {"mirror", "literal", "skin_formula"}, ad["boundary"]);
      d.alpha_combine =
          a.choice("combine", {"mean", "min", "harmonic", "inner_end"}, ad["combine"]);
      d.alpha_min_faces = a.integer("min_faces", ad["min_faces"].get<long>());
      JsonReader::require(d.alpha_min_faces >= 0 && d.alpha_min_faces <= 1000,
                          a.key_path("min_faces"),
                          "must be in [0, 1000], got " + std::to_string(d.alpha_min_faces));
      a.finish();
    }
    d.skin_rule = r.choice("skin_rule", {"ball", "centre", "neighbours"}, def["skin_rule"]);
    d.skin_stress = r.choice("skin_stress", {"own", "inner_neighbour"}, def["skin_stress"]);
    d.symmetrisation = r.choice("symmetrisation", {"mean", "max_magnitude"}, def["symmetrisation"]);
    d.volume_floor = r.choice("volume_floor", {"none", "sphere"}, def["volume_floor"]);
    d.rotational_spring_factor =
        r.number("rotational_spring_factor", def["rotational_spring_factor"]);
    JsonReader::require(d.rotational_spring_factor >= 0 && d.rotational_spring_factor <= 1e6,
                        r.key_path("rotational_spring_factor"),
                        "must be in [0, 1e6], got " + format_value(d.rotational_spring_factor));
    d.bond_damping_ratio = r.number("bond_damping_ratio", def["bond_damping_ratio"]);
    JsonReader::require(d.bond_damping_ratio >= 0 && d.bond_damping_ratio <= 100,
                        r.key_path("bond_damping_ratio"),
                        "must be in [0, 100], got " + format_value(d.bond_damping_ratio));
    d.global_damping = r.number("global_damping", def["global_damping"]);
    JsonReader::require(d.global_damping >= 0 && d.global_damping < 1, r.key_path("global_damping"),
                        "must be in [0, 1), got " + format_value(d.global_damping));
    d.time_step = r.choice("time_step", {"gershgorin", "kratos"}, def["time_step"]);
    d.face_tolerance = r.number("face_tolerance", 0.05);
    JsonReader::require(d.face_tolerance >= 0 && d.face_tolerance < 1, r.key_path("face_tolerance"),
                        "must be in [0, 1), got " + format_value(d.face_tolerance));
    d.area_file = r.text("area_file", "");
    if (!d.area_file.empty() && std::filesystem::path(d.area_file).is_relative())
      d.area_file = (std::filesystem::path(source_path).parent_path() / d.area_file).string();
    d.rotations = r.boolean("rotations", def["rotations"]);
    JsonReader::require(d.rotations || d.rotational_spring_factor == 0,
                        r.key_path("rotational_spring_factor"),
                        "rotational springs need dem.rotations = true (got " +
                            format_value(d.rotational_spring_factor) + " without rotations)");
    d.solver = r.choice("solver", {"explicit", "static"}, "explicit");
    d.static_tolerance = r.number("static_tolerance", 1e-10);
    JsonReader::require(d.static_tolerance > 0 && d.static_tolerance < 1,
                        r.key_path("static_tolerance"),
                        "must be in (0, 1), got " + format_value(d.static_tolerance));
    d.static_max_iterations = r.integer("static_max_iterations", 2000);
    JsonReader::require(d.static_max_iterations > 0, r.key_path("static_max_iterations"),
                        "must be > 0, got " + std::to_string(d.static_max_iterations));
    d.static_restart = r.integer("static_restart", 0);
    JsonReader::require(d.static_restart >= 0 && d.static_restart <= 1000,
                        r.key_path("static_restart"),
                        "must be in [0, 1000], got " + std::to_string(d.static_restart));
    d.static_spring_solver =
        r.choice("static_spring_solver", {"auto", "direct", "multigrid", "ml"}, "auto");
    d.static_gain = r.choice("static_gain", {"auto", "always", "never"}, "auto");
    d.static_krylov = r.choice("static_krylov", {"auto", "flexible", "fixed_point"}, "auto");
    d.static_preconditioner_tolerance = r.number("static_preconditioner_tolerance", 1e-1);
    JsonReader::require(
        d.static_preconditioner_tolerance > 0 && d.static_preconditioner_tolerance < 1,
        r.key_path("static_preconditioner_tolerance"),
        "must be in (0, 1), got " + format_value(d.static_preconditioner_tolerance));
    d.spectrum = r.integer("spectrum", 0);
    JsonReader::require(d.spectrum >= 0 && d.spectrum <= 50, r.key_path("spectrum"),
                        "must be in [0, 50], got " + std::to_string(d.spectrum));
    d.spectrum_steps = r.integer("spectrum_steps", 200);
    JsonReader::require(d.spectrum_steps >= 1 && d.spectrum_steps <= 100000,
                        r.key_path("spectrum_steps"),
                        "must be in [1, 100000], got " + std::to_string(d.spectrum_steps));
    d.mass = r.choice("mass", {"sphere", "representative"}, def["mass"]);
    d.mass_scaling = r.number("mass_scaling", 1.0);
    positive(r, "mass_scaling", d.mass_scaling);
    d.time_step_factor = r.number("time_step_factor", def["time_step_factor"]);
    positive(r, "time_step_factor", d.time_step_factor);
    d.damping_ratio = r.number("damping_ratio", def["damping_ratio"]);
    JsonReader::require(d.damping_ratio >= 0, r.key_path("damping_ratio"),
                        "must be >= 0, got " + format_value(d.damping_ratio));
    d.ramp_periods = r.number("ramp_periods", 1.0);
    positive(r, "ramp_periods", d.ramp_periods);
    d.tolerance = r.number("tolerance", 1e-6);
    positive(r, "tolerance", d.tolerance);
    d.max_steps = r.integer("max_steps", 200000);
    JsonReader::require(d.max_steps > 0, r.key_path("max_steps"),
                        "must be > 0, got " + std::to_string(d.max_steps));
    d.stability_study = r.boolean("stability_study", false);
    d.stress_estimate = r.choice("stress_estimate", {"volume", "fabric"}, "volume");
    d.shear_source = r.choice("shear_source", {"stress", "strain"}, "stress");
    d.skin_extra_terms = r.boolean("skin_extra_terms", def["skin_extra_terms"]);
    d.shear_clip = r.choice("shear_clip", {"none", "norm", "component"}, def["shear_clip"]);
    JsonReader::require(!(d.shear_clip != "none" && d.shear_source == "strain"),
                        r.key_path("shear_clip"),
                        "clips the stress source's correction: with shear_source \"strain\" it "
                        "must be \"none\" (got \"" +
                            d.shear_clip + "\")");
    std::string nonlinear;  // the reading's choices the static solver cannot take
    if (d.rotations) nonlinear += " rotations = false,";
    if (d.symmetrisation != "mean") nonlinear += " symmetrisation = \"mean\",";
    if (d.shear_clip != "none") nonlinear += " shear_clip = \"none\",";
    if (!nonlinear.empty()) nonlinear = nonlinear.substr(1, nonlinear.size() - 2);
    JsonReader::require(!(d.solver == "static" && d.reading == "kratos" && !nonlinear.empty()),
                        r.key_path("solver"),
                        "\"static\" solves a linear law without rotations; the authors' reading "
                        "needs the explicit solver, or set dem." +
                            nonlinear);
    JsonReader::require(!(d.solver == "static" && d.rotations), r.key_path("solver"),
                        "\"static\" has no rotational DOFs: set dem.rotations to false");
    JsonReader::require(!(d.solver == "static" && d.symmetrisation != "mean"), r.key_path("solver"),
                        "\"static\" solves a linear law: symmetrisation must be \"mean\" (got \"" +
                            d.symmetrisation + "\")");
    JsonReader::require(!(d.solver == "static" && d.shear_clip != "none"), r.key_path("solver"),
                        "\"static\" solves a linear law: shear_clip must be \"none\" (got \"" +
                            d.shear_clip + "\")");
    d.platen_contact = r.choice("platen_contact", {"auto", "centres", "cells"}, "auto");
    JsonReader::require(!(d.platen_contact == "cells" && d.area_model != "exact"),
                        r.key_path("platen_contact"),
                        "\"cells\" needs the cells' wall areas: set dem.area_model to \"exact\" "
                        "(got \"" +
                            d.area_model + "\")");
    if (d.platen_contact == "auto")
      d.platen_contact = d.area_model == "exact" ? "cells" : "centres";
    d.stress_relaxation = r.number("stress_relaxation", 1.0);
    JsonReader::require(d.stress_relaxation > 0 && d.stress_relaxation <= 1,
                        r.key_path("stress_relaxation"),
                        "must be in (0, 1], got " + format_value(d.stress_relaxation));
    r.finish();
  }
  // ν: the continuum needs −1 < ν < 0.5; beyond is only for the stability study.
  {
    const double nu = s.material.nu;
    if (s.dem.stability_study)
      JsonReader::require(nu > -1 && nu < 1, "material.nu",
                          "must be in (-1, 1) even in a stability study, got " + format_value(nu));
    else
      JsonReader::require(nu > -1 && nu < 0.5, "material.nu",
                          "must be in (-1, 0.5), got " + format_value(nu) +
                              " (set dem.stability_study = true to study nu >= 0.5)");
  }

  {
    JsonReader r = root.child("load");
    s.load.kind = r.choice("kind", {"ucs", "pulse"}, "ucs");
    s.load.platens = r.choice("platens", {"frictionless", "bonded"}, "frictionless");
    s.load.strain = r.number("strain", 1e-4);
    JsonReader::require(s.load.strain > 0 && s.load.strain < 1, r.key_path("strain"),
                        "must be in (0, 1), got " + format_value(s.load.strain));
    if (s.load.kind == "pulse") read_pulse(r, s);
    r.finish();
  }
  {
    JsonReader r = root.child("measure");
    s.measure.bond_inclination_min_deg = r.number("bond_inclination_min_deg", 10.0);
    JsonReader::require(
        s.measure.bond_inclination_min_deg >= 0 && s.measure.bond_inclination_min_deg < 45,
        r.key_path("bond_inclination_min_deg"),
        "must be in [0, 45), got " + format_value(s.measure.bond_inclination_min_deg));
    s.measure.interior_layers = r.number("interior_layers", 2.0);
    JsonReader::require(s.measure.interior_layers >= 0, r.key_path("interior_layers"),
                        "must be >= 0, got " + format_value(s.measure.interior_layers));
    r.finish();
  }
  if (root.has("fem")) {
    s.fem = root.raw("fem");
    if (!s.fem.is_object()) throw InputError("fem", "expected an object, got " + s.fem.dump());
    s.fem_enabled = !s.fem.contains("enabled") ||
                    (s.fem["enabled"].is_boolean() && s.fem["enabled"].get<bool>());
  } else {
    root.raw("fem");
    s.fem = nlohmann::json::object();
  }
  {
    JsonReader r = root.child("verdict");
    for (const VerdictFigure& f : verdict_figures()) {
      double tolerance = f.tolerance;
      if (r.has(f.name)) {
        const nlohmann::json& v = r.raw(f.name);
        JsonReader::require(v.is_null() || (v.is_number() && v.get<double>() > 0),
                            r.key_path(f.name),
                            "must be a tolerance > 0 or null (not judged), got " + v.dump());
        tolerance = v.is_null() ? std::nan("") : v.get<double>();
      }
      s.verdict.tolerance.emplace_back(f.name, tolerance);
    }
    r.finish();
  }
  {
    JsonReader r = root.child("output");
    s.output.fields = r.boolean("fields", true);
    r.finish();
  }
  {
    JsonReader r = root.child("limits");
    s.limits.memory_gib = r.number("memory_gib", 0.0);
    JsonReader::require(s.limits.memory_gib >= 0 && s.limits.memory_gib < 1e9,
                        r.key_path("memory_gib"),
                        "must lie in [0, 1e9) GiB, got " + format_value(s.limits.memory_gib));
    r.finish();
  }
  root.finish();
  check_numeric_range(s);
  return s;
}

}  // namespace demfem
