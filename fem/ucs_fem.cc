// The deal.II solver behind fem/ucs_fem.h: linear elasticity on the specimen box (or one octant of
// it) under displacement-controlled uniaxial compression. Tutorial shape (step-40 / step-8): a
// problem class whose run() goes setup -> assemble -> solve -> postprocess, in an adaptive loop.
// All deal.II code of demfem lives in this translation unit and in fem/ucs_gmg.cc, the matrix-free
// multigrid solver (each one costs a minute or more to compile).
#include <Epetra_MultiVector.h>
#include <deal.II/base/index_set.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/mpi_remote_point_evaluation.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/distributed/grid_refinement.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/error_estimator.h>
#include <deal.II/numerics/vector_tools.h>
#include <deal.II/numerics/vector_tools_evaluate.h>
#include <Teuchos_ParameterList.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "fem/stop_control.h"
#include "fem/ucs_fem.h"
#include "fem/ucs_gmg.h"

namespace demfem::fem {
namespace {

using namespace dealii;
constexpr int dim = 3;

// Boundary ids of a colorized (subdivided_)hyper_rectangle: x-, x+, y-, y+, z-, z+.
enum Face : types::boundary_id { x_lo = 0, x_hi = 1, y_lo = 2, y_hi = 3, z_lo = 4, z_hi = 5 };

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A phase timer that is meaningful in parallel: it starts and stops on a barrier, so the time is
// the slowest rank's.
class PhaseTimer {
 public:
  PhaseTimer(MPI_Comm comm, double& sink) : comm_(comm), sink_(sink) {
    MPI_Barrier(comm_);
    start_ = now();
  }
  ~PhaseTimer() {
    MPI_Barrier(comm_);
    sink_ += now() - start_;
  }

 private:
  MPI_Comm comm_;
  double& sink_;
  double start_;
};

// Where the points really are evaluated: with the octant model a point outside the modelled
// octant is reflected into it, and the field is reflected back (u_i -> s_i u_i, grad_ij ->
// s_i s_j grad_ij, plus the z shift that keeps u_z = 0 on the bottom platen).
struct MappedPoint {
  Point<dim> position;
  std::array<int, dim> sign{1, 1, 1};
  std::array<bool, dim> on_plane{false, false, false};  // on an octant symmetry plane
};

class UcsProblem {
 public:
  UcsProblem(const FemParameters& parameters, const std::vector<std::array<double, 3>>& points)
      : comm_(MPI_COMM_WORLD),
        p_(parameters),
        points_(points),
        gmg_(resolved_solver(parameters) == "gmg"),
        // Level DoFs for the multigrid solver only: they cost setup time and memory.
        triangulation_(
            comm_, Triangulation<dim>::none,
            gmg_ ? parallel::distributed::Triangulation<dim>::construct_multigrid_hierarchy
                 : parallel::distributed::Triangulation<dim>::default_setting),
        fe_(FE_Q<dim>(parameters.degree), dim),
        dof_handler_(triangulation_),
        mapping_(1) {
    for (int d = 0; d < dim; ++d) {
      centre_[d] = 0.5 * p_.box[d];
      lo_[d] = p_.octant ? centre_[d] : 0.0;
      hi_[d] = p_.box[d];
    }
    lambda_ = p_.E * p_.nu / ((1 + p_.nu) * (1 - 2 * p_.nu));
    mu_ = p_.E / (2 * (1 + p_.nu));
    for (const auto& x : points_) {
      MappedPoint m;
      for (int d = 0; d < dim; ++d) {
        m.position[d] = x[d];
        m.on_plane[d] = p_.octant && std::abs(x[d] - centre_[d]) <= 1e-12 * p_.box[d];
        if (p_.octant && x[d] < centre_[d]) {
          m.sign[d] = -1;
          m.position[d] = 2 * centre_[d] - x[d];
        }
      }
      mapped_.push_back(m);
    }
  }

  FemResult run(const std::string& output_dir);

 private:
  void make_coarse_mesh();
  void setup_system();
  void constrain_rollers();
  void assemble_system();
  void solve();
  void solve_multigrid();
  void postprocess(ConvergenceRow& row);
  void evaluate_at_points();
  void refine_mesh();
  void write_output(const std::string& output_dir);

