// The deal.II elastodynamic bar behind fem/wave_fem.h: linear elasticity on the box with a lumped
// (row-sum) mass, integrated by the explicit central-difference scheme in its leapfrog form,
//   v^{n+1/2} = v^{n-1/2} - dt M^-1 K u^n,   u^{n+1} = u^n + dt v^{n+1/2},
// with the driven DoFs set to U(t) at every step. Equation numbers (W1..W6) refer to docs/fem.md,
// "The elastodynamic bar". All deal.II code of the wave model lives in this translation unit.
#include <deal.II/base/index_set.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "fem/stop_control.h"
#include "fem/wave_fem.h"

namespace demfem::fem {
namespace {

using namespace dealii;
constexpr int dim = 3;
using Vector = TrilinosWrappers::MPI::Vector;

// Boundary id of the driven face z = 0 in a colorized (subdivided_)hyper_rectangle.
constexpr types::boundary_id driven_face = 4;

// How a DoF moves: by the equation of motion, with the pulse, or not at all.
enum class DofKind : unsigned char { free, driven, fixed };

// The power iteration that estimates lambda_max(M^-1 K) for the stable step (W5). The Rayleigh
// quotient approaches lambda_max from below; with the top of the spectrum clustered its relative
// deficit after k iterations is about 1/(4k), so 300 iterations leave dt within 0.1 %, well inside
// the margin of time_step_factor <= 0.9.
constexpr int power_iterations = 300;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// (W5) the stable step of the central difference: dt_crit = 2 / omega_max.
double critical_time_step(double lambda_max) {
  return 2 / std::sqrt(lambda_max);
}

// A deterministic pseudo-random value from a DoF's position and component, so that the power
// iteration starts from the same vector whatever the partition (and numbering) of the DoFs.
double hash_of(const Point<dim>& x, unsigned int component) {
  const double s = std::sin(12.9898 * x[0] + 78.233 * x[1] + 37.719 * x[2] + 4.1414 * component);
  const double r = 43758.5453 * s;
  return 0.5 + (r - std::floor(r));
}

class WaveBar {
 public:
  explicit WaveBar(const WaveBarParameters& parameters)
      : comm_(MPI_COMM_WORLD),
        p_(parameters),
        component_(parameters.direction == WaveDirection::axial ? 2u : 0u),
        triangulation_(comm_),
        fe_(FE_Q<dim>(parameters.degree), dim),
        dof_handler_(triangulation_),
        mapping_(1) {
    lambda_ = p_.E * p_.nu / ((1 + p_.nu) * (1 - 2 * p_.nu));
    mu_ = p_.E / (2 * (1 + p_.nu));
  }

  WaveBarResult run(const std::string& output_dir);

 private:
  void make_mesh();
  void setup_system();
  void assemble();
  void assemble_station_weights();
  void estimate_stable_time_step();
  void integrate();
  void write_output(const std::string& output_dir);

  MPI_Comm comm_;
  WaveBarParameters p_;
  unsigned int component_;  // the pulse component: 2 (z) axial, 0 (x) transverse
  double lambda_ = 0, mu_ = 0;

  parallel::distributed::Triangulation<dim> triangulation_;
  FESystem<dim> fe_;
  DoFHandler<dim> dof_handler_;
  MappingQ<dim> mapping_;
  IndexSet owned_;
  TrilinosWrappers::SparseMatrix stiffness_;
  Vector mass_;                // lumped: the diagonal
  std::vector<DofKind> kind_;  // per locally owned DoF (local index)
  std::vector<std::vector<std::pair<unsigned int, double>>> station_weights_;  // local index, w

