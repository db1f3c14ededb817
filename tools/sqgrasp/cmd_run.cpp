// `sqgrasp run`: the per-frame loop (runtime/loop.hpp) as a service: capture -> pipeline ->
// decision -> the arm, until stopped, N frames, or the end of a finite source. Fields of
// its lines: docs/output.md, "The loop".
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "loop_source.hpp"
#include "run_arm.hpp"
#include "service.hpp"
#include "sqgrasp/io/json.hpp"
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
    "Log lines go to stderr (with <N> priority prefixes under systemd). Under systemd\n"
    "(NOTIFY_SOCKET): READY=1 after the warm-up, WATCHDOG=1, STATUS=, STOPPING=1.\n"
    "SIGTERM / SIGINT stop cleanly (a moving arm quick-stopped, the trace flushed): exit 0,\n"
    "as at the end of a finite source. Exit 4: the source lost or silent for\n"
    "loop.no_frame_timeout_ms; 2: bad flags or configuration, or a refused real-time\n"
    "setting with loop.realtime_required.\n";

// Writes the trace's new records to `file` (fully buffered: no allocation per line).
void DrainTrace(const runtime::TraceRing& ring, std::uint64_t* cursor, std::FILE* file) {
  static runtime::TraceRecord records[256];
  char line[160];
  std::size_t n = 0;
  while ((n = ring.Read(cursor, records, 256)) > 0) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t len = runtime::FormatTraceLine(records[i], line, sizeof(line));
      std::fwrite(line, 1, len, file);
    }
  }
}

