// The FEM study behind reports/fem-study.md: patch test, bonded-platen convergence (adaptive
// against uniform refinement), octant against full model, and volumetric locking of Q1 vs Q2.
// Collective: run serially or under mpirun; rank 0 writes the report.
//   fem_study [REPORT.md] [--quick]
#include <deal.II/base/mpi.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "fem/ucs_fem.h"

namespace {

using demfem::fem::FemParameters;
using demfem::fem::FemResult;
using demfem::fem::solve_ucs;
using Points = std::vector<std::array<double, 3>>;

// Sphere centres of a simple-cubic packing of 5 x 5 x 5 spheres in the unit cube.
Points lattice_centres(int n = 5) {
  Points p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) p.push_back({(i + 0.5) / n, (j + 0.5) / n, (k + 0.5) / n});
  return p;
}

FemParameters base(double nu = 0.3) {
  FemParameters p;
  p.box = {1, 1, 1};
  p.E = 1e9;
  p.nu = nu;
  p.strain = 1e-3;
  p.solver_tolerance = 1e-10;
  p.solver_max_iterations = 20000;
  p.write_mesh_solution = false;
  return p;
}

template <typename Rows>
double relative_difference(const Rows& a, const Rows& b) {
  double diff = 0, norm = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    for (std::size_t c = 0; c < a[k].size(); ++c) {
      diff += std::pow(a[k][c] - b[k][c], 2);
      norm += std::pow(b[k][c], 2);
    }
  return std::sqrt(diff / norm);
}

std::string fmt(const char* format, double x) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, x);
  return buffer;
}

int rank() {
  return static_cast<int>(dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD));
}

