// SIGINT / SIGTERM. The handler raises `stop_requested`; stages that can stop cleanly look at it
// (the explicit DEM every step, the FEM every CG iteration and refinement cycle, the pipeline
// between stages) and end with InterruptedError, exit status 5. Stages that cannot look at it
// often enough (CGAL's power-diagram build, the packing generator, the report's python child)
// are covered by a watchdog thread: if the process is still running `grace_seconds` after the
// signal, it stops the registered child process and exits with status 5 at once. That is as
// safe as a SIGKILL, which every output already survives: results are staged and renamed into
// place, so the previous result stays intact.
#pragma once

#include <sys/types.h>

#include <string>

namespace demfem {

extern volatile int stop_requested;

// Installs the handlers and starts the watchdog.
void install_stop_handlers(double grace_seconds = 2.0);

// While one lives, the watchdog waits (a checkpoint being written must not be cut short).
class ForcedExitHoldOff {
 public:
  ForcedExitHoldOff();
  ~ForcedExitHoldOff();
  ForcedExitHoldOff(const ForcedExitHoldOff&) = delete;
  ForcedExitHoldOff& operator=(const ForcedExitHoldOff&) = delete;
};

// A child process the watchdog sends SIGTERM before a forced exit (0: none).
void set_interruptible_child(pid_t pid);

// Staging folders the watchdog removes before a forced exit, innermost last (a sweep's case
// inside the sweep's folder).
void push_interrupt_cleanup(const std::string& staging_dir);
void pop_interrupt_cleanup();

}  // namespace demfem