  MPI_Comm comm_;
  FemParameters p_;
  std::vector<std::array<double, 3>> points_;
  std::vector<MappedPoint> mapped_;
  // The matrix-free geometric multigrid solver (fem/ucs_gmg.h), else AMG on the assembled matrix.
  bool gmg_ = false;
  Point<dim> centre_, lo_, hi_;
  double lambda_ = 0, mu_ = 0;

  parallel::distributed::Triangulation<dim> triangulation_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_handler_;
  MappingQ<dim> mapping_;
  IndexSet owned_, relevant_;
  AffineConstraints<double> constraints_;
  TrilinosWrappers::SparseMatrix matrix_;
  TrilinosWrappers::MPI::Vector rhs_, solution_, ghosted_;
  std::unique_ptr<gmg::Solver> multigrid_;

  FemResult result_;
};

void UcsProblem::make_coarse_mesh() {
  // Automatic coarse mesh: near-cubic cells, 2 on the shortest axis of the full box. Full models
  // get even counts so that the centre axis carries vertices (the rollers sit there); the octant
  // then gets half as many, and its meshes are exactly the full model's restricted to it.
  std::vector<unsigned int> cells(dim);
  const double shortest = *std::min_element(p_.box.begin(), p_.box.end());
  for (int d = 0; d < dim; ++d) {
    int n = p_.coarse_cells[d];
    if (n == 0) {
      n = std::max(1, static_cast<int>(std::lround(p_.box[d] / shortest)));
      if (!p_.octant) n *= 2;
    }
    cells[d] = static_cast<unsigned int>(n);
  }
  if (!p_.octant && !p_.bonded_platens && p_.initial_refinement == 0 &&
      (cells[0] % 2 != 0 || cells[1] % 2 != 0))
    throw InputError("fem.coarse_cells",
                     "the x and y counts must be even (or initial_refinement >= 1): the rollers "
                     "need mesh vertices on the centre axis");
  GridGenerator::subdivided_hyper_rectangle(triangulation_, cells, lo_, hi_, /*colorize=*/true);
  triangulation_.refine_global(static_cast<unsigned int>(p_.initial_refinement));
}

// Frictionless platens leave x, y translation and rotation about z free. Remove them with three
// point constraints that the exact field satisfies (so nothing is over-constrained): on the
// bottom platen, u_x = u_y = 0 at the centre (Lx/2, Ly/2, 0) and u_x = 0 at the edge midpoint
// (Lx/2, Ly, 0). The fixed axis is then the box's centre axis x = Lx/2, y = Ly/2.
void UcsProblem::constrain_rollers() {
  const Point<dim> centre(centre_[0], centre_[1], 0.0);
  const Point<dim> edge(centre_[0], p_.box[1], 0.0);
  const double tol = 1e-9 * std::max({p_.box[0], p_.box[1], p_.box[2]});
  int found_centre = 0, found_edge = 0;
  auto fix = [&](types::global_dof_index dof) {
    if (constraints_.can_store_line(dof) && !constraints_.is_constrained(dof))
      constraints_.add_line(dof);  // homogeneous: u = 0
  };
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    if (cell->is_artificial()) continue;
    for (const unsigned int v : cell->vertex_indices()) {
      if (cell->vertex(v).distance(centre) < tol) {
        fix(cell->vertex_dof_index(v, 0));
        fix(cell->vertex_dof_index(v, 1));
        found_centre = 1;
      } else if (cell->vertex(v).distance(edge) < tol) {
        fix(cell->vertex_dof_index(v, 0));
        found_edge = 1;
      }
    }
  }
  if (Utilities::MPI::max(found_centre, comm_) == 0 || Utilities::MPI::max(found_edge, comm_) == 0)
    throw InputError("fem.coarse_cells",
                     "the mesh has no vertex on the centre axis for the rollers");
}

void UcsProblem::setup_system() {
  PhaseTimer timer(comm_, result_.setup_seconds);
  dof_handler_.distribute_dofs(fe_);
  owned_ = dof_handler_.locally_owned_dofs();
  DoFTools::extract_locally_relevant_dofs(dof_handler_, relevant_);

  constraints_.clear();
  constraints_.reinit(relevant_);
  DoFTools::make_hanging_node_constraints(dof_handler_, constraints_);

  const FEValuesExtractors::Scalar ux(0), uy(1), uz(2);
  const ComponentMask z_only = fe_.component_mask(uz);
  const ComponentMask platen_mask = p_.bonded_platens ? ComponentMask(dim, true) : z_only;
  const double e = p_.strain;
  auto constant = [](double x, double y, double z) {
    return Functions::ConstantFunction<dim>(std::vector<double>{x, y, z});
  };
  // Top platen: moved down by e Lz; x, y held (bonded) or free (frictionless).
  VectorTools::interpolate_boundary_values(
      mapping_, dof_handler_, z_hi, constant(0, 0, -e * p_.box[2]), constraints_, platen_mask);
  if (p_.octant) {
    // Symmetry planes: zero normal displacement, tangential free. The mid-height plane sits at
    // u_z = -e Lz/2 so that the reflected field has u_z = 0 on the bottom platen.
    VectorTools::interpolate_boundary_values(mapping_, dof_handler_, x_lo, constant(0, 0, 0),
                                             constraints_, fe_.component_mask(ux));
    VectorTools::interpolate_boundary_values(mapping_, dof_handler_, y_lo, constant(0, 0, 0),
                                             constraints_, fe_.component_mask(uy));
    VectorTools::interpolate_boundary_values(mapping_, dof_handler_, z_lo,
                                             constant(0, 0, -e * centre_[2]), constraints_, z_only);
  } else {
    VectorTools::interpolate_boundary_values(mapping_, dof_handler_, z_lo, constant(0, 0, 0),
                                             constraints_, platen_mask);
    if (!p_.bonded_platens) constrain_rollers();
  }
  constraints_.close();

  if (gmg_) {
    // No matrix: the operator is applied cell by cell. Its setup (MatrixFree) replaces the
    // sparsity pattern and the matrix allocation.
    dof_handler_.distribute_mg_dofs();
    gmg::Settings settings;
    settings.comm = comm_;
    settings.degree = p_.degree;
    settings.lambda = lambda_;
    settings.mu = mu_;
    settings.tolerance = p_.solver_tolerance;
    settings.max_iterations = p_.solver_max_iterations;
    settings.stop = p_.stop;
    settings.on_cg_iteration = p_.on_cg_iteration;
    // The Dirichlet DoFs of the constraints above (the correction problem's are homogeneous).
    const std::array<bool, dim> platen = {p_.bonded_platens, p_.bonded_platens, true};
    settings.boundaries.push_back({z_hi, platen});
    if (p_.octant) {
      settings.boundaries.push_back({x_lo, {true, false, false}});
      settings.boundaries.push_back({y_lo, {false, true, false}});
      settings.boundaries.push_back({z_lo, {false, false, true}});
    } else {
      settings.boundaries.push_back({z_lo, platen});
    }
    multigrid_ = gmg::make_solver(settings);
    multigrid_->setup(dof_handler_, mapping_, constraints_);
    solution_.reinit(owned_, comm_);
    ghosted_.reinit(owned_, relevant_, comm_);
    return;
  }

  // deal.II's own sparsity pattern, then one hand-over to Epetra (step-40): inserting into an
  // Epetra graph entry by entry is the slower path.
  DynamicSparsityPattern sparsity(relevant_);
  DoFTools::make_sparsity_pattern(dof_handler_, sparsity, constraints_, false);
  SparsityTools::distribute_sparsity_pattern(sparsity, owned_, comm_, relevant_);
  matrix_.reinit(owned_, owned_, sparsity, comm_);
  rhs_.reinit(owned_, comm_);
  solution_.reinit(owned_, comm_);
  ghosted_.reinit(owned_, relevant_, comm_);
}

void UcsProblem::assemble_system() {
  PhaseTimer timer(comm_, result_.assembly_seconds);
  if (gmg_) {
    multigrid_->assemble_rhs();  // -A u_D: the lifting of the platen displacement
    return;
  }
  const QGauss<dim> quadrature(fe_.degree + 1);
  FEValues<dim> fe_values(mapping_, fe_, quadrature, update_gradients | update_JxW_values);
  const unsigned int n = fe_.n_dofs_per_cell(), nq = quadrature.size();
  Vector<double> cell_rhs(n);  // no body force: the load comes from the platen constraints
  std::vector<types::global_dof_index> dofs(n);
  std::vector<SymmetricTensor<2, dim>> eps(n);
  std::vector<double> div(n);
  const FEValuesExtractors::Vector u(0);

  // All coarse cells are the same axis-aligned cuboid, so every cell of one refinement level has
  // the same stiffness matrix: compute it once per level (checked against the cell's extents)
  // and the assembly is the scatter into the global matrix alone.
  struct Cached {
    std::array<double, dim> extent;
    FullMatrix<double> matrix;
  };
  std::map<unsigned int, Cached> cache;
  auto compute = [&](const DoFHandler<dim>::active_cell_iterator& cell, FullMatrix<double>& m) {
    fe_values.reinit(cell);
    m.reinit(n, n);
    for (unsigned int q = 0; q < nq; ++q) {
      for (unsigned int i = 0; i < n; ++i) {
        eps[i] = fe_values[u].symmetric_gradient(i, q);
        div[i] = trace(eps[i]);
      }
      const double w = fe_values.JxW(q);
      for (unsigned int i = 0; i < n; ++i)
        for (unsigned int j = 0; j <= i; ++j)
          m(i, j) += (lambda_ * div[i] * div[j] + 2 * mu_ * (eps[i] * eps[j])) * w;
    }
    for (unsigned int i = 0; i < n; ++i)
      for (unsigned int j = i + 1; j < n; ++j) m(i, j) = m(j, i);
  };
  FullMatrix<double> odd_cell;
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    std::array<double, dim> extent;
    for (int d = 0; d < dim; ++d) extent[d] = cell->extent_in_direction(d);
    auto it = cache.find(cell->level());
    if (it == cache.end()) {
      it = cache.emplace(cell->level(), Cached{extent, FullMatrix<double>()}).first;
      compute(cell, it->second.matrix);
    }
    const FullMatrix<double>* cell_matrix = &it->second.matrix;
    for (int d = 0; d < dim; ++d)
      if (std::abs(extent[d] - it->second.extent[d]) > 1e-10 * it->second.extent[d]) {
        compute(cell, odd_cell);  // not the level's shape (cannot happen with our meshes)
        cell_matrix = &odd_cell;
        break;
      }
    cell->get_dof_indices(dofs);
    constraints_.distribute_local_to_global(*cell_matrix, cell_rhs, dofs, matrix_, rhs_);
  }
  matrix_.compress(VectorOperation::add);
  rhs_.compress(VectorOperation::add);
}

