// bench_worst: the whole per-frame Pipeline (plane, segmentation, pose, mirroring, fits,
// grasps) on adversarial 640x480 frames, to show that a frame's cost stays bounded whatever
// the camera sees. Real-time code is judged by its worst frame, not its median: these are
// the inputs that defeat the usual assumptions (few regions, few neighbours, a plane).
//
// Frames (a flat table 1 m away, seen straight down, fx = fy = 525):
//   table         the plain table: the baseline
//   rings         112 concentric square rings, 2 px wide, alternating 20 / 36 mm high:
//                 hundreds of nested regions that all lie in each other's footprint
//   steps         the same rings at three heights (20, 34.5, 49 mm): nested, not alternating
//   checkerboard  16 px tiles alternating 20 / 36 mm: about 800 regions side by side
//   speckle       every pixel above the table at a random height up to 5 cm: no region grows
//   all NaN       no reading at all
// Each frame runs `--reps` times (default 5); the median and maximum of the frame's thread
// CPU time (CLOCK_THREAD_CPUTIME_ID, so that other processes on a shared machine do not
// count) and the median of each stage's CPU time (stage_cpu.hpp) are printed, and the wall
// time's median. Deterministic inputs; times from one run.
// Then each frame again under the loop's frame deadline (loop.deadline_ms of the default
// configuration, counted here from the call: the loop counts it from the end of capture),
// as `sqgrasp run` processes it: objects the deadline leaves out are deferred to the next
// frame; the wall time, the CPU time and how many objects were deferred are printed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "stage_cpu.hpp"
#include "worst_frames.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) {
  using namespace sqgrasp;
  int reps = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc && ParseWhole(argv[i + 1], 1) > 0) {
      reps = static_cast<int>(ParseWhole(argv[++i], 1));
    } else {
      std::fprintf(stderr, "usage: bench_worst [--reps N]\n");
      return 2;
    }
  }
  const Config config;
  Pipeline pipeline(config.pipeline);
  FrameResult result = pipeline.MakeResult();
  OrganizedCloud cloud(bench::kWorstWidth, bench::kWorstHeight, false);
  std::printf(
      "bench_worst: the whole Pipeline (default configuration) on adversarial %dx%d "
      "frames, %d runs each\n\n",
      bench::kWorstWidth, bench::kWorstHeight, reps);
  std::printf("%-13s %8s %8s %8s   %6s %6s %6s %6s %6s %6s  %7s %6s %s\n", "frame", "median", "max",
              "wall", "plane", "normal", "segm", "outl", "fit", "grasp", "objects", "merge",
              "status");
  constexpr double kTargetMs = 33.0;  // issue 15: every adversarial frame within a Kinect period
  int over = 0;
  std::string over_names;
  bench::StageCpuMonitor monitor;
  FrameBudget budget;  // no deadline: the same frame as without a budget
  budget.monitor = &monitor;
  for (const bench::WorstFrame& f : bench::kWorstFrames) {
    bench::FillWorstFrame(f.height, &cloud);
    std::vector<double> total, wall, plane, normals, segment, outliers, fit, grasp;
    Status status;
    for (int r = 0; r < reps; ++r) {
      monitor.Start();
      const double c0 = bench::ThreadCpuMs();
      const auto t0 = std::chrono::steady_clock::now();
      status = pipeline.ProcessFrame(cloud, &result, budget);
      wall.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      total.push_back(bench::ThreadCpuMs() - c0);
      plane.push_back(monitor.ms(PipelineStage::kPlane));
      normals.push_back(monitor.ms(PipelineStage::kNormals));
      segment.push_back(monitor.ms(PipelineStage::kSegment));
      outliers.push_back(monitor.ms(PipelineStage::kOutliers));
      fit.push_back(monitor.ms(PipelineStage::kFit));
      grasp.push_back(monitor.ms(PipelineStage::kGrasp));
    }
    std::printf("%-13s %6.1fms %6.1fms %6.0fms   %6.1f %6.1f %6.1f %6.1f %6.1f %6.1f  %7d %6s %s\n",
                f.name, Median(total), *std::max_element(total.begin(), total.end()), Median(wall),
                Median(plane), Median(normals), Median(segment), Median(outliers), Median(fit),
                Median(grasp), result.object_count, result.segment.merge_overflow ? "cut" : "-",
                status.ok() ? "ok" : status.reason());
    const double worst = *std::max_element(total.begin(), total.end());
    if (worst > kTargetMs) {
      ++over;
      over_names += std::string(over_names.empty() ? "" : ", ") + f.name;
    }
  }
  std::printf("\nUnder the loop's deadline (loop.deadline_ms %.1f from the call):\n\n",
              config.loop.deadline_ms);
  std::printf("%-13s %8s %8s %8s %8s  %8s %8s %8s\n", "frame", "median", "max", "wall", "max wall",
              "objects", "fitted", "deferred");
  double worst_wall = 0.0;
  for (const bench::WorstFrame& f : bench::kWorstFrames) {
    bench::FillWorstFrame(f.height, &cloud);
    std::vector<double> total, wall;
    int deferred = 0, fitted = 0;
    for (int r = 0; r < reps; ++r) {
      monitor.Start();
      const double c0 = bench::ThreadCpuMs();
      const auto t0 = std::chrono::steady_clock::now();
      FrameBudget timed = budget;
      timed.deadline_ns =
          std::chrono::duration_cast<std::chrono::nanoseconds>(t0.time_since_epoch()).count() +
          std::llround(config.loop.deadline_ms * 1e6);
      pipeline.ProcessFrame(cloud, &result, timed).IgnoreError();
      wall.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      total.push_back(bench::ThreadCpuMs() - c0);
      if (result.deferred_count >= deferred) {
        deferred = result.deferred_count;
        fitted = 0;
        for (int k = 0; k < result.object_count; ++k) fitted += result.objects[k].fit.status.ok();
      }
    }
    const double max_wall = *std::max_element(wall.begin(), wall.end());
    worst_wall = std::max(worst_wall, max_wall);
    std::printf("%-13s %6.1fms %6.1fms %6.1fms %6.1fms  %8d %8d %8d\n", f.name, Median(total),
                *std::max_element(total.begin(), total.end()), Median(wall), max_wall,
                result.object_count, fitted, deferred);
  }
  std::printf(
      "\n(CPU ms: median and max are the frame's thread CPU time, the stage columns their "
      "medians; wall: the median wall-clock time; merge \"cut\": the segmentation's merge "
      "steps hit their work bound)\n");
  std::printf("\ntarget (issue 15): every frame's max CPU time <= %.0f ms: %s%s%s\n", kTargetMs,
              over == 0 ? "met" : "NOT met (", over_names.c_str(), over == 0 ? "" : ")");
  std::printf(
      "under the loop's deadline: every frame within %.1f ms of wall time (fitted, deferred: "
      "the run that deferred most; deferred = left out, or fitted without time left for its "
      "grasps: first in the next frame; wall time, so a loaded machine moves them)\n",
      worst_wall);
  return 0;
}
