// The scene's `fem` section: defaults, every key read, and one-line errors that name the key.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/errors.h"
#include "fem/ucs_fem.h"

namespace {

using demfem::fem::fem_parameters_from_json;
using nlohmann::json;

demfem::fem::FemParameters parse(const json& section) {
  return fem_parameters_from_json(section, {0.1, 0.1, 0.2}, 5e9, 0.2, 1e-3, true);
}

std::string error_key(const json& section) {
  try {
    parse(section);
  } catch (const demfem::InputError& e) {
    return e.key + " | " + e.what();
  }
  return "no error";
}

TEST(Parameters, DefaultsAndSceneValues) {
  const auto p = parse(json::object());
  EXPECT_EQ(p.box[2], 0.2);
  EXPECT_EQ(p.E, 5e9);
  EXPECT_EQ(p.nu, 0.2);
  EXPECT_EQ(p.strain, 1e-3);
  EXPECT_TRUE(p.bonded_platens);
  EXPECT_EQ(p.degree, 1);
  EXPECT_EQ(p.initial_refinement, 1);
  EXPECT_TRUE(p.adaptive);
  EXPECT_EQ(p.tolerance, 1e-3);
  EXPECT_EQ(p.max_cycles, 8);
  EXPECT_FALSE(p.octant);
  EXPECT_EQ(p.solver_tolerance, 1e-12);
  EXPECT_EQ(p.solver, "auto");
}

TEST(Parameters, EveryKeyIsRead) {
  const auto p = parse({{"enabled", true},
                        {"degree", 2},
                        {"initial_refinement", 3.0},
                        {"adaptive", false},
                        {"tolerance", 1e-4},
                        {"max_cycles", 4},
                        {"octant", true},
                        {"solver_tolerance", 1e-9},
                        {"solver_max_iterations", 300},
                        {"coarse_cells", {2, 2, 4}},
                        {"refine_fraction", 0.2},
                        {"max_dofs", 100000},
                        {"write_mesh_solution", false},
                        {"verbose", true},
                        {"amg_smoothed_aggregation", true},
                        {"solver", "gmg"}});
  EXPECT_EQ(p.degree, 2);
  EXPECT_EQ(p.initial_refinement, 3);
  EXPECT_FALSE(p.adaptive);
  EXPECT_EQ(p.tolerance, 1e-4);
  EXPECT_EQ(p.max_cycles, 4);
  EXPECT_TRUE(p.octant);
  EXPECT_EQ(p.solver_tolerance, 1e-9);
  EXPECT_EQ(p.solver_max_iterations, 300);
  EXPECT_EQ(p.coarse_cells, (std::array<int, 3>{2, 2, 4}));
  EXPECT_EQ(p.refine_fraction, 0.2);
  EXPECT_EQ(p.max_dofs, 100000);
  EXPECT_FALSE(p.write_mesh_solution);
  EXPECT_TRUE(p.verbose);
  EXPECT_TRUE(p.amg_smoothed_aggregation);
  EXPECT_EQ(p.solver, "gmg");
}

TEST(Parameters, SolverChoice) {
  EXPECT_EQ(parse({{"solver", "amg"}}).solver, "amg");
  EXPECT_EQ(parse({{"solver", "auto"}}).solver, "auto");
  EXPECT_EQ(parse({{"solver", "gmg"}, {"adaptive", false}}).solver, "gmg");
  EXPECT_EQ(error_key({{"solver", "ml"}}).rfind("fem.solver |", 0), 0u);
  EXPECT_EQ(error_key({{"solver", 1}}).rfind("fem.solver |", 0), 0u);
  // Bonded platens refine adaptively by default: no multigrid there.
  const std::string adaptive = error_key({{"solver", "gmg"}});
  EXPECT_EQ(adaptive.rfind("fem.solver |", 0), 0u) << adaptive;
  EXPECT_NE(adaptive.find("adaptive"), std::string::npos) << adaptive;
  EXPECT_EQ(adaptive.find('\n'), std::string::npos);
  // Frictionless full model: the rollers.
  const json gmg = {{"solver", "gmg"}};
  EXPECT_THROW(fem_parameters_from_json(gmg, {1, 1, 1}, 1, 0.3, 1e-3, false), demfem::InputError);
  EXPECT_EQ(fem_parameters_from_json({{"solver", "gmg"}, {"octant", true}}, {1, 1, 1}, 1, 0.3, 1e-3,
                                     false)
                .solver,
            "gmg");
  EXPECT_NE(error_key({{"solvr", "amg"}}).find("did you mean \"solver\""), std::string::npos);
}

TEST(Parameters, MisspelledKeySuggestsTheNearest) {
  const std::string message = error_key({{"tolerence", 1e-3}});
  EXPECT_EQ(message.rfind("fem.tolerence | ", 0), 0u) << message;
  EXPECT_NE(message.find("did you mean \"tolerance\""), std::string::npos) << message;
  EXPECT_NE(error_key({{"initial_refinment", 2}}).find("\"initial_refinement\""),
            std::string::npos);
  // Nothing close: no suggestion.
  EXPECT_EQ(error_key({{"zzzzzzzz", 1}}).find("did you mean"), std::string::npos);
}

TEST(Parameters, BadValuesNameTheKey) {
  EXPECT_EQ(error_key({{"degree", 3}}).rfind("fem.degree |", 0), 0u);
  EXPECT_EQ(error_key({{"degree", 1.5}}).rfind("fem.degree |", 0), 0u);
  EXPECT_EQ(error_key({{"degree", "2"}}).rfind("fem.degree |", 0), 0u);
  EXPECT_EQ(error_key({{"adaptive", 1}}).rfind("fem.adaptive |", 0), 0u);
  EXPECT_EQ(error_key({{"tolerance", 0}}).rfind("fem.tolerance |", 0), 0u);
  EXPECT_EQ(error_key({{"tolerance", 2}}).rfind("fem.tolerance |", 0), 0u);
  EXPECT_EQ(error_key({{"max_cycles", -1}}).rfind("fem.max_cycles |", 0), 0u);
  EXPECT_EQ(error_key({{"initial_refinement", 9}}).rfind("fem.initial_refinement |", 0), 0u);
  EXPECT_EQ(error_key({{"solver_tolerance", 0}}).rfind("fem.solver_tolerance |", 0), 0u);
  EXPECT_EQ(error_key({{"coarse_cells", {2, 2}}}).rfind("fem.coarse_cells |", 0), 0u);
  EXPECT_EQ(error_key({{"refine_fraction", 0}}).rfind("fem.refine_fraction |", 0), 0u);
  EXPECT_EQ(error_key({{"max_dofs", 10}}).rfind("fem.max_dofs |", 0), 0u);
  EXPECT_EQ(error_key({{"degree", 1e30}}).rfind("fem.degree |", 0), 0u);
  EXPECT_EQ(error_key(json::array()).rfind("fem |", 0), 0u);
  // Messages are one line.
  EXPECT_EQ(error_key({{"tolerence", 1}}).find('\n'), std::string::npos);
}

TEST(Parameters, PhysicalInputsAreChecked) {
  EXPECT_THROW(fem_parameters_from_json(json::object(), {1, 1, 1}, 1, 0.5, 1e-3, false),
               demfem::InputError);
  EXPECT_THROW(fem_parameters_from_json(json::object(), {1, 0, 1}, 1, 0.3, 1e-3, false),
               demfem::InputError);
  EXPECT_THROW(fem_parameters_from_json(json::object(), {1, 1, 1}, -1, 0.3, 1e-3, false),
               demfem::InputError);
  EXPECT_THROW(fem_parameters_from_json(json::object(), {1, 1, 1}, 1, 0.3, 0, false),
               demfem::InputError);
}

}  // namespace