void UcsProblem::solve_multigrid() {
  PhaseTimer timer(comm_, result_.solve_seconds);
  const gmg::SolveReport report = multigrid_->solve(solution_);
  result_.amg_setup_seconds += report.mg_setup_seconds;
  result_.cg_iterations = report.iterations;
  result_.cg_residual = report.residual;
  multigrid_.reset();                  // the level operators are large; the active DoFHandler stays
  constraints_.distribute(solution_);  // the platen values, and hanging nodes (none here)
  ghosted_ = solution_;
}

void UcsProblem::solve() {
  if (gmg_) {
    solve_multigrid();
    return;
  }
  PhaseTimer timer(comm_, result_.solve_seconds);
  const double amg_start = now();
  // ML smoothed aggregation with the six rigid-body modes as its near null space (the three
  // translations alone leave rotations to the smoother: a third more CG iterations).
  TrilinosWrappers::PreconditionAMG::AdditionalData amg_data;
  amg_data.elliptic = true;
  amg_data.higher_order_elements = fe_.degree > 1;
  amg_data.smoother_sweeps = 2;
  amg_data.aggregation_threshold = 0.02;

  DoFTools::extract_constant_modes(dof_handler_, ComponentMask(dim, true), amg_data.constant_modes);
  Teuchos::ParameterList ml_list;
  std::unique_ptr<Epetra_MultiVector> translations;
  amg_data.set_parameters(ml_list, translations, matrix_);

  const Epetra_Map& map = matrix_.trilinos_matrix().DomainMap();
  Epetra_MultiVector modes(map, 6, true);
  {
    const Quadrature<dim> support(fe_.get_unit_support_points());
    FEValues<dim> fe_values(mapping_, fe_, support, update_quadrature_points);
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      fe_values.reinit(cell);
      cell->get_dof_indices(dofs);
      for (unsigned int i = 0; i < dofs.size(); ++i) {
        const int lid = map.LID(static_cast<int>(dofs[i]));
        if (lid < 0) continue;  // owned by a neighbour
        const unsigned int c = fe_.system_to_component_index(i).first;
        const Tensor<1, dim> x = fe_values.quadrature_point(i) - centre_;  // centred: better scaled
        modes[c][lid] = 1.0;
        // Rotations about x, y, z: u = omega x (x - centre).
        const double rot[3][3] = {{0, -x[2], x[1]}, {x[2], 0, -x[0]}, {-x[1], x[0], 0}};
        for (int r = 0; r < 3; ++r) modes[3 + r][lid] = rot[r][c];
      }
    }
  }
  ml_list.set("null space: type", "pre-computed");
  ml_list.set("null space: dimension", modes.NumVectors());
  ml_list.set("null space: vectors", modes.Values());
  // Plain (unsmoothed) aggregation by default: measured here (107k and 986k Q1 DoFs) it builds
  // the hierarchy 3-8x faster than smoothed aggregation, whose six-mode coarse operators are
  // dense (330 entries a row), for about twice the CG iterations: 2-3x less solve time overall.
  if (!p_.amg_smoothed_aggregation) ml_list.set("aggregation: damping factor", 0.0);
  TrilinosWrappers::PreconditionAMG amg;
  amg.initialize(matrix_, ml_list);
  result_.amg_setup_seconds += now() - amg_start;

  const double rhs_norm = rhs_.l2_norm();
  StoppableControl control(static_cast<unsigned int>(p_.solver_max_iterations),
                           p_.solver_tolerance * rhs_norm, p_.stop, comm_, p_.on_cg_iteration);
  SolverCG<TrilinosWrappers::MPI::Vector> cg(control);
  solution_ = 0;
  try {
    cg.solve(matrix_, solution_, rhs_, amg);
  } catch (const SolverControl::NoConvergence& e) {
    std::ostringstream message;
    message << "FEM: CG did not converge in " << e.last_step << " iterations: relative residual "
            << e.last_residual / rhs_norm << " > solver_tolerance " << p_.solver_tolerance;
    throw SolverError(message.str());
  }
  result_.cg_iterations = static_cast<int>(control.last_step());
  result_.cg_residual = control.last_value() / rhs_norm;
  constraints_.distribute(solution_);
  ghosted_ = solution_;
}

