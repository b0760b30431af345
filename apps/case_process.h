// One case of a sweep in a child process: `demfem run CASE.json --out CASE_DIR --quiet`. A case
// that crashes, runs out of memory or is killed loses only itself: the rank that started it goes
// on (OpenMPI 4 aborts the whole job when a rank dies, so no rank may die with its case). The
// child is an MPI singleton of its own, so a case's FEM is collective over the child's world of
// one rank, never over the sweep's ranks.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace demfem {

struct CaseOutcome {
  bool finished = false;     // exit 0: CASE_DIR/summary.json holds the result
  bool interrupted = false;  // exit 5: the case stopped on SIGINT/SIGTERM
  std::string error;         // otherwise: the child's error line, or how it died
  double seconds = 0;        // wall time of the child, start to end
};

class CaseProcess {
 public:
  // Starts the child; `rank` goes to its summary.json as demfem.case_rank.
  CaseProcess(const std::string& scene_file, const std::string& case_dir, int rank);
  ~CaseProcess();  // a child still running is killed and reaped
  CaseProcess(const CaseProcess&) = delete;
  CaseProcess& operator=(const CaseProcess&) = delete;

  // Does not block: true once the child has ended; outcome() is then set.
  bool poll();
  // SIGTERM: the child stops like an interrupted run (exit 5, about 2 s); if it has not ended
  // 10 s later, poll() sends SIGKILL.
  void terminate();
  const CaseOutcome& outcome() const { return outcome_; }

 private:
  void finish(int status);
  std::string case_dir_;
  pid_t pid_ = -1;
  int stderr_fd_ = -1;  // a memory file holding the child's stderr
  std::chrono::steady_clock::time_point start_, terminated_at_;
  bool terminated_ = false, ended_ = false;
  CaseOutcome outcome_;
};

}  // namespace demfem
