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

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

constexpr int kW = 640, kH = 480;
constexpr double kF = 525.0, kCx = 319.5, kCy = 239.5, kTable = 1.0;

// Height above the table of pixel (u, v), NaN for no reading.
using HeightFn = double (*)(int u, int v);

double Flat(int, int) { return 0.0; }
double Rings(int u, int v) {
  const int r = std::max(std::abs(u - 320), std::abs(v - 240));
  if (r < 14 || r >= 238) return 0.0;
  return ((r - 14) / 2) % 2 ? 0.036 : 0.02;
}
double Steps(int u, int v) {
  const int r = std::max(std::abs(u - 320), std::abs(v - 240));
  if (r < 14 || r >= 238) return 0.0;
  return 0.02 + 0.0145 * (((r - 14) / 2) % 3);
}
double Checkerboard(int u, int v) {
  if (u <= 60 || u >= 580 || v <= 40 || v >= 440) return 0.0;
  return (u / 16 + v / 16) % 2 ? 0.02 : 0.036;
}
double Speckle(int u, int v) {
  if (u <= 60 || u >= 580 || v <= 40 || v >= 440) return 0.0;
  std::uint64_t z = static_cast<std::uint64_t>(v) * kW + static_cast<std::uint64_t>(u);
  z = (z + 0x9e3779b97f4a7c15ull) * 0xbf58476d1ce4e5b9ull;
  z ^= z >> 31;
  return 0.05 * static_cast<double>(z >> 11) * 0x1.0p-53;
}
double AllNan(int, int) { return std::numeric_limits<double>::quiet_NaN(); }

struct Frame {
  const char* name;
  HeightFn height;
};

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
  const Frame frames[] = {{"table", Flat},      {"rings", Rings},
                          {"steps", Steps},     {"checkerboard", Checkerboard},
                          {"speckle", Speckle}, {"all NaN", AllNan}};
  const Config config;
  Pipeline pipeline(config.pipeline);
  FrameResult result = pipeline.MakeResult();
  OrganizedCloud cloud(kW, kH, false);
  std::printf(
      "bench_worst: the whole Pipeline (default configuration) on adversarial %dx%d "
      "frames, %d runs each\n\n",
      kW, kH, reps);
  std::printf("%-13s %8s %8s %8s   %6s %6s %6s %6s %6s %6s  %7s %6s %s\n", "frame", "median", "max",
              "wall", "plane", "normal", "segm", "outl", "fit", "grasp", "objects", "merge",
              "status");
  bench::StageCpuMonitor monitor;
  FrameBudget budget;  // no deadline: the same frame as without a budget
  budget.monitor = &monitor;
  for (const Frame& f : frames) {
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const double z = kTable - f.height(u, v);
        cloud.at(u, v) =
            Eigen::Vector3f(static_cast<float>((u - kCx) / kF * z),
                            static_cast<float>((v - kCy) / kF * z), static_cast<float>(z));
      }
    }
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
  }
  std::printf(
      "\n(CPU ms: median and max are the frame's thread CPU time, the stage columns their "
      "medians; wall: the median wall-clock time; merge \"cut\": the segmentation's merge "
      "steps hit their work bound)\n");
  return 0;
}