// Macro response. E_macro from the strain energy: with no body force and every support either
// fixed or moved rigidly by the platen, U = F delta / 2 exactly in the discrete problem, so
// E = F / (A e) = 2 U / (e^2 V) (V the modelled volume; the octant's relative platen travel and
// section are both halved, and its volume is an eighth). This equals the nodal reaction force and
// converges at the energy rate, unlike the traction integral at the singular platen edges.
// nu from the mean lateral displacement of the side faces.
void UcsProblem::postprocess(ConvergenceRow& row) {
  const QGauss<dim> quadrature(fe_.degree + 1);
  const QGauss<dim - 1> face_quadrature(fe_.degree + 1);
  FEValues<dim> fe_values(mapping_, fe_, quadrature, update_gradients | update_JxW_values);
  FEFaceValues<dim> face_values(mapping_, fe_, face_quadrature, update_values | update_JxW_values);
  const FEValuesExtractors::Vector u(0);
  std::vector<SymmetricTensor<2, dim>> eps(quadrature.size());
  std::vector<Tensor<1, dim>> face_u(face_quadrature.size());
  // energy, then integral of u_d and area on faces x-, x+, y-, y+
  std::vector<double> sums(9, 0.0);
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fe_values.reinit(cell);
    fe_values[u].get_function_symmetric_gradients(ghosted_, eps);
    for (unsigned int q = 0; q < quadrature.size(); ++q)
      sums[0] += 0.5 * (lambda_ * trace(eps[q]) * trace(eps[q]) + 2 * mu_ * (eps[q] * eps[q])) *
                 fe_values.JxW(q);
    for (const auto& face : cell->face_iterators()) {
      if (!face->at_boundary() || face->boundary_id() > y_hi) continue;
      face_values.reinit(cell, face);
      face_values[u].get_function_values(ghosted_, face_u);
      const unsigned int id = face->boundary_id(), component = id / 2;
      for (unsigned int q = 0; q < face_quadrature.size(); ++q) {
        sums[1 + 2 * id] += face_u[q][component] * face_values.JxW(q);
        sums[2 + 2 * id] += face_values.JxW(q);
      }
    }
  }
  Utilities::MPI::sum(sums, comm_, sums);
  double volume = 1;
  for (int d = 0; d < dim; ++d) volume *= hi_[d] - lo_[d];
  const double e = p_.strain;
  row.E_macro = 2 * sums[0] / (e * e * volume);
  const double strain_x = (sums[3] / sums[4] - sums[1] / sums[2]) / (hi_[0] - lo_[0]);
  const double strain_y = (sums[7] / sums[8] - sums[5] / sums[6]) / (hi_[1] - lo_[1]);
  row.nu = 0.5 * (strain_x + strain_y) / e;
}

