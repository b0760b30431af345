// demfem: verification harness for bonded-DEM models of elastic solids.
// Subcommands run the stages of one data flow (docs/cli.md); exit statuses in common/errors.h.
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>

#include "apps/cost_estimate.h"
#include "apps/foreign_compare.h"
#include "apps/mpi_session.h"
#include "apps/pipeline.h"
#include "apps/sweep.h"
#include "apps/sweep_queue.h"
#include "apps/verdict.h"
#include "apps/wave_stage.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "common/interrupt.h"
#include "common/output_dir.h"
#include "common/scene.h"
#include "dem/io.h"
#include "dem/packing_import.h"

namespace fs = std::filesystem;
using namespace demfem;
using nlohmann::json;

namespace {

// The output directory as one path with no trailing separator ("out/" -> "out"): the staging
// folder and the checkpoint file are named after it.
fs::path output_path(const std::string& out_dir) {
  return normalized_output_path(out_dir);
}

// Without --out a run goes to out/<scene name>: one directory per scene, never one that
// collects several runs and is replaced whole by the next.
// An explicit --out "" is refused like any other bad path, not taken as the default.
bool out_given = false;
std::string default_output(const std::string& out, const std::string& input) {
  return out_given ? out : (fs::path("out") / fs::path(input).stem()).string();
}

// `run --case-rank R` (hidden): the run is a sweep's case, started by rank R
// (apps/case_process.h); its summary.json says so as demfem.case_rank.
int case_rank = -1;

// The checkpoint beside the output directory is replaced only if this tool wrote it.
void check_checkpoint_target(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec))) return;
  bool ours = false;
  try {
    ours = fs::is_regular_file(fs::symlink_status(path, ec)) &&
           h5::File(path, h5::File::Mode::read).has_attribute("/", "scene_fingerprint");
  } catch (const h5::Error&) {
  }
  if (!ours)
    throw InputError("--out", path +
                                  " exists and is not a demfem checkpoint; demfem never "
                                  "replaces it: choose another --out");
}

// An existing packing file is replaced only if this tool wrote it.
bool is_demfem_packing(const std::string& path) {
  try {
    h5::File f(path, h5::File::Mode::read);
    return f.has_attribute("/", "tool") && f.read_attribute_string("/", "tool") == "demfem";
  } catch (const h5::Error&) {
    return false;
  }
}

bool terminal_progress(bool quiet) {
  return !quiet && ::isatty(STDERR_FILENO) && std::getenv("CI") == nullptr;
}

// All files of a run are first written into a staging folder beside the output directory
// (".NAME.staging-PID") and the folder takes the output's place only when every stage has
// succeeded: an atomic exchange of the two directories (renameat2 RENAME_EXCHANGE) when a
// previous result exists, a rename otherwise. A failed or killed run therefore leaves the
// previous complete result or nothing, never a mix of old and new files. Staging folders of
// runs that died (their process is gone) are removed by the next run on the same output.
class StagedOutput {
 public:
  StagedOutput(const std::string& out_dir, const MpiSession& mpi, const char* kind)
      : rank_(mpi.rank()) {
    const fs::path final_path = output_path(out_dir);
    final_ = final_path.string();
    const fs::path parent = final_path.has_parent_path() ? final_path.parent_path() : ".";
    const std::string prefix = "." + final_path.filename().string() + ".staging-";
    const long pid = mpi.broadcast(long(::getpid()));
    staging_ = (parent / (prefix + std::to_string(pid))).string();
    if (rank_ != 0) return;
    fs::create_directories(parent);
    remove_stale(parent, prefix);
    fs::create_directories(staging_);
    push_interrupt_cleanup(staging_);
    write_output_marker(staging_, kind);
  }
  ~StagedOutput() {
    std::error_code ec;
    if (rank_ == 0) {
      pop_interrupt_cleanup();
      fs::remove_all(staging_, ec);
    }
  }
  const std::string& dir() const { return staging_; }
  void commit() {
    if (rank_ != 0) return;
    // Checked again at the last moment: the user may have put files there during the run.
    check_output_directory(final_, {});
    if (fs::exists(final_)) {
      if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) != 0)
        throw std::runtime_error("cannot move the result into " + final_ + ": " +
                                 std::strerror(errno));
      // staging_ now holds the previous result; the destructor removes it.
    } else {
      fs::rename(staging_, final_);
    }
  }

 private:
  static bool holds_only_marker_temporaries(const fs::path& dir) {
    std::error_code ec;
    const std::string temporary = std::string(output_marker_name) + ".tmp.";
    bool any = false;
    for (const auto& f : fs::directory_iterator(dir, ec)) {
      if (f.path().filename().string().rfind(temporary, 0) != 0 ||
          !fs::is_regular_file(fs::symlink_status(f.path(), ec)))
        return false;
      any = true;
    }
    return any && !ec;
  }
  static void remove_stale(const fs::path& parent, const std::string& prefix) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(parent, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind(prefix, 0) != 0) continue;
      const long pid = std::atol(name.c_str() + prefix.size());
      // Only a folder of ours (the marker, or still empty, or killed while the marker was
      // being written: nothing but the marker's temporary) is removed.
      if (pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH &&
          fs::is_directory(fs::symlink_status(e.path(), ec)) &&
          (fs::is_empty(e.path(), ec) || has_output_marker(e.path().string()) ||
           holds_only_marker_temporaries(e.path())))
        fs::remove_all(e.path(), ec);
    }
  }
  std::string final_, staging_;
  int rank_;
};

