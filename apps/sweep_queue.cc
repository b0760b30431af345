#include "apps/sweep_queue.h"

// The C API only: without deal.II nothing links the OpenMPI C++ bindings.
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>

#include "common/errors.h"
#include "common/interrupt.h"

namespace demfem {
namespace {

using nlohmann::json;

// A worker sends `ask` when idle (with the report of the case it ran, or {}), rank 0 answers
// with a job or {"stop": true}; a worker told to stop (in answer, or at any time when the sweep
// is interrupted) stops its case and sends `stopped`. Nothing follows either stop message.
constexpr int tag_ask = 1, tag_job = 2, tag_stopped = 3;
constexpr auto poll_interval = std::chrono::milliseconds(10);
// A rank that has not stopped this long after being told to is given up (mpirun ends it).
constexpr auto stop_deadline = std::chrono::seconds(30);

void send(int to, int tag, const json& message) {
  const std::string text = message.dump();
  MPI_Send(text.data(), int(text.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}

// The next message from `from` (MPI_ANY_SOURCE: anyone) if one is waiting.
bool try_receive(int from, int tag, json& message, int& source, int& received_tag) {
  int waiting = 0;
  MPI_Status status;
  MPI_Iprobe(from, tag, MPI_COMM_WORLD, &waiting, &status);
  if (!waiting) return false;
  int size = 0;
  MPI_Get_count(&status, MPI_CHAR, &size);
  std::string text(std::size_t(size), '\0');
  MPI_Recv(text.data(), size, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
           MPI_STATUS_IGNORE);
  message = json::parse(text);
  source = status.MPI_SOURCE;
  received_tag = status.MPI_TAG;
  return true;
}

json read_summary_of(const std::string& case_dir) {
  std::ifstream in(case_dir + "/summary.json");
  return json::parse(in, nullptr, false);
}

CaseReport report_of(const SweepJob& job, int rank, const CaseOutcome& outcome) {
  CaseReport r;
  r.index = job.index;
  r.rank = rank;
  r.outcome = outcome;
  if (outcome.finished) {
    r.summary = read_summary_of(job.case_dir);
    if (r.summary.is_discarded() || !r.summary.is_object()) {
      r.outcome.finished = false;
      r.outcome.error = job.case_dir + "/summary.json is missing or not JSON";
      r.summary = json();
    }
  }
  return r;
}

CaseReport failed_to_start(const SweepJob& job, int rank, const std::string& why) {
  CaseOutcome failed;
  failed.error = why;
  return report_of(job, rank, failed);
}

json to_json(const CaseReport& r) {
  return {{"index", r.index},
          {"rank", r.rank},
          {"finished", r.outcome.finished},
          {"interrupted", r.outcome.interrupted},
          {"error", r.outcome.error},
          {"seconds", r.outcome.seconds},
          {"summary", r.summary}};
}

CaseReport from_json(const json& j) {
  CaseReport r;
  r.index = j["index"].get<std::size_t>();
  r.rank = j["rank"].get<int>();
  r.outcome.finished = j["finished"].get<bool>();
  r.outcome.interrupted = j["interrupted"].get<bool>();
  r.outcome.error = j["error"].get<std::string>();
  r.outcome.seconds = j["seconds"].get<double>();
  r.summary = j["summary"];
  return r;
}

json job_message(const SweepJob& job) {
  return {{"index", job.index}, {"scene_file", job.scene_file}, {"case_dir", job.case_dir}};
}

int world_rank() {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  return rank;
}

}  // namespace

bool distribute_cases(const std::vector<SweepJob>& jobs,
                      const std::function<void(const CaseReport&)>& on_report,
                      std::vector<std::size_t>& running) {
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // The ranks poll and stop their cases themselves; the watchdog's forced exit would leave a
  // case writing into a staging folder that is being removed.
  const ForcedExitHoldOff hold_off;
  std::vector<bool> told_to_stop(std::size_t(ranks), false);
  std::vector<std::size_t> held(std::size_t(ranks), jobs.size());  // the case each rank runs
  int workers_running = ranks - 1;
  std::size_t next = 0;
  std::unique_ptr<CaseProcess> own;
  bool stopping = false;
  std::chrono::steady_clock::time_point stop_time;
  auto stop_everyone = [&] {
    if (stopping) return;
    stopping = true;
    stop_time = std::chrono::steady_clock::now();
    for (std::size_t k = 0; k < held.size(); ++k)
      if (held[k] < jobs.size()) running.push_back(held[k]);
    if (own) own->terminate();
    for (int w = 1; w < ranks; ++w)
      if (!told_to_stop[std::size_t(w)]) {
        send(w, tag_job, {{"stop", true}});
        told_to_stop[std::size_t(w)] = true;
      }
  };
  auto take = [&](const CaseReport& r) {
    if (r.outcome.interrupted) stop_everyone();
    held[std::size_t(r.rank)] = jobs.size();
    if (!stopping) on_report(r);
  };

  // One turn of the loop: true when every case has ended or every rank has stopped.
  auto turn = [&] {
    if (stop_requested) stop_everyone();
    if (own && own->poll()) {
      const SweepJob& job = jobs[held[0]];
      const CaseReport r = report_of(job, 0, own->outcome());
      own.reset();
      take(r);
    }
    if (!own && !stopping && next < jobs.size()) {
      const SweepJob& job = jobs[next];
      held[0] = next++;
      try {
        own = std::make_unique<CaseProcess>(job.scene_file, job.case_dir, 0);
      } catch (const std::exception& e) {
        take(failed_to_start(job, 0, e.what()));
      }
    }
    json message;
    int from = 0, tag = 0;
    while (try_receive(MPI_ANY_SOURCE, MPI_ANY_TAG, message, from, tag)) {
      if (tag == tag_stopped) {
        held[std::size_t(from)] = jobs.size();
        --workers_running;
        continue;
      }
      if (message.contains("index")) take(from_json(message));
      if (told_to_stop[std::size_t(from)]) continue;  // its stop message is on its way
      if (!stopping && next < jobs.size()) {
        send(from, tag_job, job_message(jobs[next]));
        held[std::size_t(from)] = next++;
      } else {
        send(from, tag_job, {{"stop", true}});
        told_to_stop[std::size_t(from)] = true;
      }
    }
    if (!own && workers_running == 0 && (stopping || next >= jobs.size())) return true;
    if (stopping && std::chrono::steady_clock::now() - stop_time > stop_deadline) {
      // A rank that does not answer cannot be waited for: the job ends here (the staging folder
      // is removed by the next sweep on the same output).
      std::fprintf(stderr, "demfem: a rank did not stop its case in time; ending the job\n");
      MPI_Abort(MPI_COMM_WORLD, exit_interrupted);
    }
    return false;
  };
  // A failure here (a report that cannot be written) still stops every rank before it goes up.
  std::exception_ptr failure;
  while (true) {
    try {
      if (turn()) break;
    } catch (...) {
      if (!failure) failure = std::current_exception();
      stop_everyone();
    }
    std::this_thread::sleep_for(poll_interval);
  }
  if (failure) std::rethrow_exception(failure);
  return !stopping;
}

void serve_cases() {
  const int rank = world_rank();
  const ForcedExitHoldOff hold_off;  // as on rank 0: this loop stops its case itself
  send(0, tag_ask, json::object());
  while (true) {
    json message;
    int from = 0, tag = 0;
    while (!try_receive(0, tag_job, message, from, tag)) std::this_thread::sleep_for(poll_interval);
    if (message.contains("stop")) break;
    SweepJob job;
    job.index = message["index"].get<std::size_t>();
    job.scene_file = message["scene_file"].get<std::string>();
    job.case_dir = message["case_dir"].get<std::string>();
    if (stop_requested) {  // interrupted here while idle: rank 0 stops the sweep
      CaseOutcome cut;
      cut.interrupted = true;
      send(0, tag_ask, to_json(report_of(job, rank, cut)));
      continue;
    }
    std::unique_ptr<CaseProcess> process;
    try {
      process = std::make_unique<CaseProcess>(job.scene_file, job.case_dir, rank);
    } catch (const std::exception& e) {
      send(0, tag_ask, to_json(failed_to_start(job, rank, e.what())));
      continue;
    }
    bool told_to_stop = false;
    while (!process->poll()) {
      if (stop_requested) process->terminate();
      if (try_receive(0, tag_job, message, from, tag)) {  // only ever a stop
        told_to_stop = true;
        process->terminate();
      }
      std::this_thread::sleep_for(poll_interval);
    }
    if (told_to_stop) break;
    send(0, tag_ask, to_json(report_of(job, rank, process->outcome())));
  }
  send(0, tag_stopped, json::object());
}

}  // namespace demfem
