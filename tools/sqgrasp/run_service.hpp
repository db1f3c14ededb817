// The whole of `sqgrasp run` but the command line: the per-frame loop (runtime/loop.hpp) with
// the arm of loop.arm (run_arm.hpp), the service manager's notifications, the log, the
// per-frame JSON lines or status lines, the trace file and the snapshots, so that the
// command, the soak benchmark and the tests run the same process.
//
// Start-up (the constructor) allocates; Step allocates nothing after the warm-up frames
// (the loop, the arm's picks, the HAL's cycle, the lines, the trace, the snapshots, sd_notify
// are all sized at start). Finish stops the arm (the safe state), flushes the trace and
// prints the summary.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "run_arm.hpp"
#include "service.hpp"
#include "snapshot.hpp"
#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/runtime/loop.hpp"

namespace sqgrasp::cli {

struct RunOutputs {
  std::FILE* report{nullptr};  // the per-frame JSON lines (json) and the summary; may be null
  bool json{false};
  std::FILE* trace{nullptr};  // the trace CSV (header written by the caller); may be null
  std::size_t window{65536};  // frames kept for the summary's statistics
  // > 0: the arm on a simulated clock advanced this much per frame (Loop::SimulateArmClock)
  std::int64_t simulated_arm_period_us{0};
};

enum class RunEvent : std::uint8_t {
  kWarmUp,       // a warm-up frame (not reported)
  kFrame,        // a frame reported
  kNoFrame,      // no frame yet (the source is still within its timeout)
  kEndOfStream,  // a finite source ended
  kSourceLost,   // the source lost, or silent for loop.no_frame_timeout_ms
};

class RunService {
 public:
  // The source must be started and outlive the service. UsageError for an unusable
  // configuration; std::runtime_error when the arm cannot be brought up.
  RunService(const Config& config, capture::FrameSource* source, Logger* log,
             const RunOutputs& outputs);

  // One frame and everything the service does with it. No allocation after warm-up.
  RunEvent Step();
  // A snapshot of the next perceived frame (SIGUSR1); ignored without loop.snapshot_dir.
  void RequestSnapshot() { snapshots_.Request(); }

  // Brings the arm to the safe state (at most `arm_timeout_s`), drains the trace and prints
  // the summary (JSON with outputs.json). Call once.
  void Finish(const char* stopped_by, int exit_code, double arm_timeout_s = 3.0);

  runtime::Loop& loop() { return *loop_; }
  const PickActuator* arm() const { return arm_.get(); }
  const Snapshotter& snapshots() const { return snapshots_; }
  bool ready() const { return ready_; }
  std::uint64_t reported() const { return reported_; }
  std::uint64_t misses() const { return misses_; }
  bool settled_at_finish() const { return settled_; }

 private:
  void DrainTrace();

  const Config& config_;
  capture::FrameSource* source_;
  Logger* log_;
  RunOutputs out_;
  std::unique_ptr<PickActuator> arm_;
  std::unique_ptr<runtime::Loop> loop_;
  ServiceNotifier notifier_;
  Snapshotter snapshots_;
  std::vector<double> totals_;
  std::vector<double> sorted_;
  std::vector<runtime::TraceRecord> records_;
  std::uint64_t trace_cursor_{0};
  std::uint64_t trace_lost_{0};
  std::uint64_t reported_{0};
  std::uint64_t misses_{0};
  std::uint64_t deferred_{0};
  std::uint64_t handed_over_{0};
  int warm_{0};
  bool ready_{false};
  bool settled_{true};
  double waiting_since_{0.0};
  double last_status_{0.0};
  char line_[4096]{};
};

}  // namespace sqgrasp::cli