struct Stages {
  bool packing = true, areas = false, dem = true, fem = false;
  bool fem_if_scene_enables = false;  // `run`: the FEM stage follows fem.enabled
};

struct CheckpointOptions {
  long every = 0;
  bool resume = false;
};

std::string file_fingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016zx", std::hash<std::string>{}(text));
  return hex;
}

std::string percent(const json& row, const std::string& key) {
  if (!row.contains(key) || !row[key].is_number()) return "n/a";
  char text[32];
  std::snprintf(text, sizeof text, "%+.2f %%", 100 * row[key].get<double>());
  return text;
}

void print_comparison(const json& c) {
  if (c.contains("skipped")) {
    std::printf("compare: skipped: %s\n", c["skipped"].get<std::string>().c_str());
    return;
  }
  std::printf(
      "compare: displacement error L2 %s (interior %s), stress error L2 %s (interior %s), E vs "
      "FEM %s\n",
      percent(c, "displacement_error_l2").c_str(),
      percent(c, "displacement_error_l2_interior").c_str(), percent(c, "stress_error_l2").c_str(),
      percent(c, "stress_error_l2_interior").c_str(), percent(c, "E_error_vs_fem").c_str());
}

json read_summary(const std::string& run_dir) {
  check_run_directory(run_dir);
  const std::string path = run_dir + "/summary.json";
  std::ifstream in(path);
  if (!in) throw FileError(path + " does not exist: not a run directory");
  json summary = json::parse(in, nullptr, false);
  if (summary.is_discarded() || !summary.is_object() || !summary.contains("demfem") ||
      !summary["demfem"].contains("scene"))
    throw FileError(path + " is not a demfem summary (no demfem.scene)");
  return summary;
}

void print_verdict(const json& v) {
  std::string failed;
  for (const auto& f : v["failed"]) failed += (failed.empty() ? "" : ", ") + f.get<std::string>();
  std::printf("verdict: %s (%ld figure(s) judged%s%s)\n", v["pass"].get<bool>() ? "PASS" : "FAIL",
              v["judged"].get<long>(), failed.empty() ? "" : "; failed: ", failed.c_str());
}

// --fail-on-verdict: exit status 6 when the verdict fails (the outputs are written first).
int verdict_status(const json& summary, bool fail_on_verdict) {
  if (!fail_on_verdict || !summary.contains("verdict")) return exit_ok;
  return summary["verdict"]["pass"].get<bool>() ? exit_ok : exit_verdict_failed;
}

// `demfem compare RUN_DIR`: the comparison stage on a finished run; adds `compare` and the
// verdict to its summary.json (compare.h5 first, then the summary, each atomically).
int compare_run(const std::string& run_dir, bool fail_on_verdict) {
  json summary = read_summary(run_dir);
  const json& prov = summary["demfem"];
  const Scene scene = parse_scene(prov["scene"], prov.value("scene_file", run_dir));
  summary["compare"] = run_compare_stage(run_dir, scene, summary);
  summary["verdict"] = make_verdict(scene, summary);
  write_file_atomically(run_dir + "/summary.json", summary.dump(2) + "\n");
  print_comparison(summary["compare"]);
  print_verdict(summary["verdict"]);
  std::printf("wrote %s/compare.h5, compare.xdmf and summary.json\n", run_dir.c_str());
  return verdict_status(summary, fail_on_verdict);
}

// `demfem compare --dem FILE --scene SCENE --out DIR`: another code's result through the FEM,
// the comparison and the verdict (apps/foreign_compare.h), staged like a run: a refused result
// leaves nothing behind.
int compare_foreign(const std::string& result, const std::string& scene_path,
                    const std::string& out_dir, const MpiSession& mpi, bool fail_on_verdict) {
  if (scene_path.empty()) throw InputError("--scene", "--dem needs the scene it was run on");
  if (mpi.size() > 1) throw InputError("", "compare --dem runs on one rank");
  RunContext ctx;
  ctx.scene = read_scene(scene_path);
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw InputError("--out", out_dir + " exists and is not a directory");
  check_output_directory(out_dir, {result, scene_path});
  StagedOutput staged(out_dir, mpi, "run");
  ctx.out_dir = staged.dir();
  json summary = compare_foreign_result(ctx, result);
  summary["verdict"] = make_verdict(ctx.scene, summary);
  write_summary(ctx, summary);
  staged.commit();
  print_comparison(summary["compare"]);
  print_verdict(summary["verdict"]);
  std::printf("wrote %s/summary.json\n", out_dir.c_str());
  return verdict_status(summary, fail_on_verdict);
}

