// The process of `sqgrasp run` (see run_service.hpp).
#include "run_service.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "cli.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/runtime/trace.hpp"

namespace sqgrasp::cli {
namespace {

std::unique_ptr<PickActuator> MakeArm(const Config& config, Logger* log) {
  if (config.loop.arm == runtime::ArmKind::kNone) return nullptr;
  const bool synthetic = config.capture.source == capture::SourceKind::kSynthetic;
  if (!config.arm.base_on_plane && !synthetic && !config.pipeline.camera.has_extrinsics) {
    throw UsageError(
        "configuration: arm.base is a pose in the world frame but camera.extrinsics are not "
        "set; set them or arm.base_on_plane: true");
  }
  return std::make_unique<PickActuator>(config, config.loop.arm,
                                        config.arm.base_on_plane || synthetic, log);
}

std::unique_ptr<runtime::Loop> MakeLoop(const Config& config, capture::FrameSource* source,
                                        PickActuator* arm) {
  try {
    return std::make_unique<runtime::Loop>(config.loop, config.pipeline, source, arm);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("configuration: ") + e.what());
  }
}

void StatsJson(io::JsonWriter& w, const char* key, const runtime::LatencyStats& s) {
  w.Key(key).BeginObject();
  w.Field("min", s.min).Field("median", s.median).Field("p90", s.p90);
  w.Field("p99", s.p99).Field("max", s.max).EndObject();
}

}  // namespace

RunService::RunService(const Config& config, capture::FrameSource* source, Logger* log,
                       const RunOutputs& outputs)
    : config_(config),
      source_(source),
      log_(log),
      out_(outputs),
      arm_(MakeArm(config, log)),
      loop_(MakeLoop(config, source, arm_.get())),
      snapshots_(config, log),
      totals_(std::max<std::size_t>(outputs.window, 1)),
      sorted_(std::max<std::size_t>(outputs.window, 1)),
      records_(256) {
  loop_->set_heartbeat(&notifier_);
  if (out_.simulated_arm_period_us > 0) loop_->SimulateArmClock(out_.simulated_arm_period_us);
  log_->Log(runtime::LogLevel::kInfo,
            "run: source %s, arm %s, deadline %.1f ms, while moving %s%s%s", source->name(),
            config.loop.arm == runtime::ArmKind::kNone   ? "none"
            : config.loop.arm == runtime::ArmKind::kMock ? "mock HAL"
                                                         : "drive simulator (in-process bus)",
            config.loop.deadline_ms,
            config.loop.while_moving == runtime::WhileMoving::kPause ? "pause" : "perceive",
            notifier_.watchdog_enabled() ? ", watchdog on" : "",
            snapshots_.enabled() ? ", snapshots on" : "");
  waiting_since_ = capture::MonotonicSeconds();
  last_status_ = waiting_since_;
}

void RunService::DrainTrace() {
  if (out_.trace == nullptr) return;
  // Records overwritten before they were read: lost to the file.
  const runtime::TraceRing& ring = loop_->trace();
  const std::uint64_t oldest =
      ring.written() > ring.capacity() ? ring.written() - ring.capacity() : 0;
  if (trace_cursor_ < oldest) trace_lost_ += oldest - trace_cursor_;
  std::size_t n = 0;
  while ((n = loop_->trace().Read(&trace_cursor_, records_.data(), records_.size())) > 0) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t len = runtime::FormatTraceLine(records_[i], line_, sizeof(line_));
      std::fwrite(line_, 1, len, out_.trace);
    }
  }
}