  WaveBarResult result_;
};

void WaveBar::make_mesh() {
  const std::array<int, 3> n = wave_cells_per_axis(p_);
  result_.cells_per_axis = n;
  result_.cell_size = wave_cell_size(p_);
  const std::vector<unsigned int> cells = {static_cast<unsigned int>(n[0]),
                                           static_cast<unsigned int>(n[1]),
                                           static_cast<unsigned int>(n[2])};
  GridGenerator::subdivided_hyper_rectangle(triangulation_, cells, Point<dim>(0, 0, 0),
                                            Point<dim>(p_.box[0], p_.box[1], p_.box[2]),
                                            /*colorize=*/true);
}

// The driven DoFs: the pulse component on z = 0. The fixed ones: in one_dimensional mode the other
// two components of every node. Everything else (free_sides: the driven face's lateral
// components too) follows the equation of motion.
void WaveBar::setup_system() {
  dof_handler_.distribute_dofs(fe_);
  owned_ = dof_handler_.locally_owned_dofs();
  IndexSet relevant;
  DoFTools::extract_locally_relevant_dofs(dof_handler_, relevant);

  ComponentMask pulse_mask(dim, false), other_mask(dim, true);
  pulse_mask.set(component_, true);
  other_mask.set(component_, false);
  const IndexSet driven = DoFTools::extract_boundary_dofs(dof_handler_, pulse_mask, {driven_face});
  const IndexSet others = DoFTools::extract_dofs(dof_handler_, other_mask);
  const bool one_dimensional = p_.constraint == WaveConstraint::one_dimensional;
  kind_.assign(owned_.n_elements(), DofKind::free);
  for (unsigned int i = 0; i < kind_.size(); ++i) {
    const types::global_dof_index dof = owned_.nth_index_in_set(i);
    if (driven.is_element(dof))
      kind_[i] = DofKind::driven;
    else if (one_dimensional && others.is_element(dof))
      kind_[i] = DofKind::fixed;
  }

  // The full stiffness, no constraints condensed: K u then holds the reactions at the imposed DoFs.
  DynamicSparsityPattern sparsity(relevant);
  DoFTools::make_sparsity_pattern(dof_handler_, sparsity);
  SparsityTools::distribute_sparsity_pattern(sparsity, owned_, comm_, relevant);
  stiffness_.reinit(owned_, owned_, sparsity, comm_);
  mass_.reinit(owned_, comm_);
  result_.cells = static_cast<long long>(triangulation_.n_global_active_cells());
  result_.dofs = static_cast<long long>(dof_handler_.n_dofs());
}

// K_ij = integral of lambda div(phi_i) div(phi_j) + 2 mu eps(phi_i) : eps(phi_j); the lumped mass
// M_ii = rho integral of phi_i (W6), the row sum of the consistent mass, positive for Q1 and Q2
// Lagrange elements on boxes. Every cell is the same box, so one cell matrix serves them all.
void WaveBar::assemble() {
  const QGauss<dim> quadrature(fe_.degree + 1);
  FEValues<dim> fe_values(mapping_, fe_, quadrature,
                          update_values | update_gradients | update_JxW_values);
  const unsigned int n = fe_.n_dofs_per_cell(), nq = quadrature.size();
  const FEValuesExtractors::Vector u(0);
  std::vector<SymmetricTensor<2, dim>> eps(n);
  std::vector<double> div(n);
  FullMatrix<double> cell_matrix(n, n);
  ::dealii::Vector<double> cell_mass(n);
  std::vector<types::global_dof_index> dofs(n);
  bool computed = false;
  std::array<double, dim> extent{};
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    bool same = computed;
    for (int d = 0; d < dim; ++d)
      same = same && std::abs(cell->extent_in_direction(d) - extent[d]) <= 1e-10 * extent[d];
    if (!same) {
      for (int d = 0; d < dim; ++d) extent[d] = cell->extent_in_direction(d);
      fe_values.reinit(cell);
      cell_matrix = 0;
      cell_mass = 0;
      for (unsigned int q = 0; q < nq; ++q) {
        for (unsigned int i = 0; i < n; ++i) {
          eps[i] = fe_values[u].symmetric_gradient(i, q);
          div[i] = trace(eps[i]);
        }
        const double w = fe_values.JxW(q);
        for (unsigned int i = 0; i < n; ++i) {
          const unsigned int c = fe_.system_to_component_index(i).first;
          cell_mass(i) += p_.density * fe_values.shape_value_component(i, q, c) * w;
          for (unsigned int j = 0; j <= i; ++j)
            cell_matrix(i, j) += (lambda_ * div[i] * div[j] + 2 * mu_ * (eps[i] * eps[j])) * w;
        }
      }
      for (unsigned int i = 0; i < n; ++i)
        for (unsigned int j = i + 1; j < n; ++j) cell_matrix(i, j) = cell_matrix(j, i);
      computed = true;
    }
    cell->get_dof_indices(dofs);
    stiffness_.add(dofs, cell_matrix);
    mass_.add(dofs, cell_mass);
  }
  stiffness_.compress(VectorOperation::add);
  mass_.compress(VectorOperation::add);
  const double smallest = Utilities::MPI::min(
      mass_.locally_owned_size() > 0 ? *std::min_element(mass_.begin(), mass_.end()) : 1.0, comm_);
  if (!(smallest > 0))
    throw SolverError("FEM wave: the lumped mass has a non-positive entry (" +
                      std::to_string(smallest) + ")");
}

// The cross-section average at z_s is a linear functional of the DoF values: the integral of each
// shape function over the plane z = z_s (Gauss in x, y; exact for the polynomial field) divided by
// Lx Ly. A station on a node plane is taken from the cell above it (below it at z = Lz), so that
// each plane is integrated once.
void WaveBar::assemble_station_weights() {
  const std::size_t ns = p_.station_z.size();
  const double Lz = p_.box[2], tol = 1e-12 * Lz;
  const QGauss<dim - 1> plane(fe_.degree + 1);
  std::vector<Vector> weights(ns, Vector(owned_, comm_));
  std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    const double z0 = cell->vertex(0)[2], z1 = cell->vertex(7)[2];
    const bool top = std::abs(z1 - Lz) <= tol;
    for (std::size_t s = 0; s < ns; ++s) {
      const double z = p_.station_z[s];
      if (!(z >= z0 - tol && (z < z1 - tol || top))) continue;
      const double zeta = std::clamp((z - z0) / (z1 - z0), 0.0, 1.0);
      std::vector<Point<dim>> points;
      std::vector<double> plane_weights;
      for (unsigned int q = 0; q < plane.size(); ++q) {
        points.emplace_back(plane.point(q)[0], plane.point(q)[1], zeta);
        plane_weights.push_back(plane.weight(q));
      }
      const double area = cell->extent_in_direction(0) * cell->extent_in_direction(1);
      const double section = p_.box[0] * p_.box[1];
      cell->get_dof_indices(dofs);
      std::vector<double> values(dofs.size(), 0.0);
      for (unsigned int i = 0; i < dofs.size(); ++i) {
        if (fe_.system_to_component_index(i).first != component_) continue;
        for (unsigned int q = 0; q < points.size(); ++q)
          values[i] += fe_.shape_value(i, points[q]) * plane_weights[q] * area / section;
      }
      weights[s].add(dofs, values);
    }
  }
  station_weights_.assign(ns, {});
  for (std::size_t s = 0; s < ns; ++s) {
    weights[s].compress(VectorOperation::add);
    const double* w = weights[s].begin();
    for (unsigned int i = 0; i < weights[s].locally_owned_size(); ++i)
      if (w[i] != 0) station_weights_[s].emplace_back(i, w[i]);
  }
}