void UcsProblem::evaluate_at_points() {
  const std::size_t n = mapped_.size();
  result_.displacement.assign(n, {0, 0, 0});
  result_.strain.assign(n, {});
  result_.stress.assign(n, {});
  if (n == 0) return;
  std::vector<Point<dim>> positions(n);
  for (std::size_t i = 0; i < n; ++i) positions[i] = mapped_[i].position;
  // Every rank asks for every point: each gets the full result, values found on other ranks
  // included (points on cell faces get the average of the adjacent cells).
  Utilities::MPI::RemotePointEvaluation<dim> cache(1e-8);
  cache.reinit(positions, triangulation_, mapping_);
  if (!cache.all_points_found()) {
    const auto& ptr = cache.get_point_ptrs();
    std::size_t missing = 0;
    while (missing < n && ptr[missing + 1] > ptr[missing]) ++missing;
    std::ostringstream message;
    message << "FEM: point " << missing << " (" << points_[missing][0] << ", "
            << points_[missing][1] << ", " << points_[missing][2] << ") lies outside the box";
    throw FileError(message.str());
  }
  const auto values = VectorTools::point_values<dim>(cache, dof_handler_, ghosted_);
  const auto gradients = VectorTools::point_gradients<dim>(cache, dof_handler_, ghosted_);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& s = mapped_[k].sign;
    for (int i = 0; i < dim; ++i) {
      result_.displacement[k][i] = s[i] * values[k][i];
      if (i == 2 && s[2] < 0) result_.displacement[k][i] -= p_.strain * p_.box[2];
    }
    Tensor<2, dim> grad;
    for (int i = 0; i < dim; ++i)
      for (int j = 0; j < dim; ++j) grad[i][j] = s[i] * s[j] * gradients[k][i][j];
    // A point on a symmetry plane is seen from the octant's side only, where the full model
    // averages the two mirror cells: the shear components across the plane cancel there.
    for (int i = 0; i < dim; ++i)
      for (int j = 0; j < dim; ++j)
        if (i != j && (mapped_[k].on_plane[i] || mapped_[k].on_plane[j])) grad[i][j] = 0;
    const SymmetricTensor<2, dim> eps = symmetrize(grad);
    const SymmetricTensor<2, dim> sigma =
        lambda_ * trace(eps) * unit_symmetric_tensor<dim>() + 2 * mu_ * eps;
    for (int i = 0; i < dim; ++i)
      for (int j = 0; j < dim; ++j) {
        result_.strain[k][3 * i + j] = eps[i][j];
        result_.stress[k][3 * i + j] = sigma[i][j];
      }
  }
}

