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

// How the time step is estimated: `gershgorin`, 2/ω_max from the bond network (docs/dem.md);
// `kratos`, the authors' per-sphere 0.34 √(m / (E π R)), halved with rotations
// (docs/kratos-reading.md §13). dt = time_step_factor · estimate either way.
enum class TimeStepRule { gershgorin, kratos };

struct ExplicitOptions {
  double strain = 1e-4;           // imposed compressive strain ε_z (shortening positive)
  double time_step_factor = 0.3;  // dt = factor · the estimate of `time_step_rule`
  TimeStepRule time_step_rule = TimeStepRule::gershgorin;
  double damping_ratio = 1.0;  // ζ of the fundamental mode: c = 2 ζ ω_0
  // D of the authors' non-viscous (Cundall) damping: each component of the net force and
  // moment becomes F (1 − D sign(F v)) (docs/kratos-reading.md §12). 0: none.
  double global_damping = 0.0;
  double ramp_periods = 1.0;  // ramp duration in fundamental periods 2π/ω_0
  double tolerance = 1e-6;    // unbalanced force ratio that ends the hold phase
  long max_steps = 200000;
  int check_interval = 20;       // steps between convergence and blow-up checks
  double blowup_factor = 100.0;  // |u| > factor · ε · L_max means the run exploded
  // Keep the last checked state whose largest |u| was within twice the imposed ε L_max (the
  // reference of a stability analysis, dem/stability.h). Costs a copy of the state per check.
  bool keep_reference_state = false;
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
  std::vector<Vec3> damping_force;              // scratch: per bond, the dashpot's force on i
  std::vector<Vec3> bond_moment;                // scratch: per bond, the springs' moment on i
  std::vector<Vec3> bond_rotation;              // per bond: ω_j − ω_i accumulated (springs)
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
  // At every check: the step, the largest |u| (1-norm of a sphere's displacement) and the
  // unbalanced force ratio (0 on the check that found a blow-up). A growing mode shows here as a
  // straight line of log |u| against the step (docs/dem.md, "Stability").
  struct Check {
    long step;
    double max_displacement, unbalanced_ratio;
  };
  std::vector<Check> history;
  DemState reference_state;  // with keep_reference_state (empty otherwise)
  long reference_step = -1;
};

// One explicit step of the UCS test: the time step, the damping and the platen ramp of the run,
// and the update (forces, velocities, positions). The run loop and the stability analysis
// (dem/stability.h) step through the same object.
class ExplicitStepper {
 public:
  // `whole`: the specimen the time step, the fundamental mode and the ramp are taken from, when
  // `model` is one rank's part of it (dem/partition.h); null: `model` itself.
  ExplicitStepper(const UcsModel& model, const ExplicitOptions& options,
                  const UcsModel* whole = nullptr);
  // Forces at the state, then v and u (and ω) one step on, the platens at `platen_velocity`.
  void step(DemState& state, double platen_velocity, bool store_bond_forces) const;
  // The platens' velocity during step `step` (the quintic ramp, then 0).
  double platen_velocity(long step) const;
  double time_step() const { return time_step_; }
  double critical_time_step() const { return critical_time_step_; }
  double fundamental_omega() const { return fundamental_omega_; }
  double damping() const { return damping_; }
  double ramp_time() const { return ramp_time_; }

 private:
  const UcsModel& model_;
  ExplicitOptions options_;
  double time_step_ = 0, critical_time_step_ = 0, fundamental_omega_ = 0, damping_ = 0;
  double ramp_time_ = 0, keep_ = 1, gain_ = 0, platen_travel_ = 0;
  std::vector<double> inv_mass_, inv_inertia_;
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

// The authors' non-viscous damping (docs/kratos-reading.md §12): each component of a net force
// (moment) loses the fraction D of itself when it pushes along the velocity (spin) and gains it
// when it pushes against: F_k (1 − D sign(F_k v_k)).
Vec3 global_damping_force(double D, Vec3 force, Vec3 velocity);

// The authors' estimate: min over the spheres of 0.34 √(m / (E π R)), halved with rotations.
double kratos_time_step(const UcsModel& model);

// π √(E / ρ_eff) / L_max: the lowest axial / breathing mode of the specimen.
double fundamental_omega(const UcsModel& model);

// What a distributed run (dem/distributed_explicit.h) adds to the loop when `model` is one rank's
// part: the ghosts' state from their owners after every step, and the checks over all ranks.
struct RunExchange {
  const UcsModel* whole = nullptr;  // the time step, the fundamental mode, the blow-up scale
  std::size_t owned_spheres = 0;    // local spheres [0, owned_spheres) are this rank's
  const std::vector<char>* owned_bond = nullptr;  // per local bond: counted by this rank
  std::function<void(DemState&)> ghosts;  // u, v, ω and σ of the ghosts, from their owners
  std::function<void(std::vector<double>&)> sum;  // element by element over the ranks, in place
  std::function<double(double)> max;              // over the ranks
};

// Mean net force over the owned free DOFs / mean owned bond force, summed over the ranks (the
// stopping criterion of a distributed run; the serial function is this with no exchange).
double unbalanced_force_ratio(const UcsModel& model, const DemState& state,
                              const RunExchange* exchange);

ExplicitResult run_ucs_explicit(const UcsModel& model, const ExplicitOptions& options,
                                const ProgressCallback& progress = {},
                                const CheckpointHooks& checkpoints = {},
                                const RunExchange* exchange = nullptr);

}  // namespace demfem::dem