// (W5) lambda_max of M^-1 K on the DoFs that move by the equation of motion, by power iteration
// in the M inner product from a partition-independent start.
void WaveBar::estimate_stable_time_step() {
  Vector x(owned_, comm_), Kx(owned_, comm_);
  {
    const Quadrature<dim> support(fe_.get_unit_support_points());
    FEValues<dim> fe_values(mapping_, fe_, support, update_quadrature_points);
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      fe_values.reinit(cell);
      cell->get_dof_indices(dofs);
      for (unsigned int i = 0; i < dofs.size(); ++i)
        if (owned_.is_element(dofs[i]))
          x[dofs[i]] =
              hash_of(fe_values.quadrature_point(i), fe_.system_to_component_index(i).first);
    }
    x.compress(VectorOperation::insert);
  }
  const unsigned int n = x.locally_owned_size();
  double* xv = x.begin();
  const double* m = mass_.begin();
  for (unsigned int i = 0; i < n; ++i)
    if (kind_[i] != DofKind::free) xv[i] = 0;
  double lambda = 0;
  for (int k = 0; k < power_iterations; ++k) {
    stiffness_.vmult(Kx, x);
    const double* kx = Kx.begin();
    double local[2] = {0, 0};  // x . K x, x . M x
    for (unsigned int i = 0; i < n; ++i) {
      local[0] += xv[i] * kx[i];
      local[1] += xv[i] * m[i] * xv[i];
    }
    double sums[2];
    MPI_Allreduce(local, sums, 2, MPI_DOUBLE, MPI_SUM, comm_);
    lambda = sums[0] / sums[1];
    double local_norm = 0;
    for (unsigned int i = 0; i < n; ++i) {
      xv[i] = kind_[i] == DofKind::free ? kx[i] / m[i] : 0.0;
      local_norm += xv[i] * m[i] * xv[i];
    }
    const double norm = std::sqrt(Utilities::MPI::sum(local_norm, comm_));
    for (unsigned int i = 0; i < n; ++i) xv[i] /= norm;
  }
  result_.stable_time_step = critical_time_step(lambda);
}