// `demfem report RUN_DIR`: report.md + report.html with matplotlib figures, written by
// reports/make_report.py through Debian's /usr/bin/python3 (the one with numpy and matplotlib).
// A sweep directory (sweep.json) gets reports/sweep_report.py instead.
int report_run(const std::string& run_dir) {
  check_run_directory(run_dir);
  const bool sweep = fs::exists(run_dir + "/sweep.json");
  if (!sweep) read_summary(run_dir);
  const std::string script = std::string(DEMFEM_SOURCE_DIR) +
                             (sweep ? "/reports/sweep_report.py" : "/reports/make_report.py");
  if (!fs::exists(script)) throw FileError(script + " does not exist (source tree moved?)");
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::execl("/usr/bin/python3", "/usr/bin/python3", script.c_str(), run_dir.c_str(),
            static_cast<char*>(nullptr));
    std::fprintf(stderr, "demfem: error: cannot run /usr/bin/python3: %s\n", std::strerror(errno));
    ::_exit(127);
  }
  set_interruptible_child(pid);
  int status = 0;
  bool forwarded = false;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR)
    if (stop_requested && !forwarded) forwarded = ::kill(pid, SIGTERM) == 0;
  set_interruptible_child(0);
  // The script writes each file atomically: a stopped report leaves every file whole.
  if (stop_requested) throw InterruptedError("report interrupted");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "demfem: error: the report script failed (%s)\n", script.c_str());
    return exit_bad_file;
  }
  return exit_ok;
}

// One line on stderr when packing.rattlers = remove dropped spheres (the list is in
// summary.json).
void warn_about_rattlers(const json& r) {
  if (r.is_null() || r["removed"].get<std::size_t>() == 0) return;
  std::string list;
  const auto& spheres = r["spheres"];
  for (std::size_t k = 0; k < spheres.size() && k < 8; ++k)
    list += (k ? ", " : "") + std::to_string(spheres[k].get<std::size_t>());
  if (spheres.size() > 8) list += ", ...";
  std::fprintf(stderr,
               "demfem: warning: removed %zu rattler(s) (%zu without a bond, %zu in pieces that "
               "miss a platen; %.3g %% of the sphere volume): sphere(s) %s of the packing as "
               "read\n",
               r["removed"].get<std::size_t>(), r["unbonded"].get<std::size_t>(),
               r["detached"].get<std::size_t>(), 100 * r["volume_fraction"].get<double>(),
               list.c_str());
}

// The struck bar's figures: the speeds against the continuum's, the energy, the signal errors.
void print_wave_result(const json& summary) {
  auto percent = [](const json& j, const char* key) {
    if (!j.contains(key) || !j[key].is_number()) return std::string("n/a");
    char text[32];
    std::snprintf(text, sizeof text, "%+.2f %%", 100 * j[key].get<double>());
    return std::string(text);
  };
  for (const char* model : {"dem", "fem"}) {
    if (!summary.contains(model)) continue;
    const json& d = summary[model];
    if (!d.value("stable", true)) {
      std::printf("%s: UNSTABLE at step %ld (%s)\n", model, d["unstable_step"].get<long>(),
                  d["instability"].get<std::string>().c_str());
      continue;
    }
    std::printf(
        "%s: wave speed %s (front), %s (long-wave) against the continuum's; energy drift "
        "after the pulse %s; %ld steps, %.2f s\n",
        model, percent(d, "speed_error").c_str(), percent(d, "speed_long_wave_error").c_str(),
        percent(d["energy"], "drift_after_pulse").c_str(), d["steps"].get<long>(),
        d["wall_seconds"].get<double>());
  }
  if (summary.contains("compare")) {
    const json& c = summary["compare"];
    auto fraction = [&c](const char* key) {
      if (!c.contains(key) || !c[key].is_number()) return std::string("n/a");
      char text[32];
      std::snprintf(text, sizeof text, "%.3g", c[key].get<double>());
      return std::string(text);
    };
    std::printf(
        "compare: station displacement L2 DEM-FEM %s, DEM-d'Alembert %s, "
        "FEM-d'Alembert %s (worst station)\n",
        fraction("displacement_l2_max").c_str(), fraction("dem_exact_displacement_l2_max").c_str(),
        fraction("fem_exact_displacement_l2_max").c_str());
  }
}

