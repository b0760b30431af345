// SIGINT / SIGTERM in the FEM stage: the solve ends between CG iterations and between refinement
// cycles with demfem::InterruptedError. The ranks agree on the flag through one reduction, so
// all of them leave the solve together (a signal may reach one rank first).
#pragma once

#include <deal.II/base/mpi.h>
#include <deal.II/lac/solver_control.h>

#include <functional>

#include "common/errors.h"

namespace demfem::fem {

inline void throw_if_stopped(const volatile int* stop, MPI_Comm comm, const char* where) {
  if (stop == nullptr) return;
  const unsigned int raised = dealii::Utilities::MPI::max(*stop != 0 ? 1u : 0u, comm);
  if (raised != 0) throw InterruptedError(std::string("FEM interrupted ") + where);
}

// A SolverControl that also looks at the stop flag at every iteration (after calling the
// iteration hook, FemParameters::on_cg_iteration, if there is one).
class StoppableControl : public dealii::SolverControl {
 public:
  StoppableControl(unsigned int max_steps, double tolerance, const volatile int* stop,
                   MPI_Comm comm, std::function<void(unsigned int)> on_iteration = {})
      : dealii::SolverControl(max_steps, tolerance, false, false),
        stop_(stop),
        comm_(comm),
        on_iteration_(std::move(on_iteration)) {}
  State check(const unsigned int step, const double check_value) override {
    if (on_iteration_) on_iteration_(step);
    throw_if_stopped(stop_, comm_, "during a CG solve");
    return dealii::SolverControl::check(step, check_value);
  }

 private:
  const volatile int* stop_;
  MPI_Comm comm_;
  std::function<void(unsigned int)> on_iteration_;
};

}  // namespace demfem::fem
