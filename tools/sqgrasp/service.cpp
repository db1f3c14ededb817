// Logging, real-time settings, sd_notify and the stop signals of `sqgrasp run`.
#include "service.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sqgrasp::cli {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
void OnStopSignal(int s) { g_stop_signal = s; }
volatile std::sig_atomic_t g_snapshot_signal = 0;
void OnSnapshotSignal(int) { g_snapshot_signal = 1; }

// Touches `kb` KiB of stack so that its pages are resident (with mlockall: locked).
__attribute__((noinline)) void PrefaultStack(int kb) {
  constexpr int kChunk = 4096;
  unsigned char page[kChunk];
  std::memset(page, 1, sizeof(page));
  asm volatile("" : : "r"(page) : "memory");  // the writes stay
  if (kb > 4) PrefaultStack(kb - 4);
}

}  // namespace

Logger::Logger(runtime::LogLevel level)
    : level_(level), journal_(std::getenv("JOURNAL_STREAM") != nullptr) {}

void Logger::Log(runtime::LogLevel level, const char* format, ...) {
  if (static_cast<int>(level) > static_cast<int>(level_)) return;
  char line[512];
  int n = journal_ ? std::snprintf(line, sizeof(line), "<%d>", static_cast<int>(level))
                   : std::snprintf(line, sizeof(line), "sqgrasp: ");
  va_list args;
  va_start(args, format);
  const int w =
      std::vsnprintf(line + n, sizeof(line) - static_cast<std::size_t>(n) - 1, format, args);
  va_end(args);
  if (w > 0) n += std::min(w, static_cast<int>(sizeof(line)) - n - 2);
  line[n++] = '\n';
  // One write per line, so that lines of concurrent writers do not interleave.
  std::fwrite(line, 1, static_cast<std::size_t>(n), stderr);
  std::fflush(stderr);
}

bool ApplyRealtime(const runtime::LoopOptions& o, Logger& log) {
  bool all = true;
  using runtime::LogLevel;
  if (o.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(o.cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) {
      log.Log(LogLevel::kWarning, "loop.cpu %d: sched_setaffinity refused: %s", o.cpu,
              std::strerror(errno));
      all = false;
    }
  }
  if (o.sched_fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = o.sched_fifo_priority;
    if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); err != 0) {
      log.Log(LogLevel::kWarning,
              "loop.sched_fifo_priority %d: SCHED_FIFO refused: %s (needs LimitRTPRIO or "
              "CAP_SYS_NICE)",
              o.sched_fifo_priority, std::strerror(err));
      all = false;
    }
  }
  if (o.mlockall && ::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    log.Log(LogLevel::kWarning,
            "loop.mlockall: mlockall refused: %s (needs LimitMEMLOCK=infinity or CAP_IPC_LOCK)",
            std::strerror(errno));
    all = false;
  }
  if (o.prefault_stack_kb > 0) PrefaultStack(o.prefault_stack_kb);
  return all;
}

ServiceNotifier::ServiceNotifier() {
  enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  std::uint64_t usec = 0;
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0) watchdog_us_ = usec;
}

void ServiceNotifier::Ready() {
  if (enabled_) sd_notify(0, "READY=1\nSTATUS=running");
  last_ping_ns_ = runtime::MonotonicNs();
}

void ServiceNotifier::Stopping() {
  if (enabled_) sd_notify(0, "STOPPING=1\nSTATUS=stopping");
}

void ServiceNotifier::Beat() {
  if (!enabled_ || watchdog_us_ == 0) return;
  const std::int64_t now = runtime::MonotonicNs();
  // A little before the quarter, so that the pings come at least every quarter.
  if (now - last_ping_ns_ >= static_cast<std::int64_t>(watchdog_us_) * 1000 / 5) {
    sd_notify(0, "WATCHDOG=1");
    last_ping_ns_ = now;
  }
}

void ServiceNotifier::Tick(const runtime::LoopCounters& c, bool arm_moving) {
  if (!enabled_) return;
  Beat();
  const std::int64_t now = runtime::MonotonicNs();
  if (now - last_status_ns_ >= 1000000000LL) {
    char status[160];
    std::snprintf(status, sizeof(status),
                  "STATUS=frames %llu, deadline misses %llu, last frame %.1f ms%s",
                  static_cast<unsigned long long>(c.frames),
                  static_cast<unsigned long long>(c.deadline_misses), c.last_total_ms,
                  arm_moving ? ", arm moving" : "");
    sd_notify(0, status);
    last_status_ns_ = now;
  }
}

void InstallStopSignals() {
  struct sigaction a {};
  a.sa_handler = OnStopSignal;
  sigemptyset(&a.sa_mask);
  sigaction(SIGTERM, &a, nullptr);
  sigaction(SIGINT, &a, nullptr);
  struct sigaction u {};
  u.sa_handler = OnSnapshotSignal;
  sigemptyset(&u.sa_mask);
  sigaction(SIGUSR1, &u, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

int StopSignal() { return g_stop_signal; }

bool TakeSnapshotSignal() {
  if (g_snapshot_signal == 0) return false;
  g_snapshot_signal = 0;
  return true;
}

}  // namespace sqgrasp::cli