void UcsProblem::refine_mesh() {
  Vector<float> indicators(triangulation_.n_active_cells());
  KellyErrorEstimator<dim>::estimate(mapping_, dof_handler_, QGauss<dim - 1>(fe_.degree + 1), {},
                                     ghosted_, indicators);
  parallel::distributed::GridRefinement::refine_and_coarsen_fixed_number(triangulation_, indicators,
                                                                         p_.refine_fraction, 0.0);
  triangulation_.execute_coarsening_and_refinement();
}

// The point fields (fem.h5, rank 0, serial HDF5 calls) and the mesh solution (parallel HDF5 +
// XDMF), each written under a temporary name and renamed when complete.
void UcsProblem::write_output(const std::string& dir) {
  PhaseTimer timer(comm_, result_.output_seconds);
  const unsigned int rank = Utilities::MPI::this_mpi_process(comm_);
  if (rank == 0) {
    AtomicPath target(dir + "/fem.h5");
    {
      h5::File file(target.temporary(), h5::File::Mode::create_truncate);
      const std::uint64_t n = points_.size();
      auto flatten = [](const auto& rows) {
        std::vector<double> flat;
        for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
        return flat;
      };
      file.write("/points/position", flatten(points_), {n, 3});
      file.write("/points/displacement", flatten(result_.displacement), {n, 3});
      file.write("/points/strain", flatten(result_.strain), {n, 9});
      file.write("/points/stress", flatten(result_.stress), {n, 9});
      file.write_attribute("/", "E_macro", std::vector<double>{result_.E_macro});
      file.write_attribute("/", "nu", std::vector<double>{result_.nu});
      file.write_attribute("/", "dofs", std::vector<double>{static_cast<double>(result_.dofs)});
      file.write_attribute("/", "cells", std::vector<double>{static_cast<double>(result_.cells)});
      file.write_attribute("/", "degree", std::vector<double>{static_cast<double>(p_.degree)});
      file.write_attribute("/", "platens", p_.bonded_platens ? "bonded" : "frictionless");
    }
    target.commit();
  }
  if (!p_.write_mesh_solution) return;

  DataOut<dim> data_out;
  data_out.attach_dof_handler(dof_handler_);
  data_out.add_data_vector(ghosted_, std::vector<std::string>(dim, "displacement"),
                           DataOut<dim>::type_dof_data,
                           std::vector<DataComponentInterpretation::DataComponentInterpretation>(
                               dim, DataComponentInterpretation::component_is_part_of_vector));
  Vector<float> subdomain(triangulation_.n_active_cells());
  subdomain = static_cast<float>(triangulation_.locally_owned_subdomain());
  data_out.add_data_vector(subdomain, "subdomain");
  data_out.build_patches(mapping_, fe_.degree);
  DataOutBase::DataOutFilter filter(DataOutBase::DataOutFilterFlags(true, true));
  data_out.write_filtered_data(filter);

  // The temporary names are rank 0's (its pid); every rank writes the same parallel file.
  std::unique_ptr<AtomicPath> h5_target, xdmf_target;
  std::string names[2];
  if (rank == 0) {
    h5_target = std::make_unique<AtomicPath>(dir + "/fem_mesh.h5");
    xdmf_target = std::make_unique<AtomicPath>(dir + "/fem_mesh.xdmf");
    names[0] = h5_target->temporary();
    names[1] = xdmf_target->temporary();
  }
  for (auto& name : names) name = Utilities::MPI::broadcast(comm_, name, 0);
  data_out.write_hdf5_parallel(filter, names[0], comm_);
  const auto entry = data_out.create_xdmf_entry(filter, "fem_mesh.h5", 0.0, comm_);
  data_out.write_xdmf_file({entry}, names[1], comm_);
  MPI_Barrier(comm_);
  if (rank == 0) {
    h5_target->commit();
    xdmf_target->commit();
  }
}

