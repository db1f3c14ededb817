// The per-frame loop over a started FrameSource, the Pipeline and an optional arm.
#include "sqgrasp/runtime/loop.hpp"

#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

namespace sqgrasp::runtime {

std::int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Status LoopOptions::Validate() const {
  if (!(deadline_ms >= 0.0) || deadline_ms > 10000.0) {
    return Status::Error(StatusCode::kInvalidArgument, "deadline_ms: %g is not in [0, 10000]",
                         deadline_ms);
  }
  if (sched_fifo_priority < 0 || sched_fifo_priority > 99) {
    return Status::Error(StatusCode::kInvalidArgument, "sched_fifo_priority: %d is not in [0, 99]",
                         sched_fifo_priority);
  }
  if (trace_records < 64) {
    return Status::Error(StatusCode::kInvalidArgument, "trace_records: %d is below 64",
                         trace_records);
  }
  if (snapshot_every < 0 || snapshot_max_files < 1) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "snapshot_every must be >= 0 and snapshot_max_files >= 1");
  }
  if (snapshot_every > 0 && snapshot_dir.empty()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "snapshot_every %d needs snapshot_dir (the folder to write them into)",
                         snapshot_every);
  }
  if (capture_timeout_ms < 1 || no_frame_timeout_ms < capture_timeout_ms) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "capture_timeout_ms must be >= 1 and <= no_frame_timeout_ms");
  }
  return Status::Ok();
}

Loop::Loop(const LoopOptions& options, const PipelineOptions& pipeline,
           capture::FrameSource* source, Actuator* arm)
    : options_(options),
      pipeline_(std::make_unique<Pipeline>(pipeline)),
      source_(source),
      arm_(arm),
      cloud_(pipeline.camera.intrinsics.width, pipeline.camera.intrinsics.height, false,
             static_cast<std::size_t>(pipeline.capacities.frame_width) *
                 pipeline.capacities.frame_height),
      result_(pipeline_->MakeResult()),
      trace_(static_cast<std::size_t>(options.trace_records)),
      carried_px_(
          new std::int32_t[2 * static_cast<std::size_t>(pipeline.capacities.max_objects)]()) {}

void Loop::Push(TraceStage stage, int object, std::int64_t start_ns, std::int64_t end_ns) {
  TraceRecord r;
  r.frame = info_.frame_index;
  r.stage = stage;
  r.object = static_cast<std::int16_t>(object);
  r.start_ns = start_ns;
  r.end_ns = end_ns;
  r.capture_timestamp_s = info_.timestamp_s;
  trace_.Push(r);
}

void Loop::OnStage(PipelineStage stage, int object, std::int64_t start_ns, std::int64_t end_ns) {
  // PipelineStage kPlane .. kGrasp are TraceStage kPlane .. kGrasp.
  Push(static_cast<TraceStage>(static_cast<int>(stage) + 1), object, start_ns, end_ns);
  if (heartbeat_ != nullptr) heartbeat_->Beat();
}

std::int64_t Loop::arm_now_us() const {
  return arm_period_us_ > 0 ? arm_sim_us_ : MonotonicNs() / 1000;
}

capture::FrameStatus Loop::Step() {
  if (arm_period_us_ > 0) arm_sim_us_ += arm_period_us_;
  const std::int64_t capture_start = MonotonicNs();
  const capture::FrameStatus status = source_->Next(cloud_, info_, options_.capture_timeout_ms);
  const std::int64_t capture_end = MonotonicNs();
  if (heartbeat_ != nullptr) heartbeat_->Beat();
  if (status != capture::FrameStatus::kFrame) {
    if (arm_ != nullptr) arm_->Step(arm_now_us());
    return status;
  }
  Push(TraceStage::kCapture, -1, capture_start, capture_end);

  FrameReport& r = report_;
  r = FrameReport{};
  r.frame_index = info_.frame_index;
  r.timestamp_s = info_.timestamp_s;
  r.source_index = info_.source_index;
  const bool arm_busy = arm_ != nullptr && !arm_->idle();
  r.paused = arm_ != nullptr && arm_->moving() && options_.while_moving == WhileMoving::kPause;
  if (!r.paused) {
    FrameBudget budget;
    budget.monitor = this;
    if (options_.deadline_ms > 0.0) {
      budget.deadline_ns = capture_end + std::llround(options_.deadline_ms * 1e6);
      budget.first_px = carried_px_.get();
      budget.first_count = carried_count_;
    }
    pipeline_->ProcessFrame(cloud_, &result_, budget).IgnoreError();
    ++counters_.perceived;
  }

  // Decision.
  const std::int64_t decision_start = MonotonicNs();
  if (r.paused) {
    r.reason = "paused: the arm is moving";
  } else {
    const FrameResult& f = result_;
    r.object_count = f.object_count;
    r.deferred = f.deferred_count;
    counters_.deferred_objects += static_cast<std::uint64_t>(f.deferred_count);
    carried_count_ = 0;
    for (int k = 0; k < f.object_count; ++k) {
      const DetectedObject& o = f.objects[k];
      if (o.deferred && o.has_bbox) {
        carried_px_[2 * carried_count_] = (o.bbox_px[0] + o.bbox_px[2]) / 2;
        carried_px_[2 * carried_count_ + 1] = (o.bbox_px[1] + o.bbox_px[3]) / 2;
        ++carried_count_;
      }
    }
    if (f.best_object >= 0) {
      const Grasp& g = f.objects[f.best_object].grasps.grasps[f.best_grasp];
      r.best_object = f.best_object;
      r.best_grasp = f.best_grasp;
      r.best_score = g.score;
      r.best_position_F = g.position_F;
      r.reason = "ok";
      const bool warming_up = counters_.frames < static_cast<std::uint64_t>(options_.warmup_frames);
      if (arm_ != nullptr && !arm_busy && !warming_up) {
        r.handed_over = arm_->Begin(f, arm_now_us()).ok();
        if (r.handed_over) ++counters_.handed_over;
      }
    } else if (f.deferred_count > 0) {
      r.reason = "deadline";
    } else {
      const Status& why = f.status.ok() ? f.best_status : f.status;
      std::snprintf(reason_, sizeof(reason_), "%s", why.reason());
      r.reason = reason_;
    }
  }
  if (arm_ != nullptr) arm_->Step(arm_now_us());
  const std::int64_t frame_end = MonotonicNs();
  Push(TraceStage::kDecision, -1, decision_start, frame_end);
  Push(TraceStage::kFrame, -1, capture_end, frame_end);

  // Durations.
  r.stage_ms[static_cast<int>(TraceStage::kCapture)] = (capture_end - capture_start) * 1e-6;
  if (!r.paused) {
    const StageTiming& t = result_.timing;
    const double per_stage[] = {t.plane_ms, t.normals_ms, t.segment_ms, t.outliers_ms,
                                t.pose_ms,  t.mirror_ms,  t.fit_ms,     t.grasp_ms};
    for (int i = 0; i < kPipelineStageCount; ++i) r.stage_ms[i + 1] = per_stage[i];
  }
  r.stage_ms[static_cast<int>(TraceStage::kDecision)] = (frame_end - decision_start) * 1e-6;
  const double total_ms = (frame_end - capture_end) * 1e-6;
  r.stage_ms[static_cast<int>(TraceStage::kFrame)] = total_ms;
  r.deadline_miss = options_.deadline_ms > 0.0 && total_ms > options_.deadline_ms;
  ++counters_.frames;
  if (r.deadline_miss) ++counters_.deadline_misses;
  counters_.last_total_ms = total_ms;
  if (total_ms > counters_.max_total_ms) counters_.max_total_ms = total_ms;
  return status;
}