// The leapfrog steps (see the top of the file) and the records. At step n the half-step velocity
// v^{n+1/2} is computed first, so that sample n has v^n = (v^{n-1/2} + v^{n+1/2}) / 2, the
// invariant E^n = 1/2 v^{n-1/2} . M v^{n+1/2} + 1/2 u^n . K u^n, and the reaction r^n = M
// (v^{n+1/2} - v^{n-1/2}) / dt + K u^n of the driven DoFs (zero on the free ones). Then E^n - E^0 =
// W^n exactly, with W^n = W^{n-1} + (R^{n-1} + R^n) / 2 (U^n - U^{n-1}) and R the reaction summed
// over the driven face (all its driven DoFs share U).
void WaveBar::integrate() {
  const double target = p_.time_step_factor * result_.stable_time_step;
  long steps_per_sample = 1, samples = 0;
  double dt = 0;
  if (p_.record_interval > 0) {
    steps_per_sample = static_cast<long>(std::ceil(p_.record_interval / target));
    dt = p_.record_interval / static_cast<double>(steps_per_sample);
    samples = static_cast<long>(std::floor(p_.end_time / p_.record_interval * (1 + 1e-12)));
  } else {
    samples = static_cast<long>(std::ceil(p_.end_time / target));
    dt = p_.end_time / static_cast<double>(samples);
  }
  const long steps = samples * steps_per_sample;
  result_.time_step = dt;
  result_.steps = steps;

  Vector u(owned_, comm_), Ku(owned_, comm_), v_minus(owned_, comm_), v_plus(owned_, comm_);
  const unsigned int n = u.locally_owned_size();
  double* uv = u.begin();
  double* vm = v_minus.begin();
  double* vp = v_plus.begin();
  const double* m = mass_.begin();
  const std::size_t ns = station_weights_.size();
  for (auto* series : {&result_.displacement, &result_.velocity}) series->assign(ns, {});
  // The reductions of one step: the driven face's reaction, the energies, the stations.
  constexpr std::size_t first_station = 4;
  std::vector<double> local(first_station + 2 * ns), sums(local.size());
  double work = 0, previous_reaction = 0, previous_U = 0;
  const double start = now();
  long next_progress = std::max(1L, steps / 10);
  for (long step = 0; step <= steps; ++step) {
    if (step % 64 == 0) throw_if_stopped(p_.stop, comm_, "during the time integration");
    const double t = static_cast<double>(step) * dt;
    // Both from integer multiples of dt, so that U_next here is bitwise U at the next step.
    const double U = pulse_displacement(p_.pulse, t);
    const double U_next = pulse_displacement(p_.pulse, static_cast<double>(step + 1) * dt);
    stiffness_.vmult(Ku, u);
    const double* ku = Ku.begin();
    std::fill(local.begin(), local.end(), 0.0);
    double& reaction = local[0];
    double& kinetic = local[1];
    double& elastic = local[2];
    double& leapfrog_kinetic = local[3];
    for (unsigned int i = 0; i < n; ++i) {
      switch (kind_[i]) {
        case DofKind::free:
          vp[i] = vm[i] - dt * ku[i] / m[i];
          break;
        case DofKind::driven:
          vp[i] = (U_next - U) / dt;
          reaction += m[i] * (vp[i] - vm[i]) / dt + ku[i];
          break;
        case DofKind::fixed:
          vp[i] = 0;
          break;
      }
      const double v_mean = 0.5 * (vm[i] + vp[i]);
      kinetic += 0.5 * v_mean * m[i] * v_mean;
      leapfrog_kinetic += 0.5 * vm[i] * m[i] * vp[i];
      elastic += 0.5 * uv[i] * ku[i];
    }
    const bool record = step % steps_per_sample == 0;
    if (record)
      for (std::size_t s = 0; s < ns; ++s)
        for (const auto& [i, w] : station_weights_[s]) {
          local[first_station + s] += w * uv[i];
          local[first_station + ns + s] += w * 0.5 * (vm[i] + vp[i]);
        }
    MPI_Allreduce(local.data(), sums.data(), static_cast<int>(local.size()), MPI_DOUBLE, MPI_SUM,
                  comm_);
    if (step > 0) work += 0.5 * (previous_reaction + sums[0]) * (U - previous_U);
    previous_reaction = sums[0];
    previous_U = U;
    if (record) {
      result_.time.push_back(t);
      result_.kinetic_energy.push_back(sums[1]);
      result_.elastic_energy.push_back(sums[2]);
      result_.boundary_work.push_back(work);
      result_.discrete_energy.push_back(sums[3] + sums[2]);
      for (std::size_t s = 0; s < ns; ++s) {
        result_.displacement[s].push_back(sums[first_station + s]);
        result_.velocity[s].push_back(sums[first_station + ns + s]);
      }
    }
    for (unsigned int i = 0; i < n; ++i) {
      uv[i] = kind_[i] == DofKind::driven ? U_next : uv[i] + dt * vp[i];
      vm[i] = vp[i];
    }
    if (p_.verbose && step == next_progress && Utilities::MPI::this_mpi_process(comm_) == 0) {
      std::printf("fem wave: step %ld of %ld (t = %.4g s), %.1f s\n", step, steps, t,
                  now() - start);
      std::fflush(stdout);
      next_progress += std::max(1L, steps / 10);
    }
  }
}

