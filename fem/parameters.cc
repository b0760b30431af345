// The scene's `fem` section: parsing and validation (no deal.II here, so apps/ can validate a
// scene without touching the solver). Every key is documented in docs/fem.md.
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "fem/ucs_fem.h"

namespace demfem::fem {
namespace {

// Keys accepted in the `fem` section. `enabled` belongs to `demfem run` (whether the scene runs
// the FEM stage) and is accepted here so that one validation covers the whole section.
const std::vector<std::string> known_keys = {"enabled",
                                             "degree",
                                             "amg_smoothed_aggregation",
                                             "initial_refinement",
                                             "adaptive",
                                             "tolerance",
                                             "max_cycles",
                                             "octant",
                                             "solver_tolerance",
                                             "solver_max_iterations",
                                             "coarse_cells",
                                             "refine_fraction",
                                             "max_dofs",
                                             "write_mesh_solution",
                                             "verbose",
                                             "solver"};

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string key_path(const std::string& key) {
  return "fem." + key;
}

bool get_bool(const nlohmann::json& section, const std::string& key, bool fallback) {
  if (!section.contains(key)) return fallback;
  const auto& value = section.at(key);
  if (!value.is_boolean()) throw InputError(key_path(key), "must be true or false");
  return value.get<bool>();
}

double get_number(const nlohmann::json& section, const std::string& key, double fallback) {
  if (!section.contains(key)) return fallback;
  const auto& value = section.at(key);
  if (!value.is_number()) throw InputError(key_path(key), "must be a number");
  const double x = value.get<double>();
  if (!std::isfinite(x)) throw InputError(key_path(key), "must be finite");
  return x;
}

long long get_integer(const nlohmann::json& section, const std::string& key, long long fallback) {
  if (!section.contains(key)) return fallback;
  const auto& value = section.at(key);
  // 3.0 is accepted as 3 (JSON writers often emit integers as floats); 3.5 is not.
  if (value.is_number_integer()) return value.get<long long>();
  if (value.is_number_float()) {
    const double x = value.get<double>();
    if (std::isfinite(x) && x == std::floor(x) && std::abs(x) < 9e15)
      return static_cast<long long>(x);
  }
  throw InputError(key_path(key), "must be an integer");
}

}  // namespace

void validate(const FemParameters& p) {
  for (int d = 0; d < 3; ++d)
    if (!(p.box[d] > 0) || !std::isfinite(p.box[d]))
      throw InputError("specimen.size", "every box length must be positive and finite");
  if (!(p.E > 0) || !std::isfinite(p.E))
    throw InputError("material.E", "Young's modulus must be positive");
  if (!(p.nu > -1 && p.nu < 0.5))
    throw InputError("material.nu", "Poisson's ratio must lie in (-1, 0.5)");
  if (!(p.strain != 0) || !std::isfinite(p.strain))
    throw InputError("load.strain", "the imposed strain must be non-zero and finite");
  if (p.degree != 1 && p.degree != 2) throw InputError("fem.degree", "must be 1 (Q1) or 2 (Q2)");
  if (p.initial_refinement < 0 || p.initial_refinement > 8)
    throw InputError("fem.initial_refinement", "must lie in 0..8");
  if (!(p.tolerance > 0 && p.tolerance < 1))
    throw InputError("fem.tolerance", "must lie in (0, 1)");
  if (p.max_cycles < 0 || p.max_cycles > 50)
    throw InputError("fem.max_cycles", "must lie in 0..50");
  if (!(p.solver_tolerance >= 1e-15 && p.solver_tolerance < 1))
    throw InputError("fem.solver_tolerance", "must lie in [1e-15, 1)");
  if (p.solver_max_iterations < 1)
    throw InputError("fem.solver_max_iterations", "must be at least 1");
  for (int d = 0; d < 3; ++d)
    if (p.coarse_cells[d] < 0 || p.coarse_cells[d] > 64)
      throw InputError("fem.coarse_cells", "each entry must lie in 0..64 (0 = automatic)");
  if (!(p.refine_fraction > 0 && p.refine_fraction <= 1))
    throw InputError("fem.refine_fraction", "must lie in (0, 1]");
  if (p.max_dofs < 1000) throw InputError("fem.max_dofs", "must be at least 1000");
  if (p.solver != "auto" && p.solver != "amg" && p.solver != "gmg")
    throw InputError("fem.solver",
                     "must be \"auto\", \"amg\" or \"gmg\", got \"" + p.solver + "\"");
  if (p.solver == "gmg" && !gmg_applicable(p)) {
    if (p.bonded_platens && p.adaptive)
      throw InputError("fem.solver",
                       "\"gmg\" needs a uniform mesh: set adaptive = false, or use \"amg\" for "
                       "adaptive refinement");
    throw InputError("fem.solver",
                     "\"gmg\" does not support frictionless platens on the full box (the rollers "
                     "pin single DoFs): set octant = true, or use \"amg\"");
  }
}

bool gmg_applicable(const FemParameters& p) {
  const bool uniform = !(p.bonded_platens && p.adaptive);  // frictionless scenes never refine
  return uniform && (p.bonded_platens || p.octant);
}

std::string resolved_solver(const FemParameters& p) {
  if (p.solver == "auto") return gmg_applicable(p) ? "gmg" : "amg";
  return p.solver;
}

FemParameters fem_parameters_from_json(const nlohmann::json& section, std::array<double, 3> box,
                                       double E, double nu, double strain, bool bonded_platens) {
  if (!section.is_object()) throw InputError("fem", "must be an object");
  for (const auto& item : section.items()) {
    if (std::find(known_keys.begin(), known_keys.end(), item.key()) != known_keys.end()) continue;
    const auto nearest = std::min_element(
        known_keys.begin(), known_keys.end(), [&](const std::string& a, const std::string& b) {
          return edit_distance(item.key(), a) < edit_distance(item.key(), b);
        });
    std::string message = "unknown key";
    if (edit_distance(item.key(), *nearest) <= std::max<std::size_t>(2, nearest->size() / 3))
      message += " (did you mean \"" + *nearest + "\"?)";
    throw InputError(key_path(item.key()), message);
  }

  FemParameters p;
  p.box = box;
  p.E = E;
  p.nu = nu;
  p.strain = strain;
  p.bonded_platens = bonded_platens;
  p.degree = static_cast<int>(get_integer(section, "degree", p.degree));
  p.initial_refinement =
      static_cast<int>(get_integer(section, "initial_refinement", p.initial_refinement));
  p.adaptive = get_bool(section, "adaptive", p.adaptive);
  p.tolerance = get_number(section, "tolerance", p.tolerance);
  p.max_cycles = static_cast<int>(get_integer(section, "max_cycles", p.max_cycles));
  p.octant = get_bool(section, "octant", p.octant);
  p.solver_tolerance = get_number(section, "solver_tolerance", p.solver_tolerance);
  p.solver_max_iterations =
      static_cast<int>(get_integer(section, "solver_max_iterations", p.solver_max_iterations));
  if (section.contains("coarse_cells")) {
    const auto& cc = section.at("coarse_cells");
    if (!cc.is_array() || cc.size() != 3)
      throw InputError("fem.coarse_cells", "must be an array of three integers");
    for (int d = 0; d < 3; ++d) {
      if (!cc[d].is_number_integer())
        throw InputError("fem.coarse_cells", "must be an array of three integers");
      p.coarse_cells[d] = cc[d].get<int>();
    }
  }
  p.refine_fraction = get_number(section, "refine_fraction", p.refine_fraction);
  p.max_dofs = get_integer(section, "max_dofs", p.max_dofs);
  p.write_mesh_solution = get_bool(section, "write_mesh_solution", p.write_mesh_solution);
  p.verbose = get_bool(section, "verbose", p.verbose);
  p.amg_smoothed_aggregation =
      get_bool(section, "amg_smoothed_aggregation", p.amg_smoothed_aggregation);
  if (section.contains("solver")) {
    const auto& value = section.at("solver");
    if (!value.is_string())
      throw InputError("fem.solver", "must be \"auto\", \"amg\" or \"gmg\", got " + value.dump());
    p.solver = value.get<std::string>();
  }
  // Range checks on the ranged integers before narrowing could wrap: re-read as long long.
  for (const char* key : {"degree", "initial_refinement", "max_cycles", "solver_max_iterations"})
    if (section.contains(key)) {
      const long long v = get_integer(section, key, 0);
      if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
        throw InputError(key_path(key), "out of range");
    }
  validate(p);
  return p;
}

std::array<double, 3> analytic_frictionless_displacement(const FemParameters& p,
                                                         const std::array<double, 3>& x) {
  const double e = p.strain;
  return {p.nu * e * (x[0] - 0.5 * p.box[0]), p.nu * e * (x[1] - 0.5 * p.box[1]), -e * x[2]};
}

}  // namespace demfem::fem
