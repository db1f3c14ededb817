// The per-frame loop: capture -> Pipeline::ProcessFrame -> decision -> (an arm configured
// and idle) the best grasp handed to the arm, every frame, with per-stage spans in a trace
// ring and a frame deadline. Config sections `loop` and `log` (config/sqgrasp.yaml).
//
// Frame deadline (LoopOptions::deadline_ms > 0): the frame's budget starts when capture has
// delivered it and covers the pipeline and the decision. The per-object stages and grasp
// planning take the objects in the FrameBudget's priority order (pipeline.hpp: those left
// out last frame first, then the largest by pixel count) and stop taking objects once the
// budget is spent, so that a frame overruns it by at most one object's fit and grasp work;
// the objects left out carry the reason "deadline" and come first next frame. A frame whose
// pipeline and decision took longer than the deadline is a miss: counted, never fatal. With
// deadline_ms = 0 the pipeline runs without a deadline and the loop's output depends on the
// frames and the configuration alone.
//
// Nothing is handed to the arm during the first warmup_frames frames. While the arm moves
// (Actuator::moving()), while_moving = pause skips perception (the
// frame is still taken from the source, which paces the loop, and reported as paused);
// perceive runs the pipeline without handing anything over.
//
// Start-up (the constructor, Warm-up) allocates; Step() allocates nothing (the FrameSource,
// the pipeline, the trace ring and the report are sized at start), nor does
// FormatFrameJson. The loop knows no files, signals or service manager: its caller (the
// `sqgrasp run` edge) drains the trace, prints the report, and decides when to stop.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/runtime/trace.hpp"

namespace sqgrasp::runtime {

enum class WhileMoving : std::uint8_t { kPause, kPerceive };
// Which arm `sqgrasp run` drives: none (the perception service alone), the in-process mock
// HAL whose gripper closes on the perceived superquadrics, or the CANopen master against the
// drive simulator on an in-process bus (as `sqgrasp pick --hal sim`).
enum class ArmKind : std::uint8_t { kNone, kMock, kSim };

struct LoopOptions {
  double deadline_ms{33.3};  // 0 = no deadline (deterministic)
  WhileMoving while_moving{WhileMoving::kPause};
  ArmKind arm{ArmKind::kNone};
  int warmup_frames{3};           // run before READY, not reported
  int capture_timeout_ms{200};    // one FrameSource::Next waits at most this
  int no_frame_timeout_ms{5000};  // no frame for this long: the source is lost
  int trace_records{65536};       // the trace ring's capacity, records
  double status_period_s{5.0};    // status line period without --json, s
  // Real-time settings, each optional; applied by the program at start.
  bool mlockall{false};           // lock all current and future pages
  int sched_fifo_priority{0};     // SCHED_FIFO at this priority (1..99); 0 = leave
  int cpu{-1};                    // pin to this CPU; -1 = leave
  int prefault_stack_kb{0};       // touch this much stack at start; 0 = leave
  bool realtime_required{false};  // a refused setting is fatal (exit 2), else one line
  // Snapshots, taken by the service edge after a frame (outside its deadline).
  int snapshot_every{0};        // perceived frames between snapshots; 0 = on request only
  std::string snapshot_dir;     // "" = no snapshots
  int snapshot_max_files{100};  // the oldest snapshot file is deleted beyond this count
  Status Validate() const;
};

enum class LogLevel : std::uint8_t { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };
struct LogOptions {
  LogLevel level{LogLevel::kInfo};  // lines above this level are dropped
};

// The arm side of the loop, implemented at the edge over the HAL and the pick sequence.
// None of these may allocate once the loop runs (Begin included: what a pick needs is
// made at start).
class Actuator {
 public:
  virtual ~Actuator() = default;
  // Ready for a new pick (no sequence running, no fault).
  virtual bool idle() const = 0;
  // A pick under way or a stop being carried out (while_moving applies). An arm stopped by
  // a fault is neither idle nor moving: perception goes on, nothing is handed over.
  virtual bool moving() const = 0;
  // Hands the frame's grasps over (result->best_object >= 0); kOk when a pick started.
  virtual Status Begin(const FrameResult& result, std::int64_t now_us) = 0;
  // Advances the HAL and the pick sequence to now_us (steady_clock microseconds).
  virtual void Step(std::int64_t now_us) = 0;
  // Requests the safe state (a moving arm quick-stopped, a held object kept); Step goes on
  // bringing it there.
  virtual void Stop(const char* why) = 0;
  // Nothing is moving and no transition is pending (the safe state after Stop).
  virtual bool settled() const = 0;
  // Picks started and placed, for the status line.
  virtual int picks_started() const = 0;
  virtual int picks_placed() const = 0;
};

// Called between the stages of a frame and while the arm is brought to a stop, so that a
// liveness signal (a service watchdog) keeps coming during long frames and stops when a
// stage hangs. Must not allocate.
class Heartbeat {
 public:
  virtual ~Heartbeat() = default;
  virtual void Beat() = 0;
};

// Stage durations of one frame, ms, in TraceStage order (per-object stages summed over
// the objects); kFrame holds the total the deadline bounds.
using StageMs = std::array<double, kFrameStageCount>;

// What one frame gave: the per-frame line of `sqgrasp run --json` (docs/output.md).
struct FrameReport {
  std::uint64_t frame_index{0};
  double timestamp_s{0.0};  // the capture timestamp, steady_clock seconds
  std::size_t source_index{0};
  bool paused{false};  // perception skipped: the arm was moving (while_moving = pause)
  int object_count{0};
  int deferred{0};  // objects left out for the deadline
  int best_object{-1};
  int best_grasp{-1};
  double best_score{0.0};
  Eigen::Vector3d best_position_F{Eigen::Vector3d::Zero()};
  bool handed_over{false};  // the best grasp went to the arm this frame
  // "ok" with a best grasp; "deadline" when objects were left out and none of the others
  // gave a grasp; "paused: ..." while the arm moves; else the pipeline's reason. Points into
  // the loop's storage, valid until the next Step.
  const char* reason{""};
  StageMs stage_ms{};
  bool deadline_miss{false};
};

struct LoopCounters {
  std::uint64_t frames{0};  // frames reported (paused ones included)
  std::uint64_t perceived{0};
  std::uint64_t deadline_misses{0};
  std::uint64_t deferred_objects{0};
  std::uint64_t handed_over{0};
  double last_total_ms{0.0};
  double max_total_ms{0.0};
};

class Loop final : private FrameMonitor {
 public:
  // Builds the pipeline (std::invalid_argument for invalid options, as Pipeline) and sizes
  // the cloud from the capacities and the trace ring from options.trace_records. The source
  // must be started; `arm` may be null (no arm). Neither is owned.
  Loop(const LoopOptions& options, const PipelineOptions& pipeline, capture::FrameSource* source,
       Actuator* arm);