RunEvent RunService::Step() {
  if (!ready_ && warm_ >= config_.loop.warmup_frames) {
    notifier_.Ready();
    ready_ = true;
    log_->Log(runtime::LogLevel::kInfo, "ready after %d warm-up frames", warm_);
  }
  const capture::FrameStatus status = loop_->Step();
  notifier_.Tick(loop_->counters(), arm_ != nullptr && arm_->moving());
  if (status == capture::FrameStatus::kFrame) snapshots_.AfterFrame(*loop_);
  DrainTrace();
  if (status == capture::FrameStatus::kEndOfStream) return RunEvent::kEndOfStream;
  if (status == capture::FrameStatus::kDeviceLost ||
      (status == capture::FrameStatus::kNoFrameYet &&
       capture::MonotonicSeconds() - waiting_since_ > 1e-3 * config_.loop.no_frame_timeout_ms)) {
    log_->Log(runtime::LogLevel::kError, "%s: %s", source_->name(),
              status == capture::FrameStatus::kDeviceLost ? "device lost" : "no frame");
    return RunEvent::kSourceLost;
  }
  if (status != capture::FrameStatus::kFrame) return RunEvent::kNoFrame;
  waiting_since_ = capture::MonotonicSeconds();
  if (!ready_) {
    ++warm_;
    return RunEvent::kWarmUp;
  }
  const runtime::FrameReport& r = loop_->report();
  const double total_ms = r.stage_ms[static_cast<int>(runtime::TraceStage::kFrame)];
  totals_[reported_ % totals_.size()] = total_ms;
  ++reported_;
  misses_ += r.deadline_miss ? 1 : 0;
  deferred_ += static_cast<std::uint64_t>(r.deferred);
  handed_over_ += r.handed_over ? 1 : 0;
  if (r.deadline_miss) {
    log_->Log(runtime::LogLevel::kNotice,
              "frame %llu: deadline miss, %.1f ms (%d objects left out)",
              static_cast<unsigned long long>(r.frame_index), total_ms, r.deferred);
  }
  if (out_.json) {
    const std::size_t n = runtime::FormatFrameJson(r, line_, sizeof(line_));
    if (out_.report != nullptr) {
      std::fwrite(line_, 1, n, out_.report);
      std::fflush(out_.report);
    }
  } else if (capture::MonotonicSeconds() - last_status_ >= config_.loop.status_period_s) {
    last_status_ = capture::MonotonicSeconds();
    const runtime::LoopCounters& c = loop_->counters();
    log_->Log(runtime::LogLevel::kInfo,
              "status: %llu frames, %llu deadline misses, last %.1f ms, max %.1f ms, picks %d "
              "started / %d placed",
              static_cast<unsigned long long>(reported_), static_cast<unsigned long long>(misses_),
              c.last_total_ms, c.max_total_ms, arm_ ? arm_->picks_started() : 0,
              arm_ ? arm_->picks_placed() : 0);
  }
  return RunEvent::kFrame;
}

void RunService::Finish(const char* stopped_by, int exit_code, double arm_timeout_s) {
  notifier_.Stopping();
  char why[48];
  std::snprintf(why, sizeof(why), "stop: %s", stopped_by);
  settled_ = loop_->StopArm(why, arm_timeout_s);
  if (!settled_) {
    log_->Log(runtime::LogLevel::kError, "arm: not settled %.0f s after the stop", arm_timeout_s);
  }
  if (out_.trace != nullptr) {
    DrainTrace();
    if (trace_lost_ > 0) {
      log_->Log(runtime::LogLevel::kWarning,
                "trace: %llu records overwritten in the ring before they were written out",
                static_cast<unsigned long long>(trace_lost_));
    }
    std::fflush(out_.trace);
  }
  if (out_.report == nullptr) return;
  const std::size_t n =
      static_cast<std::size_t>(std::min<std::uint64_t>(reported_, totals_.size()));
  std::copy(totals_.begin(), totals_.begin() + static_cast<long>(n), sorted_.begin());
  const runtime::LatencyStats total = runtime::Summarize(sorted_.data(), n);
  if (out_.json) {
    io::JsonWriter w(0);
    w.BeginObject().Field("schema", io::kSchema).Field("type", "summary");
    w.Field("frames", static_cast<long long>(reported_));
    w.Field("deadline_ms", config_.loop.deadline_ms);
    w.Field("deadline_misses", static_cast<long long>(misses_));
    w.Field("deferred_objects", static_cast<long long>(deferred_));
    w.Field("handed_over", static_cast<long long>(handed_over_));
    w.Field("picks_started", arm_ ? arm_->picks_started() : 0);
    w.Field("picks_placed", arm_ ? arm_->picks_placed() : 0);
    w.Field("snapshots", snapshots_.written());
    w.Field("arm_settled", settled_);
    w.Field("stopped_by", stopped_by).Field("exit", exit_code);
    StatsJson(w, "total_ms", total);
    w.EndObject();
    std::fprintf(out_.report, "%s\n", w.str().c_str());
  } else {
    std::fprintf(out_.report,
                 "run: %llu frames, %llu deadline misses (%.1f ms), total median %.1f ms, p99 "
                 "%.1f ms, max %.1f ms; picks %d started, %d placed; stopped by %s\n",
                 static_cast<unsigned long long>(reported_),
                 static_cast<unsigned long long>(misses_), config_.loop.deadline_ms, total.median,
                 total.p99, total.max, arm_ ? arm_->picks_started() : 0,
                 arm_ ? arm_->picks_placed() : 0, stopped_by);
  }
  std::fflush(out_.report);
}

}  // namespace sqgrasp::cli
