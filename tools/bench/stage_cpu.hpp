// Thread CPU time per Pipeline stage, for benchmarks on a shared machine: a FrameMonitor
// that reads the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID) at the end of every stage
// span and gives the CPU time since the previous span's end (or since Start()) to the stage
// just ended. Everything the Pipeline does between two stages is so counted in the later
// one, and nothing is counted twice: the stages' sum is the frame's CPU time up to the end
// of its last stage. Header-only (target sqgrasp_bench_common).
#pragma once

#include <time.h>

#include <array>
#include <cstdint>

#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::bench {

// This thread's CPU time, ms.
inline double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

class StageCpuMonitor final : public FrameMonitor {
 public:
  // Zeroes the stage times; the next stage's time counts from now.
  void Start() {
    ms_.fill(0.0);
    last_ms_ = ThreadCpuMs();
  }
  void OnStage(PipelineStage stage, int /*object*/, std::int64_t /*start_ns*/,
               std::int64_t /*end_ns*/) override {
    const double now = ThreadCpuMs();
    ms_[static_cast<int>(stage)] += now - last_ms_;
    last_ms_ = now;
  }
  // CPU ms of `stage` since Start().
  double ms(PipelineStage stage) const { return ms_[static_cast<int>(stage)]; }

 private:
  std::array<double, kPipelineStageCount> ms_{};
  double last_ms_{0.0};
};

}  // namespace sqgrasp::bench