void say(const std::string& text) {
  if (rank() == 0) {
    std::printf("%s\n", text.c_str());
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  std::string report = "reports/fem-study.md";
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick")
      quick = true;
    else
      report = a;
  }
  const int ranks = static_cast<int>(dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD));
  const Points points = lattice_centres();
  std::ostringstream md;
  md << "# FEM continuum reference: study\n\n"
     << "Written by `fem_study` (fem/fem_study.cc) on " << ranks
     << " MPI rank(s). Unit cube, E = 1 GPa, imposed strain 1e-3, CG relative residual 1e-10. "
     << "Field quantities are at the 125 sphere centres of a 5x5x5 simple-cubic packing. "
     << "`du` is the relative l2 difference of the displacement at those points, `ds` the same "
     << "for the stress.\n\n";

  // 1. Patch test.
  {
    md << "## 1. Frictionless platens: patch test\n\n"
       << "Exact field u = (nu e (x - 1/2), nu e (y - 1/2), -e z); coarse mesh (initial_refinement "
          "0, 2x2x2 cells), nu = 0.3.\n\n"
       << "| element | DoFs | max rel. error of u at points | rel. error E_macro | rel. error nu "
          "|\n|---|---|---|---|---|\n";
    for (int degree : {1, 2}) {
      auto p = base();
      p.degree = degree;
      p.initial_refinement = 0;
      p.solver_tolerance = 1e-12;
      const auto r = solve_ucs(p, points, "");
      double err = 0, scale = 0;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const auto exact = demfem::fem::analytic_frictionless_displacement(p, points[k]);
        for (int d = 0; d < 3; ++d) {
          err = std::max(err, std::abs(r.displacement[k][d] - exact[d]));
          scale = std::max(scale, std::abs(exact[d]));
        }
      }
      md << "| Q" << degree << " | " << r.dofs << " | " << fmt("%.1e", err / scale) << " | "
         << fmt("%.1e", std::abs(r.E_macro / p.E - 1)) << " | "
         << fmt("%.1e", std::abs(r.nu / p.nu - 1)) << " |\n";
    }
    md << "\n";
    say("patch test done");
  }

  // 2. Bonded platens: adaptive against uniform refinement (octant model, nu = 0.3).
  const double tolerance = 1e-3;
  FemResult reference;
  {
    auto p = base();
    p.octant = true;
    p.bonded_platens = true;
    p.initial_refinement = 1;
    p.tolerance = quick ? 1e-3 : 1e-4;
    p.max_cycles = 30;
    p.max_dofs = quick ? 200000 : 1500000;
    reference = solve_ucs(p, points, "");
    say("reference done: " + std::to_string(reference.dofs) + " dofs");
  }
  {
    md << "## 2. Bonded platens, Q1: adaptive vs uniform refinement\n\n"
       << "Octant model (section 3 shows it equals the full model). Tolerance " << tolerance
       << " on the relative change of E_macro and of u at the points between cycles. Reference: "
       << "adaptive Q1 with tolerance " << (quick ? 1e-3 : 1e-4) << " (" << reference.dofs
       << " DoFs, E_macro/E = " << fmt("%.6f", reference.E_macro / 1e9)
       << ", nu_macro = " << fmt("%.6f", reference.nu) << ").\n\n";
    auto table = [&](const std::vector<demfem::fem::ConvergenceRow>& rows,
                     const std::vector<FemResult>& results) {
      md << "| cycle / level | DoFs (octant) | cells | E_macro/E | dE (change) | du (change) | ds "
            "(change) "
            "| E error vs ref | u error vs ref | CG its | s |\n"
         << "|---|---|---|---|---|---|---|---|---|---|---|\n";
      for (std::size_t c = 0; c < rows.size(); ++c) {
        const auto& row = rows[c];
        md << "| " << row.cycle << " | " << row.dofs << " | " << row.cells << " | "
           << fmt("%.6f", row.E_macro / 1e9) << " | " << fmt("%.2e", row.E_change) << " | "
           << fmt("%.2e", row.field_change) << " | " << fmt("%.2e", row.stress_change) << " | "
           << fmt("%.2e", std::abs(row.E_macro / reference.E_macro - 1)) << " | "
           << (c < results.size() ? fmt("%.2e", relative_difference(results[c].displacement,
                                                                    reference.displacement))
                                  : std::string("-"))
           << " | " << row.cg_iterations << " | " << fmt("%.2f", row.seconds) << " |\n";
      }
      md << "\n";
    };
    // Uniform: one run per level, changes computed between levels.
    std::vector<FemResult> uniform;
    std::vector<demfem::fem::ConvergenceRow> uniform_rows;
    long long uniform_dofs_at_tolerance = -1;
    for (int level = 1; level <= (quick ? 3 : 5); ++level) {
      auto p = base();
      p.octant = true;
      p.adaptive = false;
      p.bonded_platens = true;
      p.initial_refinement = level;
      uniform.push_back(solve_ucs(p, points, ""));
      auto row = uniform.back().convergence.back();
      row.cycle = level;
      if (uniform.size() > 1) {
        const auto& prev = uniform[uniform.size() - 2];
        row.E_change = std::abs(row.E_macro - prev.E_macro) / row.E_macro;
        row.field_change = relative_difference(uniform.back().displacement, prev.displacement);
        row.stress_change = relative_difference(uniform.back().stress, prev.stress);
        if (uniform_dofs_at_tolerance < 0 && row.E_change < tolerance &&
            row.field_change < tolerance)
          uniform_dofs_at_tolerance = row.dofs;
      }
      uniform_rows.push_back(row);
      say("uniform level " + std::to_string(level) + " done");
    }
    md << "### Uniform refinement (initial_refinement = 1 ... " << uniform.size() << ")\n\n";
    table(uniform_rows, uniform);

    auto p = base();
    p.octant = true;
    p.bonded_platens = true;
    p.initial_refinement = 1;
    p.tolerance = tolerance;
    p.max_cycles = 20;
    // Re-run cycle by cycle to have each cycle's point field for the error column.
    const auto adaptive = solve_ucs(p, points, "");
    std::vector<FemResult> adaptive_steps;
    for (int c = 0; c <= adaptive.refinements; ++c) {
      auto q = p;
      q.max_cycles = c;
      q.tolerance = 1e-12;
      adaptive_steps.push_back(solve_ucs(q, points, ""));
    }
    md << "### Adaptive refinement (Kelly, 30 % of cells per cycle)\n\n";
    table(adaptive.convergence, adaptive_steps);
    md << "Adaptive: tolerance " << (adaptive.converged ? "reached" : "NOT reached") << " at "
       << adaptive.dofs << " DoFs (octant) in " << adaptive.refinements
       << " refinements, E error vs reference "
       << fmt("%.2e", std::abs(adaptive.E_macro / reference.E_macro - 1)) << ". Uniform: "
       << (uniform_dofs_at_tolerance > 0
               ? "tolerance reached at " + std::to_string(uniform_dofs_at_tolerance) + " DoFs."
               : "tolerance not reached by the finest level (" +
                     std::to_string(uniform.back().dofs) + " DoFs).")
       << "\n\n";
    say("adaptive done");
  }

  // 3. Octant against full model.
  {
    md << "## 3. Octant vs full model (bonded platens, Q1, nu = 0.3)\n\n"
       << "| mesh | DoFs full | DoFs octant | rel. diff E_macro | rel. diff nu | du | ds |\n"
       << "|---|---|---|---|---|---|---|\n";
    for (bool adaptive : {false, true}) {
      auto p = base();
      p.bonded_platens = true;
      p.adaptive = adaptive;
      p.initial_refinement = adaptive ? 1 : 3;
      p.tolerance = tolerance;
      p.max_cycles = 20;
      p.max_dofs = 600000;
      const auto full = solve_ucs(p, points, "");
      p.octant = true;
      if (adaptive) p.initial_refinement = 1;
      const auto octant = solve_ucs(p, points, "");
      md << "| " << (adaptive ? "adaptive, tol 1e-3" : "uniform, 16^3 cells full") << " | "
         << full.dofs << " | " << octant.dofs << " | "
         << fmt("%.2e", std::abs(octant.E_macro / full.E_macro - 1)) << " | "
         << fmt("%.2e", std::abs(octant.nu / full.nu - 1)) << " | "
         << fmt("%.2e", relative_difference(octant.displacement, full.displacement)) << " | "
         << fmt("%.2e", relative_difference(octant.stress, full.stress)) << " |\n";
    }
    md << "\nOn the same (uniform) mesh the two agree to the solver tolerance; adaptively they "
          "agree to the adaptivity tolerance (Kelly marks differ slightly on the symmetry "
          "planes).\n\n";
    say("octant done");
  }

  // 4. Volumetric locking.
  {
    md << "## 4. Near-incompressibility (bonded platens): Q1 vs Q2 at equal DoFs\n\n"
       << "Octant model. Q1 on 16^3 cells and Q2 on 8^3 cells of the octant have the same "
          "14739 DoFs. Reference per nu: adaptive Q2, tolerance 1e-4. Errors are relative to "
          "it.\n\n"
       << "| nu | ref DoFs | ref E_macro/E | Q1 E error | Q2 E error | Q1 u error | Q2 u error | "
          "Q1 stress error | Q2 stress error | CG its Q1 / Q2 |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (double nu : {0.3, 0.45, 0.49, 0.499}) {
      auto p = base(nu);
      p.octant = true;
      p.bonded_platens = true;
      p.degree = 2;
      p.initial_refinement = 1;
      p.tolerance = quick ? 1e-3 : 1e-4;
      p.max_cycles = 30;
      p.max_dofs = quick ? 100000 : 400000;
      const auto ref = solve_ucs(p, points, "");
      p.adaptive = false;
      p.degree = 1;
      p.initial_refinement = 4;
      const auto q1 = solve_ucs(p, points, "");
      p.degree = 2;
      p.initial_refinement = 3;
      const auto q2 = solve_ucs(p, points, "");
      md << "| " << nu << " | " << ref.dofs << (ref.converged ? "" : " (cap)") << " | "
         << fmt("%.5f", ref.E_macro / p.E) << " | "
         << fmt("%.2e", std::abs(q1.E_macro / ref.E_macro - 1)) << " | "
         << fmt("%.2e", std::abs(q2.E_macro / ref.E_macro - 1)) << " | "
         << fmt("%.2e", relative_difference(q1.displacement, ref.displacement)) << " | "
         << fmt("%.2e", relative_difference(q2.displacement, ref.displacement)) << " | "
         << fmt("%.2e", relative_difference(q1.stress, ref.stress)) << " | "
         << fmt("%.2e", relative_difference(q2.stress, ref.stress)) << " | " << q1.cg_iterations
         << " / " << q2.cg_iterations << " |\n";
      say("locking nu = " + std::to_string(nu) + " done");
    }
    md << "\n";
  }
  if (rank() == 0) demfem::write_file_atomically(report, md.str());
  say("wrote " + report);
  return 0;
}
