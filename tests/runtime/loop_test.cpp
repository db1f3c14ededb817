// The per-frame loop: zero heap allocations over the whole process after warm-up (varied
// synthetic scenes, 0 to 30 objects, empty and all-NaN frames; trace and lines on), the
// same per-frame lines for the same frames without a deadline, and the deadline's
// priority order and miss count.
#include "sqgrasp/runtime/loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sanitizer.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"
#include "varied_ring.hpp"
#include "worst_frames.hpp"

namespace sqgrasp::runtime {
namespace {

using RingSource = cli::VariedRingSource;

OrganizedCloud Render(int objects, std::uint64_t seed) {
  OrganizedCloud cloud;
  const Status s = cli::RenderVariedScene(objects, seed, &cloud);
  EXPECT_TRUE(s.ok()) << objects << " objects, seed " << seed << ": " << s.reason();
  return cloud;
}

PipelineOptions Options() {
  PipelineOptions p;
  p.capacities.max_objects = 40;
  return p;
}

TEST(LoopTest, NoHeapAllocationOverAThousandVariedFramesWithTraceAndLines) {
  // Under ASan (rendering a scene costs seconds of CPU there) a ring of 12: the 11 object
  // counts and the all-NaN frame, each kind once per round; Release renders 24.
  const int kRing = testing::UnderSanitizer() ? 12 : 24;
  RingSource source(kRing, 100);  // distinct scenes of 0 to 30 objects, an all-NaN frame
  ASSERT_TRUE(source.Start().ok());
  LoopOptions options;  // deadline 33.3 ms: the deferral path runs too
  options.trace_records = 4096;
  Loop loop(options, Options(), &source, nullptr);
  std::FILE* sink = std::fopen("/dev/null", "w");
  ASSERT_NE(sink, nullptr);
  static char sink_buffer[1 << 16];
  std::setvbuf(sink, sink_buffer, _IOFBF, sizeof(sink_buffer));
  std::uint64_t cursor = 0;
  TraceRecord records[256];
  char line[2048];
  auto frame = [&] {
    ASSERT_EQ(loop.Step(), capture::FrameStatus::kFrame);
    const std::size_t n = FormatFrameJson(loop.report(), line, sizeof(line));
    ASSERT_GT(n, 0u);
    std::fwrite(line, 1, n, sink);
    std::size_t got = 0;
    while ((got = loop.trace().Read(&cursor, records, 256)) > 0) {
      for (std::size_t i = 0; i < got; ++i) {
        std::fwrite(line, 1, FormatTraceLine(records[i], line, sizeof(line)), sink);
      }
    }
    const LoopCounters& c = loop.counters();
    const int len = std::snprintf(line, sizeof(line), "status: %llu frames, %llu misses\n",
                                  static_cast<unsigned long long>(c.frames),
                                  static_cast<unsigned long long>(c.deadline_misses));
    std::fwrite(line, 1, static_cast<std::size_t>(len), sink);
  };
  for (int i = 0; i < kRing; ++i) frame();  // warm-up: one round of the ring
  int max_objects = 0;
  int empty_frames = 0;
  // Under ASan (several times the CPU per frame) two rounds of the ring: every scene kind
  // twice after warm-up; the Release suite runs the thousand.
  const int frames = testing::UnderSanitizer() ? 2 * kRing : 1000;
  const testing::AllocationScope scope;
  for (int i = 0; i < frames; ++i) {
    frame();
    max_objects = std::max(max_objects, loop.report().object_count);
    empty_frames += loop.report().object_count == 0 ? 1 : 0;
  }
  const std::size_t allocations = scope.count();
  std::fclose(sink);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(loop.counters().frames, static_cast<std::uint64_t>(frames + kRing));
  EXPECT_GE(max_objects, 20);  // the crowded scenes were perceived as crowds
  EXPECT_GT(empty_frames, 0);  // the empty table and the all-NaN frame
}

// The per-frame lines with the times taken out.
std::string Untimed(const char* line) {
  static const std::regex times(
      R"("timestamp": [^,]*|"timing_ms": \{[^}]*\}|"deadline_miss": \w+)");
  return std::regex_replace(line, times, "");
}

// A synthetic source of `distinct` frames, round and round.
std::vector<std::string> RunLines(int distinct, int frames) {
  capture::SyntheticSourceOptions o;
  o.frames = distinct;
  o.rate_hz = 0.0;
  SyntheticSource source(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth());
  EXPECT_TRUE(source.Start().ok());
  LoopOptions options;
  options.deadline_ms = 0.0;
  Loop loop(options, Options(), &source, nullptr);
  std::vector<std::string> lines;
  char line[2048];
  for (int i = 0; i < frames; ++i) {
    EXPECT_EQ(loop.Step(), capture::FrameStatus::kFrame);
    FormatFrameJson(loop.report(), line, sizeof(line));
    lines.push_back(Untimed(line));
  }
  return lines;
}

TEST(LoopTest, WithoutADeadlineTheSameFramesGiveTheSameLines) {
  // Six distinct frames twice round (three, once and a frame, under ASan, where rendering a
  // frame costs seconds of CPU).
  const int distinct = testing::UnderSanitizer() ? 3 : 6;
  const int frames = testing::UnderSanitizer() ? distinct + 1 : 2 * distinct;
  const std::vector<std::string> a = RunLines(distinct, frames);
  const std::vector<std::string> b = RunLines(distinct, frames);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "frame " << i;
  EXPECT_NE(a[0].find("\"best\": {\"object\": "), std::string::npos) << a[0];
  EXPECT_EQ(a[0].find("timing_ms"), std::string::npos);
  // The ring came round: the same frame gives the same line but for its index.
  const std::regex index(R"("frame_index": \d+)");
  EXPECT_EQ(std::regex_replace(a[0], index, ""), std::regex_replace(a[distinct], index, ""));
}

TEST(LoopTest, DeadlineLeavesObjectsOutTakesThemFirstNextFrameAndCountsMisses) {
  // One scene of five objects, again and again; a deadline that every frame misses.
  std::vector<OrganizedCloud> ring;
  ring.push_back(Render(5, 7));
  RingSource source(std::move(ring));
  LoopOptions options;
  options.deadline_ms = 0.001;
  Loop loop(options, Options(), &source, nullptr);
  std::vector<int> first_fitted;
  for (int f = 0; f < 5; ++f) {
    ASSERT_EQ(loop.Step(), capture::FrameStatus::kFrame);
    const FrameResult& r = loop.result();
    ASSERT_GE(r.object_count, 4);
    // One object per frame gets the per-object stages (the first in priority order); every
    // other one is left out with the reason "deadline".
    int fitted = 0;
    for (int k = 0; k < r.object_count; ++k) {
      const DetectedObject& o = r.objects[k];
      if (o.deferred) {
        EXPECT_STREQ(o.fit.status.reason(), "deadline: left out, first next frame");
      } else {
        ++fitted;
      }
    }
    EXPECT_EQ(fitted, 1);
    EXPECT_EQ(r.deferred_count, r.object_count - 1);
    EXPECT_TRUE(loop.report().deadline_miss);
    EXPECT_FALSE(r.objects[r.object_order[0]].deferred);
    first_fitted.push_back(r.object_order[0]);
  }
  EXPECT_EQ(loop.counters().deadline_misses, 5u);
  // The objects left out come first next frame: each frame fits one its predecessor left out.
  for (int f = 1; f < 5; ++f) EXPECT_NE(first_fitted[f], first_fitted[f - 1]) << "frame " << f;
}

// bench_worst's adversarial frames (tools/bench/worst_frames.hpp).
OrganizedCloud Adversarial(bench::HeightFn height) {
  OrganizedCloud cloud(bench::kWorstWidth, bench::kWorstHeight, false);
  bench::FillWorstFrame(height, &cloud);
  return cloud;
}

// What one frame's trace says about the deadline: per-object spans (outliers, pose, mirror,
// fit; and grasp planning) of objects whose work started at or after the deadline.
struct AfterDeadline {
  int objects_started = 0;  // objects whose first per-object span started after it
  int grasps_started = 0;   // objects whose grasp planning started after it
};

AfterDeadline ReadFrame(const TraceRing& ring, std::uint64_t* cursor, std::uint64_t frame,
                        double deadline_ms, bool* complete) {
  std::vector<TraceRecord> spans;
  TraceRecord r[256];
  std::size_t n = 0;
  while ((n = ring.Read(cursor, r, 256)) > 0) spans.insert(spans.end(), r, r + n);
  std::int64_t deadline_ns = 0;
  *complete = false;
  for (const TraceRecord& t : spans) {
    if (t.frame == frame && t.stage == TraceStage::kFrame) {
      deadline_ns = t.start_ns + std::llround(deadline_ms * 1e6);
      *complete = true;
    }
  }
  AfterDeadline a;
  for (const TraceRecord& t : spans) {
    if (t.frame != frame || t.object < 0) continue;
    if (t.stage == TraceStage::kOutliers && t.start_ns >= deadline_ns) ++a.objects_started;
    if (t.stage == TraceStage::kGrasp && t.start_ns >= deadline_ns) ++a.grasps_started;
  }
  return a;
}

TEST(LoopTest, AdversarialFramesWithTheDeadlineOnCountEveryMissAndOverrunByOneObjectAtMost) {
  std::vector<OrganizedCloud> ring;
  for (const bench::WorstFrame& f : bench::kWorstFrames) ring.push_back(Adversarial(f.height));
  constexpr int kFrames = 12;  // each frame twice
  for (const double deadline_ms : {33.3, 2.0}) {
    RingSource source(ring);
    LoopOptions options;
    options.deadline_ms = deadline_ms;  // 2 ms: even the plain table's early stages miss it
    options.trace_records = 1 << 16;
    Loop loop(options, Options(), &source, nullptr);
    std::uint64_t cursor = 0;
    std::uint64_t misses = 0;
    int frames_with_objects = 0;
    for (int f = 0; f < kFrames; ++f) {
      ASSERT_EQ(loop.Step(), capture::FrameStatus::kFrame);
      const FrameReport& rep = loop.report();
      const FrameResult& res = loop.result();
      // A miss is what the report says: the frame's total over the deadline, and counted.
      EXPECT_EQ(rep.deadline_miss, rep.stage_ms[static_cast<int>(TraceStage::kFrame)] > deadline_ms)
          << "frame " << f;
      misses += rep.deadline_miss ? 1 : 0;
      EXPECT_EQ(loop.counters().deadline_misses, misses) << "frame " << f;
      bool complete = false;
      const AfterDeadline a =
          ReadFrame(loop.trace(), &cursor, rep.frame_index, deadline_ms, &complete);
      ASSERT_TRUE(complete) << "frame " << f << ": no frame span in the trace";
      // Once the budget is spent, at most one more object's fit chain and one object's grasp
      // planning start (the first of the order always runs).
      EXPECT_LE(a.objects_started, 1) << "frame " << f << " (deadline " << deadline_ms << " ms)";
      EXPECT_LE(a.grasps_started, 1) << "frame " << f << " (deadline " << deadline_ms << " ms)";
      // Every object is either processed or left out with the reason "deadline".
      int processed = 0;
      for (int k = 0; k < res.object_count; ++k) {
        const DetectedObject& o = res.objects[k];
        if (o.deferred) {
          // Left out before its fit, or fitted and left out of grasp planning.
          const std::string why =
              o.fit.status.ok() ? o.grasps.status.reason() : o.fit.status.reason();
          EXPECT_EQ(why.rfind("deadline", 0), 0u)
              << "frame " << f << ", object " << k << ": " << why;
        } else {
          ++processed;
        }
      }
      EXPECT_EQ(res.deferred_count, res.object_count - processed);
      if (res.object_count > 0) ++frames_with_objects;
      if (deadline_ms == 2.0 && res.object_count > 0) {
        // The budget was spent before the per-object stages began: exactly one object.
        EXPECT_EQ(processed, 1) << "frame " << f;
        EXPECT_TRUE(rep.deadline_miss);
      }
    }
    EXPECT_GT(frames_with_objects, 0);
    // Every frame that missed is counted (the all-NaN frame, with no work, may not miss).
    if (deadline_ms == 2.0) {
      EXPECT_GE(loop.counters().deadline_misses, static_cast<std::uint64_t>(frames_with_objects));
    }
  }
}

TEST(LoopTest, OptionsAreValidated) {
  LoopOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.deadline_ms = -1.0;
  EXPECT_FALSE(o.Validate().ok());
  o = LoopOptions{};
  o.sched_fifo_priority = 100;
  EXPECT_FALSE(o.Validate().ok());
  o = LoopOptions{};
  o.trace_records = 1;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace sqgrasp::runtime