int run_scene(const std::string& scene_path, const std::string& out_dir, Stages stages, bool quiet,
              const MpiSession& mpi, CheckpointOptions checkpoints = {}, bool print_result = true,
              bool fail_on_verdict = false) {
  const auto run_start = std::chrono::steady_clock::now();
  RunContext ctx;
  ctx.checkpoint_path = output_path(out_dir).string() + ".checkpoint.h5";
  ctx.checkpoint_every = checkpoints.every;
  ctx.resume = checkpoints.resume;
  ctx.stop = &stop_requested;
  ctx.scene = read_scene(scene_path);  // first: it refuses directories, devices, huge files
  ctx.scene_fingerprint = file_fingerprint(scene_path);
  // Where the results go is checked before any work: a refusal costs nothing.
  check_output_directory(out_dir, {scene_path, ctx.scene.packing.file, ctx.scene.dem.area_file});
  if (!checkpoints.resume) check_checkpoint_target(ctx.checkpoint_path);
  ctx.mpi_rank = mpi.rank();
  ctx.mpi_size = mpi.size();
  ctx.progress = terminal_progress(quiet);
  // A scene that takes its size from the packing file is checked once the file is read.
  if (!ctx.scene.specimen.size_from_packing) validate_run_inputs(ctx.scene);
  if (stages.fem_if_scene_enables) stages.fem = ctx.scene.fem_enabled;
  if (stages.dem && !ctx.scene.dem.enabled) stages.dem = false;
  if (stages.dem && ctx.scene.dem.area_model == "exact" && ctx.scene.dem.area_file.empty())
    stages.areas = true;
  // Before anything is allocated: a scene too large for this machine is refused, naming its key.
  check_cost(ctx.scene, estimate_cost(ctx.scene, stages.dem, stages.areas, stages.fem));
  json packing_source, rattlers;
  dem::Packing packing = make_packing(ctx.scene, &packing_source);
  if (ctx.scene.specimen.size_from_packing) {
    apply_packing_box(ctx.scene, packing);
    validate_run_inputs(ctx.scene);
  }
  dem::BondList bonds;
  if (stages.dem) bonds = bonded_packing(ctx.scene, packing, &rattlers);
  if (mpi.rank() == 0) warn_about_rattlers(rattlers);

  // Inputs are good: only now does anything get written.
  StagedOutput staged(out_dir, mpi, "run");
  ctx.out_dir = staged.dir();

  json summary;
  summary["demfem"] = provenance(ctx);
  if (case_rank >= 0) summary["demfem"]["case_rank"] = case_rank;
  const auto stop_here = [&] {
    if (stop_requested) throw InterruptedError("interrupted; nothing was moved into " + out_dir);
  };
  stop_here();
  try {
    if (stages.packing) summary["packing"] = run_packing_stage(ctx, packing);
    if (!packing_source.is_null()) summary["packing"]["source"] = packing_source;
    if (!rattlers.is_null()) summary["packing"]["rattlers"] = rattlers;
    stop_here();
    if (stages.areas) summary["areas"] = run_areas_stage(ctx, packing);
    stop_here();
    if (is_wave_scene(ctx.scene)) {
      if (stages.dem) summary["dem"] = run_wave_dem_stage(ctx, packing, std::move(bonds));
      stop_here();
      if (stages.fem) summary["fem"] = run_wave_fem_stage(ctx);
    } else {
      if (stages.dem) summary["dem"] = run_dem_stage(ctx, packing, std::move(bonds));
      stop_here();
      if (stages.fem) summary["fem"] = run_fem_stage(ctx, packing);
    }
  } catch (const InterruptedError& e) {
    // The FEM says where it stopped; the user needs to hear that the output is untouched.
    const std::string what = e.what();
    if (what.find(out_dir) != std::string::npos) throw;
    throw InterruptedError(what + "; nothing was moved into " + out_dir);
  }
  if (is_wave_scene(ctx.scene)) {
    if (stages.dem && mpi.rank() == 0 && summary["dem"].value("stable", false))
      summary["compare"] = run_wave_compare_stage(ctx.out_dir, ctx.scene);
  } else if (stages.dem && stages.fem && mpi.rank() == 0 && summary["dem"].value("stable", false)) {
    // No dem.h5 (output.fields off, or a run stopped before its ramp ended): nothing to compare,
    // and that is said, not an error.
    if (fs::exists(ctx.out_dir + "/dem.h5"))
      summary["compare"] = run_compare_stage(ctx.out_dir, ctx.scene, summary);
    else
      summary["compare"] = {{"skipped",
                             "no dem.h5 (output.fields is false or the DEM stopped "
                             "before its ramp ended)"}};
  }
  if (stages.dem && !is_wave_scene(ctx.scene))
    summary["verdict"] = make_verdict(ctx.scene, summary);
  if (stop_requested) throw InterruptedError("interrupted; nothing was moved into " + out_dir);
  // The run's own wall time, from reading the scene to the summary (a sweep's case_seconds).
  summary["demfem"]["run_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  write_summary(ctx, summary);
  staged.commit();
  if (mpi.rank() == 0) {
    std::error_code ec;
    fs::remove(ctx.checkpoint_path, ec);  // the result supersedes it
  }
  if (mpi.rank() == 0 && print_result && is_wave_scene(ctx.scene)) {
    print_wave_result(summary);
    std::printf("wrote %s/summary.json\n", out_dir.c_str());
  } else if (mpi.rank() == 0 && print_result) {
    if (summary.contains("dem")) {
      const json& d = summary["dem"];
      if (d.contains("note"))
        std::printf("dem: %s\n", d["note"].get<std::string>().c_str());
      else if (d["stable"].get<bool>()) {
        const bool is_static = d["solver"] == "static";
        const std::string effort =
            is_static ? std::to_string(d["static_iterations"].get<long>()) + " GMRES iterations"
                      : std::to_string(d["steps"].get<long>()) + " steps";
        auto fixed = [&d](const char* key) {
          if (!d[key].is_number()) return std::string("n/a");
          char text[32];
          std::snprintf(text, sizeof text, "%.4f", d[key].get<double>());
          return std::string(text);
        };
        std::printf(
            "dem: E_macro %.6g Pa (error %+.3f %%), nu diagonal %s, bonds %s, faces %s, %s, "
            "%.2f s\n",
            d["E_macro"].get<double>(), 100 * d["E_error"].get<double>(),
            fixed("nu_diagonal").c_str(), fixed("nu_bonds").c_str(), fixed("nu_faces").c_str(),
            effort.c_str(), d["wall_seconds"].get<double>());
      } else if (d["solver"] == "static") {
        std::printf("dem: static solver did not converge (%s)\n",
                    d["instability"].get<std::string>().c_str());
      } else {
        std::printf("dem: UNSTABLE at step %ld (%s)\n", d["unstable_step"].get<long>(),
                    d["instability"].get<std::string>().c_str());
      }
    }
    if (summary.contains("fem")) {
      const json& f = summary["fem"];
      std::printf("fem: E_macro %.6g Pa, nu %.6f, %lld dofs, %.2f s\n", f["E_macro"].get<double>(),
                  f["nu"].get<double>(), f["dofs"].get<long long>(),
                  f["wall_seconds"].get<double>());
    }
    if (summary.contains("compare")) print_comparison(summary["compare"]);
    if (summary.contains("verdict")) print_verdict(summary["verdict"]);
    std::printf("wrote %s/summary.json\n", out_dir.c_str());
  }
  return verdict_status(summary, fail_on_verdict);
}

// The line printed as a case ends.
std::string case_result_text(const json& row) {
  if (row.contains("error")) return "error: " + row["error"].get<std::string>();
  if (row.contains("dem.stable") && !row["dem.stable"].get<bool>())
    return row.value("dem.solver", "") == "static"
               ? "static solver did not converge"
               : "UNSTABLE at step " + std::to_string(row.value("dem.unstable_step", 0L));
  if (row.contains("dem.speed_error"))
    return "wave speed " + percent(row, "dem.speed_error") + " (front), " +
           percent(row, "dem.speed_long_wave_error") + " (long-wave)";
  if (row.contains("dem.E_error"))
    return "E " + percent(row, "dem.E_error") + ", nu faces " + percent(row, "dem.nu_faces_error");
  if (row.contains("fem.E_macro"))
    return "fem E_macro " + std::to_string(row["fem.E_macro"].get<double>());
  return "";
}

// Rank 0's outcome of a sweep step, told to every rank: a rank > 0 ends with the same status
// (rank 0 alone prints the message).
constexpr long step_ok = 0, step_failed = 1, step_interrupted = 2;

// `demfem sweep SWEEP.json`: every case validated first (rank 0), then run into
// OUT/cases/NNN/, each as a child process `demfem run` on the rank that took it (apps/
// sweep_queue.h: one rank without mpirun, N with `mpirun -np N`); OUT/sweep.json and sweep.csv
// at the end. The whole sweep is staged like a run: OUT appears complete or not at all. A case
// that fails or whose process dies is a row with its error.
int run_sweep(const std::string& sweep_path, const std::string& out_dir, const MpiSession& mpi) {
  const bool root = mpi.rank() == 0;
  // A rank > 0 learns how rank 0's step went; rank 0 rethrows what stopped it.
  auto agree = [&mpi](const std::function<void()>& step) {
    std::exception_ptr failure;
    long outcome = step_ok;
    if (mpi.rank() == 0) try {
        step();
      } catch (const InterruptedError&) {
        failure = std::current_exception();
        outcome = step_interrupted;
      } catch (...) {
        failure = std::current_exception();
        outcome = step_failed;
      }
    outcome = mpi.broadcast(outcome);
    if (failure) std::rethrow_exception(failure);
    return outcome;
  };
  auto quiet_status = [](long outcome) {
    return outcome == step_interrupted ? exit_interrupted : exit_ok;
  };

  Sweep sweep;
  long outcome = agree([&] {
    sweep = read_sweep(sweep_path);
    std::vector<std::string> inputs{sweep_path};
    for (const SweepCase& c : sweep.cases)
      for (const char* key : {"/packing/file", "/dem/area_file"}) {
        const json::json_pointer ptr(key);
        if (c.scene.contains(ptr) && c.scene[ptr].is_string())
          inputs.push_back(c.scene[ptr].get<std::string>());
      }
    check_output_directory(out_dir, inputs);
    for (const SweepCase& c : sweep.cases) {  // every case fits, before the first runs
      const Scene s = parse_scene(c.scene, sweep_path);
      check_cost(s, estimate_cost(s, s.dem.enabled, s.dem.area_model == "exact", s.fem_enabled));
    }
  });
  if (outcome != step_ok) return quiet_status(outcome);

  // The staging folder's name is agreed by every rank; only rank 0 creates it.
  std::optional<StagedOutput> staged;
  std::exception_ptr staging_failure;
  try {
    staged.emplace(out_dir, mpi, "sweep");
  } catch (...) {
    staging_failure = std::current_exception();
  }
  std::vector<SweepJob> jobs;
  outcome = agree([&] {
    if (staging_failure) std::rethrow_exception(staging_failure);
    fs::create_directories(staged->dir() + "/cases");
    for (std::size_t k = 0; k < sweep.cases.size(); ++k) {
      const SweepCase& c = sweep.cases[k];
      SweepJob job{k, staged->dir() + "/cases/" + c.id + ".json", staged->dir() + "/cases/" + c.id};
      write_file_atomically(job.scene_file, c.scene.dump(2) + "\n");
      jobs.push_back(std::move(job));
    }
  });
  if (outcome != step_ok) return quiet_status(outcome);
  const auto sweep_start = std::chrono::steady_clock::now();
  if (!root) {
    serve_cases();
    return quiet_status(agree({}));
  }
  std::vector<json> rows(sweep.cases.size());
  outcome = agree([&] {
    std::size_t done = 0;
    auto take = [&](const CaseReport& r) {
      const SweepCase& c = sweep.cases[r.index];
      // case_seconds is the run's own time, as when cases ran inside the sweep's process;
      // case_process_seconds adds the process start.
      const json summary = r.outcome.finished ? r.summary : json::object();
      const json run_seconds =
          summary.contains("demfem") ? summary["demfem"].value("run_seconds", json()) : json();
      json row = sweep_row(c, summary,
                           run_seconds.is_number() ? run_seconds.get<double>() : r.outcome.seconds);
      row["case_process_seconds"] = r.outcome.seconds;
      // A case that fails (solver, file, memory, its process killed) is a row with its error;
      // the sweep goes on.
      if (!r.outcome.finished) row["error"] = r.outcome.error;
      row["case_rank"] = r.rank;
      std::printf("[%zu/%zu] %s: %s, %.2f s\n", ++done, sweep.cases.size(),
                  c.scene["description"].get<std::string>().c_str(), case_result_text(row).c_str(),
                  row["case_seconds"].get<double>());
      std::fflush(stdout);
      rows[r.index] = std::move(row);
    };
    std::vector<std::size_t> cut;
    if (!distribute_cases(jobs, take, cut)) {
      std::sort(cut.begin(), cut.end());
      std::string at;
      for (std::size_t k : cut) at += (at.empty() ? " at case " : ", ") + sweep.cases[k].id;
      throw InterruptedError("sweep interrupted" + at + "; nothing was moved into " + out_dir);
    }
    write_sweep_tables(staged->dir(), sweep, rows);
    staged->commit();
  });
  std::printf(
      "wrote %s/sweep.json and sweep.csv: %zu cases in %.1f s\n", out_dir.c_str(), rows.size(),
      std::chrono::duration<double>(std::chrono::steady_clock::now() - sweep_start).count());
  return exit_ok;
}

// `demfem packing --from FILE --out P.h5 [--size Lx Ly Lz]`: any packing format to demfem's
// HDF5 (the box from --size, else the file, else the extent: dem/packing_import.h).
int convert_packing(const std::string& from, const std::vector<double>& size,
                    const std::string& out, const MpiSession& mpi) {
  std::optional<Vec3> box;
  if (!size.empty()) {
    for (double v : size)
      if (!(v > 0) || !std::isfinite(v))
        throw InputError("--size", "every side must be > 0, got " + std::to_string(v));
    box = Vec3{size[0], size[1], size[2]};
  }
  const dem::ImportedPacking p = dem::import_packing(from, box);
  if (mpi.rank() == 0) dem::write_packing(out, p.packing);
  std::printf("wrote %s: %zu spheres from %s (%s), box %g x %g x %g m (from the %s)\n", out.c_str(),
              p.packing.size(), from.c_str(), dem::format_name(p.format), p.packing.box.size.x,
              p.packing.box.size.y, p.packing.box.size.z, p.box_source.c_str());
  return exit_ok;
}

}  // namespace