  // One frame: waits for it (at most capture_timeout_ms), processes it, decides. kFrame
  // when report() holds a new frame; otherwise the source's status (the arm is stepped
  // anyway). No allocation.
  capture::FrameStatus Step();

  // Requests the arm's safe state and steps it until settled or `timeout_s` of steady
  // clock passed, sleeping one millisecond between steps; true when settled (or no arm).
  bool StopArm(const char* why, double timeout_s);

  // The heartbeat to call between stages (may be null; not owned).
  void set_heartbeat(Heartbeat* heartbeat) { heartbeat_ = heartbeat; }

  // The arm's clock: by default the steady clock (the arm moves at wall-clock speed). With
  // period_us > 0 a simulated clock instead, advanced by period_us at every Step (and at
  // every step of StopArm, which then does not sleep and counts its timeout on this
  // clock): motion then takes period_us of arm time per frame, however long a frame takes.
  void SimulateArmClock(std::int64_t period_us) { arm_period_us_ = period_us; }
  std::int64_t arm_now_us() const;

  // A span of the service edge (a snapshot) into the trace ring, for the last frame.
  void RecordSpan(TraceStage stage, std::int64_t start_ns, std::int64_t end_ns) {
    Push(stage, -1, start_ns, end_ns);
  }
  // The last frame's cloud (valid until the next Step).
  const OrganizedCloud& cloud() const { return cloud_; }

  const FrameReport& report() const { return report_; }
  const FrameResult& result() const { return result_; }
  const LoopCounters& counters() const { return counters_; }
  const TraceRing& trace() const { return trace_; }
  const LoopOptions& options() const { return options_; }
  Actuator* arm() const { return arm_; }

 private:
  void OnStage(PipelineStage stage, int object, std::int64_t start_ns,
               std::int64_t end_ns) override;
  void Push(TraceStage stage, int object, std::int64_t start_ns, std::int64_t end_ns);

  LoopOptions options_;
  std::unique_ptr<Pipeline> pipeline_;
  capture::FrameSource* source_;
  Actuator* arm_;
  Heartbeat* heartbeat_{nullptr};
  std::int64_t arm_period_us_{0};
  std::int64_t arm_sim_us_{0};
  OrganizedCloud cloud_;
  FrameResult result_;
  capture::FrameInfo info_;
  TraceRing trace_;
  FrameReport report_;
  LoopCounters counters_;
  // Where last frame's deferred objects were: (u, v) pixel pairs, capacity max_objects.
  std::unique_ptr<std::int32_t[]> carried_px_;
  int carried_count_{0};
  char reason_[Status::kReasonCapacity + 32]{};
};

// Writes the per-frame JSON line of `sqgrasp run --json` (docs/output.md, "The loop") with
// a trailing newline into out; returns its length (0 when it does not fit). No allocation.
std::size_t FormatFrameJson(const FrameReport& report, char* out, std::size_t capacity);

// steady_clock now, nanoseconds since its epoch (the trace's clock).
std::int64_t MonotonicNs();

}  // namespace sqgrasp::runtime
