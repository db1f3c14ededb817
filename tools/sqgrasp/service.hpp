// The service edge of `sqgrasp run`: log lines on stderr (with sd-daemon priority prefixes
// under systemd), the real-time settings of the loop section, the service manager's
// notifications (sd_notify of libsystemd) and the stop signals. Nothing here allocates
// after Start-up, so that the loop's frames stay allocation-free with it.
#pragma once

#include <csignal>
#include <cstdint>

#include "sqgrasp/runtime/loop.hpp"

namespace sqgrasp::cli {

// One line per event on stderr: "<N>text" when JOURNAL_STREAM is set (sd-daemon(3)
// priority prefixes, 3 error .. 7 debug), "sqgrasp: text" otherwise; lines above the
// configured level are dropped. Formats into a fixed buffer (no allocation).
class Logger {
 public:
  explicit Logger(runtime::LogLevel level);
  void Log(runtime::LogLevel level, const char* format, ...) __attribute__((format(printf, 3, 4)));
  bool journal() const { return journal_; }

 private:
  runtime::LogLevel level_;
  bool journal_;
};

// Applies the loop section's real-time settings, each optional, in this order: CPU
// affinity, SCHED_FIFO priority, mlockall, prefaulted stack. A refusal is one warning line
// naming the setting and the system's reason; returns false when one was refused.
bool ApplyRealtime(const runtime::LoopOptions& options, Logger& log);

// The service manager, when NOTIFY_SOCKET is set (else every call does nothing):
// READY=1, STATUS=..., WATCHDOG=1 at least every quarter of WATCHDOG_USEC, STOPPING=1.
class ServiceNotifier final : public runtime::Heartbeat {
 public:
  ServiceNotifier();
  // The loop's heartbeat: pings the watchdog when due (no STATUS).
  void Beat() override;
  void Ready();
  void Stopping();
  // Pings the watchdog when a quarter of its period has passed since the last ping, and
  // sends STATUS= with the counters about once a second. Call at least every few frames.
  void Tick(const runtime::LoopCounters& counters, bool arm_moving);
  bool watchdog_enabled() const { return watchdog_us_ > 0; }
  std::uint64_t watchdog_us() const { return watchdog_us_; }

 private:
  bool enabled_{false};
  std::uint64_t watchdog_us_{0};
  std::int64_t last_ping_ns_{0};
  std::int64_t last_status_ns_{0};
};

// SIGTERM and SIGINT set StopSignal(); SIGPIPE is ignored (a closed reader of stdout or of
// the trace must not kill the service).
void InstallStopSignals();
int StopSignal();
// SIGUSR1 (installed by InstallStopSignals) asks for a snapshot: true once per signal.
bool TakeSnapshotSignal();

}  // namespace sqgrasp::cli