// A failure on several ranks may be one rank's alone (a file it could not read) while the others
// wait for it in a collective step: the whole job ends with the failure's exit status instead of
// hanging. Bad input and interrupts reach every rank alike and end normally.
int end_every_rank(const MpiSession& mpi, int status) {
  std::fflush(stderr);
  if (mpi.size() > 1) mpi.abort(status);
  return status;
}

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  install_stop_handlers();  // after MPI_Init, so that no MPI layer replaces the handlers
  CLI::App app{
      "demfem: does this sphere packing, with this contact law, behave like the elastic "
      "continuum it stands for?"};
  app.require_subcommand(1);
  std::string scene, out, packing_out;
  bool quiet = false;
  std::vector<CLI::Option*> out_options;

  auto* run =
      app.add_subcommand("run", "run every stage the scene enables (packing, areas, DEM, FEM)");
  run->add_option("scene", scene, "scene file (JSON)")->required();
  out_options.push_back(
      run->add_option("--out", out, "output directory (default out/<scene name>)"));
  run->add_flag("--quiet", quiet, "no progress lines");
  CheckpointOptions checkpoints;
  run->add_option("--checkpoint-every", checkpoints.every,
                  "explicit DEM: write OUT.checkpoint.h5 every N steps (and on SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  run->add_flag("--resume", checkpoints.resume, "continue from OUT.checkpoint.h5");
  bool fail_on_verdict = false;
  run->add_flag("--fail-on-verdict", fail_on_verdict,
                "exit status 6 when the verdict fails (docs/cli.md)");
  run->add_option("--case-rank", case_rank, "a sweep's case, run by this rank")
      ->check(CLI::NonNegativeNumber)
      ->group("");  // set by `demfem sweep`, not by users

  auto* dem_cmd = app.add_subcommand("dem", "run the DEM stage alone");
  dem_cmd->add_option("scene", scene, "scene file (JSON)")->required();
  out_options.push_back(
      dem_cmd->add_option("--out", out, "output directory (default out/<scene name>)"));
  dem_cmd->add_flag("--quiet", quiet, "no progress lines");
  dem_cmd
      ->add_option("--checkpoint-every", checkpoints.every,
                   "write OUT.checkpoint.h5 every N steps (and on SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  dem_cmd->add_flag("--resume", checkpoints.resume, "continue from OUT.checkpoint.h5");

  auto* fem_cmd = app.add_subcommand("fem", "run the FEM continuum reference alone");
  fem_cmd->add_option("scene", scene, "scene file (JSON)")->required();
  out_options.push_back(
      fem_cmd->add_option("--out", out, "output directory (default out/<scene name>)"));

  auto* areas = app.add_subcommand("areas", "exact power-diagram areas of the scene's packing");
  areas->add_option("scene", scene, "scene file (JSON)")->required();
  out_options.push_back(
      areas->add_option("--out", out, "output directory (default out/<scene name>)"));

  auto* pack = app.add_subcommand(
      "packing", "generate the scene's packing, or convert a packing file, into an HDF5 file");
  std::string packing_from;
  std::vector<double> packing_size;
  auto* pack_scene = pack->add_option("scene", scene, "scene file (JSON)");
  pack->add_option("--from", packing_from,
                   "packing file to convert (text/CSV, YADE export.text, LAMMPS dump, HDF5)")
      ->excludes(pack_scene);
  pack->add_option("--size", packing_size, "with --from: the box Lx Ly Lz (m)")->expected(3);
  pack->add_option("--out", packing_out, "packing file (.h5)")->required();

  std::string sweep_file;
  auto* sweep_cmd = app.add_subcommand("sweep", "run a family of scenes (docs/sweep.md)");
  sweep_cmd->add_option("sweep", sweep_file, "sweep file (JSON)")->required();
  out_options.push_back(
      sweep_cmd->add_option("--out", out, "output directory (default out/<scene name>)"));

  std::string run_dir;
  auto* compare_cmd =
      app.add_subcommand("compare", "DEM against FEM at the sphere centres of a finished run");
  auto* compare_dir =
      compare_cmd->add_option("run_dir", run_dir, "run directory (with dem.h5, fem.h5)");
  std::string foreign_result;
  compare_cmd
      ->add_option("--dem", foreign_result,
                   "another code's DEM result (docs/formats.md, \"Foreign DEM results\"); "
                   "with --scene and --out")
      ->excludes(compare_dir);
  compare_cmd->add_option("--scene", scene, "with --dem: the scene the result was run on");
  out_options.push_back(
      compare_cmd->add_option("--out", out, "with --dem: output directory (default out/<result>)"));
  compare_cmd->add_flag("--fail-on-verdict", fail_on_verdict,
                        "exit status 6 when the verdict fails (docs/cli.md)");
  auto* report_cmd = app.add_subcommand(
      "report", "write report.html + report.md of a run (sweep.html of a sweep)");
  report_cmd->add_option("run_dir", run_dir, "run directory")->required();

  auto* validate = app.add_subcommand("validate", "check a scene file and exit");
  validate->add_option("scene", scene, "scene file (JSON)")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? exit_ok : exit_bad_input;
  }

  for (const CLI::Option* o : out_options) out_given = out_given || o->count() > 0;
  try {
    if (*run) {
      Stages st;
      st.fem_if_scene_enables = true;
      return run_scene(scene, default_output(out, scene), st, quiet, mpi, checkpoints, true,
                       fail_on_verdict);
    }
    if (*dem_cmd)
      return run_scene(scene, default_output(out, scene), Stages{false, false, true, false}, quiet,
                       mpi, checkpoints);
    if (*fem_cmd)
      return run_scene(scene, default_output(out, scene), Stages{false, false, false, true}, true,
                       mpi);
    if (*areas)
      return run_scene(scene, default_output(out, scene), Stages{true, true, false, false}, true,
                       mpi);
    if (*pack && !packing_from.empty())
      return convert_packing(packing_from, packing_size, packing_out, mpi);
    if (*pack) {
      if (scene.empty()) throw InputError("packing", "give a scene file or --from FILE");
      const Scene s = read_scene(scene);
      check_output_file(packing_out, {scene, s.packing.file, s.dem.area_file}, is_demfem_packing);
      validate_run_inputs(s);
      check_cost(s, estimate_cost(s, false, false, false));
      const dem::Packing p = make_packing(s);
      if (stop_requested)
        throw InterruptedError("interrupted; " + packing_out + " was not written");
      if (mpi.rank() == 0) {
        remove_stale_temporaries(packing_out);
        dem::write_packing(packing_out, p);
      }
      std::printf("wrote %s: %zu spheres\n", packing_out.c_str(), p.size());
      return exit_ok;
    }
    if (*sweep_cmd)
      return run_sweep(sweep_file, output_path(default_output(out, sweep_file)).string(), mpi);
    if (*compare_cmd && !foreign_result.empty())
      return compare_foreign(foreign_result, scene, default_output(out, foreign_result), mpi,
                             fail_on_verdict);
    if (*compare_cmd && run_dir.empty())
      throw InputError("compare", "give a run directory, or --dem FILE --scene SCENE");
    if (*compare_cmd)
      return mpi.rank() == 0 ? compare_run(output_path(run_dir).string(), fail_on_verdict)
                             : exit_ok;
    if (*report_cmd) return mpi.rank() == 0 ? report_run(output_path(run_dir).string()) : exit_ok;
    if (*validate) {
      Scene s = read_scene(scene);
      // the packing file must be readable too, and may give the size
      std::optional<dem::Packing> file_packing;
      if (s.packing.kind == "file") {
        file_packing = make_packing(s);
        apply_packing_box(s, *file_packing);
      }
      validate_run_inputs(s);
      const bool areas = s.dem.enabled && s.dem.area_model == "exact" && s.dem.area_file.empty();
      const CostEstimate cost = estimate_cost(s, s.dem.enabled, areas, s.fem_enabled);
      const double available = available_memory_bytes();
      std::printf(
          "%s: estimate: %.3g spheres, %.3g bonds, %.3g neighbour-grid cells, %.3g FEM DoFs; "
          "memory: packing %.3g GiB, DEM %.3g GiB, areas %.3g GiB, FEM %.3g GiB, peak %.3g GiB "
          "(%.3g GiB %s)\n",
          scene.c_str(), cost.spheres, cost.bonds, cost.grid_cells, cost.fem_dofs,
          cost.packing_bytes / 1073741824.0, cost.dem_bytes / 1073741824.0,
          cost.areas_bytes / 1073741824.0, cost.fem_bytes / 1073741824.0,
          cost.peak_bytes / 1073741824.0,
          (s.limits.memory_gib > 0 ? s.limits.memory_gib * 1073741824.0 : available) / 1073741824.0,
          s.limits.memory_gib > 0 ? "limits.memory_gib" : "available");
      check_cost(s, cost);
      // A packing file is bonded as a run would bond it: one the platens cannot load (no
      // sphere reaches a platen, no piece spans them) is refused here, not at dem.max_steps.
      if (file_packing && s.dem.enabled) bonded_packing(s, *file_packing);
      std::printf("%s: valid\n", scene.c_str());
      return exit_ok;
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "demfem: error: %s\n", e.what());
    return exit_bad_input;
  } catch (const FileError& e) {
    std::fprintf(stderr, "demfem: error: %s\n", e.what());
    return end_every_rank(mpi, exit_bad_file);
  } catch (const h5::Error& e) {
    std::fprintf(stderr, "demfem: error: %s\n", e.what());
    return end_every_rank(mpi, exit_bad_file);
  } catch (const InterruptedError& e) {
    std::fprintf(stderr, "demfem: %s\n", e.what());
    return exit_interrupted;
  } catch (const SolverError& e) {
    std::fprintf(stderr, "demfem: error: %s\n", e.what());
    return end_every_rank(mpi, exit_solver_failure);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "demfem: internal error: %s\n", e.what());
    return end_every_rank(mpi, exit_internal_error);
  }
  return exit_ok;
}
