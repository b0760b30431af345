// Explicit quasi-static solver of the UCS test: symplectic (semi-implicit) Euler, mass-
// proportional viscous damping tuned to the specimen's fundamental mode, platens driven along a
// smooth displacement ramp and held until the unbalanced force ratio falls below a tolerance.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "dem/ucs_model.h"

namespace demfem::dem {

struct ExplicitOptions {
  double strain = 1e-4;           // imposed compressive strain ε_z (shortening positive)
  double time_step_factor = 0.3;  // dt = factor · critical estimate 2/ω_max (Gershgorin)
  double damping_ratio = 1.0;     // ζ of the fundamental mode: c = 2 ζ ω_0
  double ramp_periods = 1.0;      // ramp duration in fundamental periods 2π/ω_0
  double tolerance = 1e-6;        // unbalanced force ratio that ends the hold phase
  long max_steps = 200000;
  int check_interval = 20;       // steps between convergence and blow-up checks
  double blowup_factor = 100.0;  // |u| > factor · ε · L_max means the run exploded
};

struct DemState {
  std::vector<Vec3> u, v, force;          // per sphere: displacement, velocity, net bond force
  std::vector<Vec3> omega, moment;        // rotational DOFs (empty without rotations)
  std::vector<SymTensor> stress;          // Eqs. 10-11 from the last force evaluation
  std::vector<Vec3> shear_displacement;   // δ_t per bond, in the current tangent plane
  std::vector<Vec3> previous_spring;      // (k_t δ_t) of the previous step (Eq. 18)
  std::vector<double> normal_force;       // per bond, compression positive
  std::vector<Vec3> tangential_force;     // per bond, on sphere i
  std::vector<double> wall_normal_force;  // per wall bond, compression positive
  double platen_travel = 0;  // how far each platen has moved inwards (bottom up, top down), m
  struct BondResult {
    Vec3 force, normal;  // force on sphere i, current unit normal
  };
  std::vector<BondResult> bond_result;          // scratch: per bond, written by the bond pass
  std::vector<std::array<double, 9>> gradient;  // scratch: displacement gradients (strain source)
};

// Checkpoints: the state at the start of a step is all the run needs to continue, bit for bit
// (the load ramp is a function of the step number). `save` is called every `interval` steps
// (0: never) and when `*stop` becomes non-zero (a signal); the run then ends as interrupted.
struct CheckpointHooks {
  long interval = 0;
  std::function<void(const DemState&, long step)> save;
  const volatile int* stop = nullptr;
  const DemState* resume_state = nullptr;  // continue from this state ...
  long resume_step = 0;                    // ... at this step
};

struct ExplicitResult {
  DemState state;
  long steps = 0;
  bool stable = true;
  bool converged = false;      // reached the unbalanced force tolerance
  bool ramp_finished = false;  // the platens reached the imposed strain
  bool interrupted = false;    // stopped by a signal after saving a checkpoint
  long unstable_step = -1;
  std::string instability;  // why the run was declared unstable
  double unbalanced_ratio = 0;
  double time_step = 0, critical_time_step = 0, fundamental_omega = 0, damping = 0;
  double ramp_time = 0;
  double wall_seconds = 0;
  double bond_steps_per_second = 0;
};

// Called every check interval: step, unbalanced ratio, estimated steps left (−1 = unknown).
using ProgressCallback = std::function<void(long, double, long)>;

// Allocates and zeroes a state for the model.
DemState initial_state(const UcsModel& model);

// One force evaluation at the current displacements: bond forces with the lagged stress of the
// previous evaluation (Eqs. 6, 18), then the new sphere stresses (Eqs. 10, 11). `dt` scales the
// tangential displacement increment from the velocities.
// `store_bond_forces` false leaves normal_force and tangential_force as they were (they are
// outputs and the convergence check's input, not state).
void evaluate_bond_forces(const UcsModel& model, DemState& state, double dt,
                          bool store_bond_forces = true);

// previous_spring = k_t δ_t: the kernel recomputes it from δ_t; this fills the stored copy
// (checkpoints, output) from the current δ_t.
void sync_previous_spring(const UcsModel& model, DemState& state);

// Mean net force over the free degrees of freedom / mean bond force: the stopping criterion.
// Serial, in a fixed order, so that the stopping step does not depend on the thread count.
double unbalanced_force_ratio(const UcsModel& model, const DemState& state);

// Gershgorin bound on the highest frequency of the bond network: dt_crit = 2 / ω_max.
double critical_time_step(const UcsModel& model);

// π √(E / ρ_eff) / L_max: the lowest axial / breathing mode of the specimen.
double fundamental_omega(const UcsModel& model);

ExplicitResult run_ucs_explicit(const UcsModel& model, const ExplicitOptions& options,
                                const ProgressCallback& progress = {},
                                const CheckpointHooks& checkpoints = {});

}  // namespace demfem::dem