void StatsJson(io::JsonWriter& w, const char* key, const runtime::LatencyStats& s) {
  w.Key(key).BeginObject();
  w.Field("min", s.min).Field("median", s.median).Field("p90", s.p90);
  w.Field("p99", s.p99).Field("max", s.max).EndObject();
}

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
  std::unique_ptr<PickActuator> arm;
  if (config.loop.arm != runtime::ArmKind::kNone) {
    const bool synthetic = config.capture.source == capture::SourceKind::kSynthetic;
    if (!config.arm.base_on_plane && !synthetic && !config.pipeline.camera.has_extrinsics) {
      throw UsageError(
          "configuration: arm.base is a pose in the world frame but camera.extrinsics are not "
          "set; set them or arm.base_on_plane: true");
    }
    try {
      arm = std::make_unique<PickActuator>(config, config.loop.arm,
                                           config.arm.base_on_plane || synthetic, &log);
    } catch (const std::runtime_error& e) {
      if (dynamic_cast<const UsageError*>(&e) != nullptr) throw;
      log.Log(runtime::LogLevel::kError, "arm: %s", e.what());
      return kExitFault;
    }
  }
  const std::unique_ptr<runtime::Loop> loop = [&] {
    try {
      return std::make_unique<runtime::Loop>(config.loop, config.pipeline, source.get(), arm.get());
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("configuration: ") + e.what());
    }
  }();

  std::FILE* trace = nullptr;
  static char trace_buffer[1 << 20];
  std::uint64_t trace_cursor = 0;
  if (const auto path = args.Get("--trace")) {
    trace = std::fopen(path->c_str(), "w");
    if (trace == nullptr) throw InputError(*path + ": cannot open the trace file for writing");
    std::setvbuf(trace, trace_buffer, _IOFBF, sizeof(trace_buffer));
    std::fputs(runtime::kTraceHeader, trace);
  }
  // The last frames' totals for the summary (a window for a service that runs for days).
  const std::size_t window =
      frames_wanted > 0 ? static_cast<std::size_t>(std::min<long>(frames_wanted, 1 << 20)) : 65536;
  std::vector<double> totals(window);
  std::vector<double> sorted(window);
  std::uint64_t reported = 0;  // frames after the warm-up, and their counts
  std::uint64_t misses = 0;
  std::uint64_t deferred = 0;
  std::uint64_t handed_over = 0;

  ServiceNotifier notifier;
  loop->set_heartbeat(&notifier);
  log.Log(runtime::LogLevel::kInfo, "run: source %s, arm %s, deadline %.1f ms, while moving %s%s",
          source->name(),
          config.loop.arm == runtime::ArmKind::kNone   ? "none"
          : config.loop.arm == runtime::ArmKind::kMock ? "mock HAL"
                                                       : "drive simulator (in-process bus)",
          config.loop.deadline_ms,
          config.loop.while_moving == runtime::WhileMoving::kPause ? "pause" : "perceive",
          notifier.watchdog_enabled() ? ", watchdog on" : "");

  const char* stopped_by = "frames";
  int exit_code = kExitOk;
  int warm = 0;
  double waiting_since = capture::MonotonicSeconds();
  double last_status = capture::MonotonicSeconds();
  bool ready = false;
  char line[2048];
  while (true) {
    if (StopSignal() != 0) {
      stopped_by = "signal";
      break;
    }
    if (!ready && warm >= config.loop.warmup_frames) {
      notifier.Ready();
      ready = true;
      log.Log(runtime::LogLevel::kInfo, "ready after %d warm-up frames", warm);
    }
    const capture::FrameStatus status = loop->Step();
    notifier.Tick(loop->counters(), arm != nullptr && !arm->idle());
    if (trace != nullptr) DrainTrace(loop->trace(), &trace_cursor, trace);
    if (status == capture::FrameStatus::kEndOfStream) {
      stopped_by = "end_of_stream";
      break;
    }
    if (status == capture::FrameStatus::kDeviceLost ||
        (status == capture::FrameStatus::kNoFrameYet &&
         capture::MonotonicSeconds() - waiting_since > 1e-3 * config.loop.no_frame_timeout_ms)) {
      log.Log(runtime::LogLevel::kError, "%s: %s", source->name(),
              status == capture::FrameStatus::kDeviceLost ? "device lost" : "no frame");
      stopped_by = "source_lost";
      exit_code = kExitFault;
      break;
    }
    if (status != capture::FrameStatus::kFrame) continue;
    waiting_since = capture::MonotonicSeconds();
    if (!ready) {
      ++warm;
      continue;
    }
    const runtime::FrameReport& r = loop->report();
    totals[reported % window] = r.stage_ms[static_cast<int>(runtime::TraceStage::kFrame)];
    ++reported;
    misses += r.deadline_miss ? 1 : 0;
    deferred += static_cast<std::uint64_t>(r.deferred);
    handed_over += r.handed_over ? 1 : 0;
    if (r.deadline_miss) {
      log.Log(runtime::LogLevel::kNotice,
              "frame %llu: deadline miss, %.1f ms (%d objects left out)",
              static_cast<unsigned long long>(r.frame_index),
              r.stage_ms[static_cast<int>(runtime::TraceStage::kFrame)], r.deferred);
    }
    if (json) {
      const std::size_t n = runtime::FormatFrameJson(r, line, sizeof(line));
      std::fwrite(line, 1, n, report);
      std::fflush(report);
    } else if (capture::MonotonicSeconds() - last_status >= config.loop.status_period_s) {
      last_status = capture::MonotonicSeconds();
      const runtime::LoopCounters& c = loop->counters();
      log.Log(runtime::LogLevel::kInfo,
              "status: %llu frames, %llu deadline misses, last %.1f ms, max %.1f ms, picks %d "
              "started / %d placed",
              static_cast<unsigned long long>(reported), static_cast<unsigned long long>(misses),
              c.last_total_ms, c.max_total_ms, arm ? arm->picks_started() : 0,
              arm ? arm->picks_placed() : 0);
    }
    if (frames_wanted > 0 && reported >= static_cast<std::uint64_t>(frames_wanted)) break;
  }

  notifier.Stopping();
  const int signal_number = StopSignal();
  if (signal_number != 0) log.Log(runtime::LogLevel::kInfo, "signal %d: stopping", signal_number);
  char why[40];
  std::snprintf(why, sizeof(why), "stop: %s", stopped_by);
  const bool settled = loop->StopArm(why, 3.0);
  if (!settled) log.Log(runtime::LogLevel::kError, "arm: not settled 3 s after the stop");
  source->Stop();
  if (trace != nullptr) {
    DrainTrace(loop->trace(), &trace_cursor, trace);
    if (loop->trace().overwritten() > 0) {
      log.Log(runtime::LogLevel::kWarning, "trace: the ring overflowed; records lost");
    }
    std::fclose(trace);
  }

  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(reported, window));
  std::copy(totals.begin(), totals.begin() + static_cast<long>(n), sorted.begin());
  const runtime::LatencyStats total = runtime::Summarize(sorted.data(), n);
  if (json) {
    io::JsonWriter w(0);
    w.BeginObject().Field("schema", io::kSchema).Field("type", "summary");
    w.Field("frames", static_cast<long long>(reported));
    w.Field("deadline_ms", config.loop.deadline_ms);
    w.Field("deadline_misses", static_cast<long long>(misses));
    w.Field("deferred_objects", static_cast<long long>(deferred));
    w.Field("handed_over", static_cast<long long>(handed_over));
    w.Field("picks_started", arm ? arm->picks_started() : 0);
    w.Field("picks_placed", arm ? arm->picks_placed() : 0);
    w.Field("stopped_by", stopped_by).Field("exit", exit_code);
    StatsJson(w, "total_ms", total);
    w.EndObject();
    std::fprintf(report, "%s\n", w.str().c_str());
  } else {
    std::fprintf(report,
                 "run: %llu frames, %llu deadline misses (%.1f ms), total median %.1f ms, p99 "
                 "%.1f ms, max %.1f ms; picks %d started, %d placed; stopped by %s\n",
                 static_cast<unsigned long long>(reported), static_cast<unsigned long long>(misses),
                 config.loop.deadline_ms, total.median, total.p99, total.max,
                 arm ? arm->picks_started() : 0, arm ? arm->picks_placed() : 0, stopped_by);
  }
  std::fclose(report);
  return exit_code;
}

}  // namespace sqgrasp::cli
