#include "apps/case_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "common/errors.h"

extern char** environ;

namespace demfem {
namespace {

namespace fs = std::filesystem;

const std::string& this_executable() {
  static const std::string path = [] {
    std::error_code ec;
    const fs::path p = fs::read_symlink("/proc/self/exe", ec);
    if (ec) throw std::runtime_error("cannot find this program (/proc/self/exe): " + ec.message());
    return p.string();
  }();
  return path;
}

// The launcher's variables (OpenMPI, PMIx) would make the child take the rank's place in the
// job; without them it starts as an MPI singleton. Running as root stays allowed.
bool launcher_variable(const char* entry) {
  for (const char* keep : {"OMPI_ALLOW_RUN_AS_ROOT=", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="})
    if (std::strncmp(entry, keep, std::strlen(keep)) == 0) return false;
  for (const char* prefix : {"OMPI_", "PMIX_", "OPAL_", "ORTE_", "PMI_", "HYDRA_", "MPIR_"})
    if (std::strncmp(entry, prefix, std::strlen(prefix)) == 0) return true;
  return false;
}

std::string read_all(int fd) {
  std::string text;
  if (::lseek(fd, 0, SEEK_SET) != 0) return text;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fd, buffer, sizeof buffer)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    text.append(buffer, std::size_t(n));
  }
  return text;
}

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

}  // namespace

CaseProcess::CaseProcess(const std::string& scene_file, const std::string& case_dir, int rank)
    : case_dir_(case_dir) {
  // Everything the child needs is built before fork: after it, only async-signal-safe calls.
  std::vector<std::string> args{this_executable(), "run",     scene_file,    "--out",
                                case_dir,          "--quiet", "--case-rank", std::to_string(rank)};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // A singleton that starts no OpenMPI daemon of its own: a quarter of a second less a case.
  std::string isolated = "OMPI_MCA_ess_singleton_isolated=1";
  std::vector<char*> envp;
  for (char** e = environ; *e != nullptr; ++e)
    if (!launcher_variable(*e)) envp.push_back(*e);
  envp.push_back(isolated.data());
  envp.push_back(nullptr);
  stderr_fd_ = ::memfd_create("demfem-case-stderr", MFD_CLOEXEC);
  const int null_fd = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
  if (stderr_fd_ < 0 || null_fd < 0)
    throw std::runtime_error(std::string("cannot start a case process: ") + std::strerror(errno));
  const pid_t parent = ::getpid();
  start_ = std::chrono::steady_clock::now();
  pid_ = ::fork();
  if (pid_ == 0) {
    // The case dies with the rank that runs it: no orphan writes into a sweep that is gone.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(null_fd, STDOUT_FILENO);
    ::dup2(stderr_fd_, STDERR_FILENO);
    ::syscall(SYS_close_range, 3U, ~0U, 0U);  // the rank's MPI sockets are not the case's
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::execve(argv[0], argv.data(), envp.data());
    static const char message[] = "demfem: error: cannot start the case process (execve)\n";
    if (::write(STDERR_FILENO, message, sizeof message - 1) < 0) {
    }
    ::_exit(127);
  }
  const int fork_errno = errno;
  ::close(null_fd);
  if (pid_ < 0) {
    ::close(stderr_fd_);
    throw std::runtime_error(std::string("cannot start a case process: fork: ") +
                             std::strerror(fork_errno));
  }
}

CaseProcess::~CaseProcess() {
  if (!ended_ && pid_ > 0) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    terminated_ = true;
    finish(status);
  }
  if (stderr_fd_ >= 0) ::close(stderr_fd_);
}

bool CaseProcess::poll() {
  if (ended_) return true;
  int status = 0;
  pid_t r;
  while ((r = ::waitpid(pid_, &status, WNOHANG)) < 0 && errno == EINTR) {
  }
  if (r == pid_) {
    finish(status);
    return true;
  }
  if (terminated_ && std::chrono::steady_clock::now() - terminated_at_ > std::chrono::seconds(10))
    ::kill(pid_, SIGKILL);
  return false;
}

void CaseProcess::terminate() {
  if (ended_ || terminated_) return;
  ::kill(pid_, SIGTERM);
  terminated_ = true;
  terminated_at_ = std::chrono::steady_clock::now();
}

void CaseProcess::finish(int status) {
  ended_ = true;
  outcome_.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // The child's error line is the row's error; its other lines (warnings) are passed on.
  std::string error_line, passed_on;
  const std::string text = read_all(stderr_fd_);
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    if (starts_with(line, "demfem: error: "))
      error_line = line.substr(std::strlen("demfem: error: "));
    else if (starts_with(line, "demfem: internal error: "))
      error_line = line.substr(std::strlen("demfem: internal error: "));
    else if (!starts_with(line, "demfem: interrupted") && !line.empty())
      passed_on += line + "\n";
  }
  if (!passed_on.empty()) std::fputs(passed_on.c_str(), stderr);

  const bool exited = WIFEXITED(status);
  const int code = exited ? WEXITSTATUS(status) : 0;
  if (exited && code == exit_ok) {
    outcome_.finished = true;
    return;
  }
  if ((exited && code == exit_interrupted) || (terminated_ && !exited)) {
    outcome_.interrupted = true;
  } else if (exited) {
    outcome_.error = !error_line.empty()
                         ? error_line
                         : "the case process exited with status " + std::to_string(code);
  } else {
    const int sig = WTERMSIG(status);
    outcome_.error = "the case process was killed by signal " + std::to_string(sig) + " (" +
                     ::strsignal(sig) + ")";
  }
  // A child that died leaves its staging folder (and its result, if it was killed after moving
  // it into place): the case is a failed row, so nothing of it stays in the sweep.
  if (!exited) {
    const fs::path dir(case_dir_);
    std::error_code ec;
    fs::remove_all(
        dir.parent_path() / ("." + dir.filename().string() + ".staging-" + std::to_string(pid_)),
        ec);
    fs::remove_all(dir, ec);
    fs::remove(case_dir_ + ".checkpoint.h5", ec);
    fs::remove(case_dir_ + ".checkpoint.h5.tmp", ec);
  }
}

}  // namespace demfem