bool Loop::StopArm(const char* why, double timeout_s) {
  if (arm_ == nullptr) return true;
  arm_->Stop(why);
  const bool simulated = arm_period_us_ > 0;
  const std::int64_t until_us = arm_now_us() + std::llround(timeout_s * 1e6);
  while (true) {
    if (simulated) arm_sim_us_ += 1000;
    arm_->Step(arm_now_us());
    if (heartbeat_ != nullptr) heartbeat_->Beat();
    if (arm_->settled()) return true;
    if (arm_now_us() > until_us) return false;
    if (!simulated) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

namespace {

// Appends printf output to a fixed buffer; remembers when it did not fit.
struct Out {
  char* p;
  std::size_t cap;
  std::size_t n{0};
  bool overflow{false};
  void Add(const char* format, ...) __attribute__((format(printf, 2, 3)));
  // A JSON string: quotes, backslashes and control characters escaped.
  void String(const char* s) {
    Add("\"");
    for (; *s != '\0'; ++s) {
      const auto c = static_cast<unsigned char>(*s);
      if (c == '"' || c == '\\') {
        Add("\\%c", c);
      } else if (c < 0x20) {
        Add("\\u%04x", c);
      } else {
        Add("%c", c);
      }
    }
    Add("\"");
  }
  void Number(double v) {
    if (std::isfinite(v)) {
      Add("%.9g", v);
    } else {
      Add("null");
    }
  }
};

void Out::Add(const char* format, ...) {
  if (overflow) return;
  va_list args;
  va_start(args, format);
  const int w = std::vsnprintf(p + n, cap - n, format, args);
  va_end(args);
  if (w < 0 || static_cast<std::size_t>(w) >= cap - n) {
    overflow = true;
    return;
  }
  n += static_cast<std::size_t>(w);
}

}  // namespace

std::size_t FormatFrameJson(const FrameReport& r, char* out, std::size_t capacity) {
  if (capacity == 0) return 0;
  Out o{out, capacity};
  o.Add("{\"schema\": \"sqgrasp/1\", \"type\": \"frame\", \"frame_index\": %" PRIu64
        ", \"timestamp\": %.6f",
        r.frame_index, r.timestamp_s);
  o.Add(
      ", \"source_index\": %zu, \"paused\": %s, \"object_count\": %d, \"deferred\": %d, \"best\": ",
      r.source_index, r.paused ? "true" : "false", r.object_count, r.deferred);
  if (r.best_object >= 0) {
    o.Add("{\"object\": %d, \"grasp\": %d, \"score\": ", r.best_object, r.best_grasp);
    o.Number(r.best_score);
    o.Add(", \"position\": [");
    for (int i = 0; i < 3; ++i) {
      if (i > 0) o.Add(", ");
      o.Number(r.best_position_F[i]);
    }
    o.Add("]}");
  } else {
    o.Add("null");
  }
  o.Add(", \"handed_over\": %s, \"reason\": ", r.handed_over ? "true" : "false");
  o.String(r.reason);
  o.Add(", \"timing_ms\": {");
  for (int i = 0; i < kFrameStageCount; ++i) {
    const auto stage = static_cast<TraceStage>(i);
    if (i > 0) o.Add(", ");
    o.Add("\"%s\": ", stage == TraceStage::kFrame ? "total" : ToString(stage));
    o.Number(r.stage_ms[i]);
  }
  o.Add("}, \"deadline_miss\": %s}\n", r.deadline_miss ? "true" : "false");
  if (o.overflow) {
    out[0] = '\0';
    return 0;
  }
  return o.n;
}

}  // namespace sqgrasp::runtime