void WaveBar::write_output(const std::string& dir) {
  if (Utilities::MPI::this_mpi_process(comm_) != 0) return;
  AtomicPath target(dir + "/fem_wave.h5");
  {
    h5::File file(target.temporary(), h5::File::Mode::create_truncate);
    const std::uint64_t ns = p_.station_z.size(), nt = result_.time.size();
    auto flatten = [](const std::vector<std::vector<double>>& rows) {
      std::vector<double> flat;
      for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
      return flat;
    };
    file.write("/time", result_.time, {nt});
    file.write("/stations/z", p_.station_z, {ns});
    file.write("/stations/displacement", flatten(result_.displacement), {ns, nt});
    file.write("/stations/velocity", flatten(result_.velocity), {ns, nt});
    file.write("/energy/kinetic", result_.kinetic_energy, {nt});
    file.write("/energy/elastic", result_.elastic_energy, {nt});
    file.write("/energy/boundary_work", result_.boundary_work, {nt});
    file.write("/energy/discrete", result_.discrete_energy, {nt});
    auto attribute = [&](const char* name, double value) {
      file.write_attribute("/", name, std::vector<double>{value});
    };
    file.write_attribute("/", "box", std::vector<double>(p_.box.begin(), p_.box.end()));
    attribute("E", p_.E);
    attribute("nu", p_.nu);
    attribute("density", p_.density);
    file.write_attribute("/", "direction",
                         p_.direction == WaveDirection::axial ? "axial" : "transverse");
    file.write_attribute(
        "/", "constraint",
        p_.constraint == WaveConstraint::one_dimensional ? "one_dimensional" : "free_sides");
    attribute("pulse_duration", p_.pulse.duration);
    attribute("pulse_peak_velocity", p_.pulse.peak_velocity);
    attribute("end_time", p_.end_time);
    attribute("wave_speed", wave_speed(p_));
    attribute("cell_size", result_.cell_size);
    file.write_attribute(
        "/", "cells_per_axis",
        std::vector<double>(result_.cells_per_axis.begin(), result_.cells_per_axis.end()));
    attribute("degree", p_.degree);
    attribute("cells", static_cast<double>(result_.cells));
    attribute("dofs", static_cast<double>(result_.dofs));
    attribute("steps", static_cast<double>(result_.steps));
    attribute("time_step", result_.time_step);
    attribute("stable_time_step", result_.stable_time_step);
    attribute("time_step_factor", p_.time_step_factor);
    attribute("record_interval", p_.record_interval);
    attribute("n_ranks", result_.n_ranks);
    file.write_attribute("/stations", "averaging",
                         "pulse component integrated over the plane z = z_s, divided by Lx Ly");
    file.write_attribute("/energy", "definitions",
                         "kinetic 1/2 v.Mv (lumped M, v the mean of the half-step velocities); "
                         "elastic 1/2 u.Ku; discrete 1/2 v^{n-1/2}.Mv^{n+1/2} + 1/2 u.Ku, the "
                         "leapfrog invariant, equal to boundary_work to round-off");
  }
  target.commit();
}

WaveBarResult WaveBar::run(const std::string& output_dir) {
  const double start = now();
  result_.n_ranks = static_cast<int>(Utilities::MPI::n_mpi_processes(comm_));
  make_mesh();
  setup_system();
  assemble();
  assemble_station_weights();
  estimate_stable_time_step();
  integrate();
  throw_if_stopped(p_.stop, comm_, "before writing its fields");
  if (!output_dir.empty()) write_output(output_dir);
  MPI_Barrier(comm_);
  result_.wall_seconds = now() - start;
  return result_;
}

}  // namespace

WaveBarResult run_wave_bar(const WaveBarParameters& parameters, const std::string& output_dir) {
  validate(parameters);
  WaveBar bar(parameters);
  return bar.run(output_dir);
}

}  // namespace demfem::fem
