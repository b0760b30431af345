// Errors the user can fix, and the exit statuses that go with them (documented in docs/cli.md).
#pragma once

#include <stdexcept>
#include <string>

namespace demfem {

enum ExitStatus : int {
  exit_ok = 0,
  exit_internal_error = 1,  // a bug: please report
  exit_bad_input = 2,       // bad scene file or command line: the message names the key
  exit_bad_file = 3,        // missing, unreadable or inconsistent input file (packing, areas)
  exit_solver_failure = 4,  // a solver did not converge (FEM residual, static DEM solve)
  exit_interrupted = 5,     // SIGINT/SIGTERM: a checkpoint was written, continue with --resume
  exit_verdict_failed = 6,  // --fail-on-verdict: the run finished, its verdict failed
};

// A bad value in the scene or on the command line. `key` is the key path ("material.nu").
struct InputError : std::runtime_error {
  InputError(std::string key_path, const std::string& message)
      : std::runtime_error(key_path.empty() ? message : key_path + ": " + message),
        key(std::move(key_path)) {}
  std::string key;
};

// A missing, unreadable or inconsistent input file.
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A solver that did not reach its tolerance; the message gives the residual.
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The run was stopped by a signal; the message says where the checkpoint is.
struct InterruptedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace demfem
