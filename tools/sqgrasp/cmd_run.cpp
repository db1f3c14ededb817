// `sqgrasp run`: the per-frame loop (runtime/loop.hpp) as a service: capture -> pipeline ->
// decision -> the arm, until stopped, N frames, or the end of a finite source. Fields of
// its lines: docs/output.md, "The loop".
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "loop_source.hpp"
#include "run_service.hpp"
#include "service.hpp"
#include "sqgrasp/runtime/loop.hpp"
#include "sqgrasp/runtime/trace.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp run --config FILE [--frames N] [--json] [--trace FILE]\n"
    "\n"
    "The per-frame loop: each frame from the configured source (capture section) goes\n"
    "through the pipeline, the frame's best grasp is chosen and, when an arm is configured\n"
    "(loop.arm mock | sim) and idle, handed to the pick sequence. loop.deadline_ms bounds a\n"
    "frame's work (0 = off); loop.while_moving: pause | perceive.\n"
    "\n"
    "  --config FILE   the configuration (e.g. config/sim.yaml, config/sim-perception.yaml)\n"
    "  --frames N      stop after N frames (after the warm-up); default: until stopped\n"
    "  --json          one JSON line per frame and a summary line; otherwise a status line\n"
    "                  every loop.status_period_s\n"
    "  --trace FILE    stream every stage's start and end (CSV, docs/output.md) to FILE\n"
    "Snapshots (loop.snapshot_every, loop.snapshot_dir): the frame's overlay PNG every N\n"
    "perceived frames, and one on SIGUSR1.\n"
    "Log lines go to stderr (with <N> priority prefixes under systemd). Under systemd\n"
    "(NOTIFY_SOCKET): READY=1 after the warm-up, WATCHDOG=1, STATUS=, STOPPING=1.\n"
    "SIGTERM / SIGINT stop cleanly (a moving arm quick-stopped, the trace flushed): exit 0,\n"
    "as at the end of a finite source. Exit 4: the source lost or silent for\n"
    "loop.no_frame_timeout_ms; 2: bad flags or configuration, or a refused real-time\n"
    "setting with loop.realtime_required.\n";

}  // namespace

int RunRun(Args& args) {
  if (!args.Parse({"--config", "--frames", "--trace"}, {"--json"})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (!args.Has("--config")) throw UsageError("--config FILE is required");
  const Config config = LoadConfigOrDefault(args);
  const long frames_wanted = args.GetInt("--frames", 0, 1, 1000000000);
  const bool json = args.Has("--json");
  Logger log(config.log.level);
  InstallStopSignals();

  if (!ApplyRealtime(config.loop, log) && config.loop.realtime_required) {
    log.Log(runtime::LogLevel::kError,
            "loop.realtime_required: a real-time setting was refused (above); stopping");
    return kExitUsage;
  }

  // Our lines keep the real stdout; whatever a camera library prints goes to stderr.
  std::fflush(stdout);
  const int report_fd = dup(STDOUT_FILENO);
  std::FILE* report = report_fd >= 0 ? fdopen(report_fd, "w") : nullptr;
  if (report == nullptr) throw InputError("stdout: cannot duplicate");
  dup2(STDERR_FILENO, STDOUT_FILENO);
  static char report_buffer[1 << 16];
  std::setvbuf(report, report_buffer, _IOFBF, sizeof(report_buffer));

  std::unique_ptr<capture::FrameSource> source;
  try {
    source = StartFrameSource(config, log);
  } catch (const HardwareError& e) {
    log.Log(runtime::LogLevel::kError, "%s", e.what());
    return kExitFault;
  }
  std::FILE* trace = nullptr;
  static char trace_buffer[1 << 20];
  if (const auto path = args.Get("--trace")) {
    trace = std::fopen(path->c_str(), "w");
    if (trace == nullptr) throw InputError(*path + ": cannot open the trace file for writing");
    std::setvbuf(trace, trace_buffer, _IOFBF, sizeof(trace_buffer));
    std::fputs(runtime::kTraceHeader, trace);
  }
  RunOutputs outputs;
  outputs.report = report;
  outputs.json = json;
  outputs.trace = trace;
  // The last frames' totals for the summary (a window for a service that runs for days).
  outputs.window =
      frames_wanted > 0 ? static_cast<std::size_t>(std::min<long>(frames_wanted, 1 << 20)) : 65536;
  std::unique_ptr<RunService> service;
  try {
    service = std::make_unique<RunService>(config, source.get(), &log, outputs);
  } catch (const std::runtime_error& e) {
    if (dynamic_cast<const UsageError*>(&e) != nullptr) throw;
    log.Log(runtime::LogLevel::kError, "arm: %s", e.what());
    return kExitFault;
  }

  const char* stopped_by = "frames";
  int exit_code = kExitOk;
  while (true) {
    if (StopSignal() != 0) {
      stopped_by = "signal";
      break;
    }
    if (TakeSnapshotSignal()) service->RequestSnapshot();
    const RunEvent event = service->Step();
    if (event == RunEvent::kEndOfStream) {
      stopped_by = "end_of_stream";
      break;
    }
    if (event == RunEvent::kSourceLost) {
      stopped_by = "source_lost";
      exit_code = kExitFault;
      break;
    }
    if (event == RunEvent::kFrame && frames_wanted > 0 &&
        service->reported() >= static_cast<std::uint64_t>(frames_wanted)) {
      break;
    }
  }
  const int signal_number = StopSignal();
  if (signal_number != 0) log.Log(runtime::LogLevel::kInfo, "signal %d: stopping", signal_number);
  service->Finish(stopped_by, exit_code);
  source->Stop();
  if (trace != nullptr) std::fclose(trace);
  std::fclose(report);
  return exit_code;
}

}  // namespace sqgrasp::cli