FemResult UcsProblem::run(const std::string& output_dir) {
  const double start = now();
  result_.n_ranks = static_cast<int>(Utilities::MPI::n_mpi_processes(comm_));
  result_.solver = gmg_ ? "gmg" : "amg";
  {
    PhaseTimer timer(comm_, result_.setup_seconds);
    make_coarse_mesh();
  }
  // A homogeneous scene with frictionless platens has a uniform exact field that every mesh
  // reproduces (patch test): one solve on the coarse mesh, no adaptivity.
  const bool refine = p_.bonded_platens && p_.adaptive;
  std::vector<std::array<double, 3>> previous_u;
  std::vector<std::array<double, 9>> previous_stress;
  for (int cycle = 0;; ++cycle) {
    const double cycle_start = now();
    throw_if_stopped(p_.stop, comm_, "between refinement cycles");
    if (cycle > 0) {
      PhaseTimer timer(comm_, result_.setup_seconds);
      refine_mesh();
    }
    setup_system();
    assemble_system();
    solve();
    ConvergenceRow row;
    row.cycle = cycle;
    row.dofs = static_cast<long long>(dof_handler_.n_dofs());
    row.cells = static_cast<long long>(triangulation_.n_global_active_cells());
    {
      PhaseTimer timer(comm_, result_.postprocess_seconds);
      postprocess(row);
    }
    {
      PhaseTimer timer(comm_, result_.evaluation_seconds);
      evaluate_at_points();
    }
    row.cg_iterations = result_.cg_iterations;
    if (cycle > 0) {
      const double E_old = result_.convergence.back().E_macro;
      row.E_change = std::abs(row.E_macro - E_old) / std::abs(row.E_macro);
      auto relative_change = [](const auto& now_rows, const auto& old_rows) {
        double diff = 0, norm = 0;
        for (std::size_t k = 0; k < now_rows.size(); ++k)
          for (std::size_t c = 0; c < now_rows[k].size(); ++c) {
            diff += std::pow(now_rows[k][c] - old_rows[k][c], 2);
            norm += std::pow(now_rows[k][c], 2);
          }
        return norm > 0 ? std::sqrt(diff / norm) : 0.0;
      };
      row.field_change = relative_change(result_.displacement, previous_u);
      row.stress_change = relative_change(result_.stress, previous_stress);
    }
    MPI_Barrier(comm_);
    row.seconds = now() - cycle_start;
    result_.convergence.push_back(row);
    result_.E_macro = row.E_macro;
    result_.nu = row.nu;
    result_.dofs = row.dofs;
    result_.cells = row.cells;
    result_.refinements = cycle;
    if (p_.verbose && Utilities::MPI::this_mpi_process(comm_) == 0)
      std::printf(
          "fem cycle %d: %lld dofs, %lld cells, E_macro %.10g, nu %.10g, dE %.3g, du %.3g, "
          "CG %d, %.2f s\n",
          cycle, row.dofs, row.cells, row.E_macro, row.nu, row.E_change, row.field_change,
          row.cg_iterations, row.seconds);
    if (!refine) {
      result_.converged = !p_.bonded_platens;
      break;
    }
    if (cycle > 0 && row.E_change < p_.tolerance && row.field_change < p_.tolerance) {
      result_.converged = true;
      break;
    }
    // Each cycle refines refine_fraction of the cells into 8: stop before overshooting max_dofs.
    const double next_dofs = row.dofs * (1 + 7 * p_.refine_fraction);
    if (cycle >= p_.max_cycles || next_dofs > static_cast<double>(p_.max_dofs)) break;
    previous_u = result_.displacement;
    previous_stress = result_.stress;
  }
  throw_if_stopped(p_.stop, comm_, "before writing its fields");
  if (!output_dir.empty()) write_output(output_dir);
  MPI_Barrier(comm_);
  result_.wall_seconds = now() - start;
  return result_;
}

}  // namespace

FemResult solve_ucs(const FemParameters& parameters,
                    const std::vector<std::array<double, 3>>& points,
                    const std::string& output_dir) {
  validate(parameters);
  UcsProblem problem(parameters, points);
  return problem.run(output_dir);
}

}  // namespace demfem::fem
