#include "common/interrupt.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "common/errors.h"

namespace demfem {

volatile int stop_requested = 0;

namespace {

std::atomic<int> hold_offs{0};
std::atomic<pid_t> child{0};
std::mutex cleanup_mutex;
std::vector<std::string> cleanup_dirs;

extern "C" void request_stop(int) {
  stop_requested = 1;
}

void watch(double grace_seconds) {
  // The signals go to the main thread, whose blocking calls (waitpid for the report) they end.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  using clock = std::chrono::steady_clock;
  const auto poll = std::chrono::milliseconds(20);
  while (stop_requested == 0) std::this_thread::sleep_for(poll);
  const auto deadline = clock::now() + std::chrono::duration<double>(grace_seconds);
  while (clock::now() < deadline || hold_offs.load() > 0) std::this_thread::sleep_for(poll);
  if (const pid_t c = child.load(); c > 0) ::kill(c, SIGTERM);
  {
    const std::lock_guard<std::mutex> lock(cleanup_mutex);
    std::error_code ec;
    for (const std::string& dir : cleanup_dirs) std::filesystem::remove_all(dir, ec);
  }
  static const char message[] =
      "demfem: interrupted (the stage did not stop by itself in time); nothing was moved into "
      "the output\n";
  if (::write(STDERR_FILENO, message, sizeof message - 1) < 0) {
  }
  ::_exit(exit_interrupted);
}

}  // namespace

void install_stop_handlers(double grace_seconds) {
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  std::thread(watch, grace_seconds).detach();
}

ForcedExitHoldOff::ForcedExitHoldOff() {
  ++hold_offs;
}
ForcedExitHoldOff::~ForcedExitHoldOff() {
  --hold_offs;
}

void set_interruptible_child(pid_t pid) {
  child = pid;
}

void push_interrupt_cleanup(const std::string& staging_dir) {
  const std::lock_guard<std::mutex> lock(cleanup_mutex);
  cleanup_dirs.push_back(staging_dir);
}

void pop_interrupt_cleanup() {
  const std::lock_guard<std::mutex> lock(cleanup_mutex);
  if (!cleanup_dirs.empty()) cleanup_dirs.pop_back();
}

}  // namespace demfem
