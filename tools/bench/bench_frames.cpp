// bench_frames: every stage's time over the real Kinect clouds of ../shared/data (the milk
// and mug scenes, every mOSD scene) and over synthetic clutter scenes (bench_grasp's
// generator and camera: 3 to 10 objects of every kind), in one run, with the speed
// targets of issue 15 checked at the end.
//
// Each frame runs --reps times through one Pipeline (default configuration; the synthetic
// scenes with bench_grasp's calibrated camera). The machine is shared, so times are the
// thread's CPU time (CLOCK_THREAD_CPUTIME_ID): "frame" around ProcessFrame, each stage
// through a FrameMonitor that reads the CPU clock at the end of every stage span and gives
// the time since the previous span's end to the stage just ended (stage_cpu.hpp: what the
// Pipeline does between stages counts in the next stage, so the stages add up to the frame
// but for its last few microseconds); of each the minimum over the frame's runs.
// "perception" is plane to mirror; "frame (wall)" is the Pipeline's wall-clock total_ms as
// `sqgrasp detect` reports it (minimum over the runs), which on a loaded machine includes
// the other processes' time. The table gives, per stage, the median and the max over the
// frames of each set and of all frames. "fit/object" is a frame's fit time over its fitted
// objects. --verbose prints each frame's figures.
//
// --no-regions turns the region pass (perception/regions.hpp) off, --no-join only its join
// under (step 4); it runs inside the "segment" stage, so the runs' segment columns give its
// cost. --no-coverage turns the fit's free-space check off (fit.refine_coverage: false):
// the fit column without it; --hypotheses turns fit.orientation_hypotheses on (off by
// default), --no-hypotheses off.
//
// --grasp-dump FILE writes every frame's grasps as hex floats (grasp_dump.hpp), to compare
// two builds' output to the bit.
//
//   build/tools/bench_frames [--reps N] [--scenes N] [--seed S] [--verbose] [--no-regions]
//   [--no-join] [--no-coverage] [--hypotheses | --no-hypotheses] [--grasp-dump FILE]
//   [DATA_DIR]
#include <time.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "grasp_dump.hpp"
#include "sqgrasp/io/format_error.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"
#include "stage_cpu.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

enum Stage : int {
  kPlane,
  kNormals,
  kSegment,
  kOutliers,
  kPose,
  kMirror,
  kPerception,  // the six above
  kFit,
  kFitPerObject,
  kGrasp,
  kFrame,
  kFrameWall,
  kStageCount,
};
constexpr const char* kStageNames[kStageCount] = {
    "plane",      "normals+mask", "segment",    "outliers", "pose",  "mirror",
    "perception", "fit",          "fit/object", "grasp",    "frame", "frame (wall)"};

// One frame's figures: per stage the minimum over its runs.
struct FrameFigures {
  std::array<double, kStageCount> ms{};
  int objects{0};
  int fitted{0};
};

FrameFigures Measure(Pipeline& pipeline, FrameResult& result, const OrganizedCloud& cloud,
                     long reps) {
  FrameFigures f;
  f.ms.fill(std::numeric_limits<double>::infinity());
  bench::StageCpuMonitor monitor;
  FrameBudget budget;  // no deadline: the same frame as without a budget
  budget.monitor = &monitor;
  for (long r = 0; r < reps; ++r) {
    monitor.Start();
    const double c0 = bench::ThreadCpuMs();
    pipeline.ProcessFrame(cloud, &result, budget).IgnoreError();
    const double cpu = bench::ThreadCpuMs() - c0;
    auto ms = [&](PipelineStage s) { return monitor.ms(s); };
    int fitted = 0;
    for (int k = 0; k < result.object_count; ++k) fitted += result.objects[k].fit.status.ok();
    const double perception = ms(PipelineStage::kPlane) + ms(PipelineStage::kNormals) +
                              ms(PipelineStage::kSegment) + ms(PipelineStage::kOutliers) +
                              ms(PipelineStage::kPose) + ms(PipelineStage::kMirror);
    const double stage[kStageCount] = {
        ms(PipelineStage::kPlane),
        ms(PipelineStage::kNormals),
        ms(PipelineStage::kSegment),
        ms(PipelineStage::kOutliers),
        ms(PipelineStage::kPose),
        ms(PipelineStage::kMirror),
        perception,
        ms(PipelineStage::kFit),
        fitted > 0 ? ms(PipelineStage::kFit) / fitted : std::numeric_limits<double>::quiet_NaN(),
        ms(PipelineStage::kGrasp),
        cpu,
        result.timing.total_ms};
    for (int s = 0; s < kStageCount; ++s) {
      if (stage[s] == stage[s]) f.ms[s] = std::min(f.ms[s], stage[s]);
    }
    f.objects = result.object_count;
    f.fitted = fitted;
  }
  for (double& ms : f.ms) {
    if (ms == std::numeric_limits<double>::infinity())
      ms = std::numeric_limits<double>::quiet_NaN();
  }
  return f;
}

struct Column {
  const char* name;
  std::vector<FrameFigures> frames;
  // Median and max of stage s over the frames (frames without a value skipped).
  double Median(int s) const {
    std::vector<double> v;
    for (const FrameFigures& f : frames)
      if (f.ms[s] == f.ms[s]) v.push_back(f.ms[s]);
    return bench::Median(v);
  }
  double Max(int s) const {
    double m = 0.0;
    for (const FrameFigures& f : frames)
      if (f.ms[s] == f.ms[s]) m = std::max(m, f.ms[s]);
    return m;
  }
};

int Usage() {
  std::fprintf(stderr,
               "usage: bench_frames [--reps N] [--scenes N] [--seed S] [--verbose] [--no-regions] "
               "[--no-join] [--no-coverage] [--hypotheses | --no-hypotheses] [--grasp-dump FILE] "
               "[DATA_DIR]\n");
  return 2;
}

int Run(int argc, char** argv) {
  long reps = 5, scenes = 30, seed = 1;
  bool verbose = false;
  bool regions = true;   // --no-regions: the region pass off (its cost is in "segment")
  bool join = true;      // --no-join: the region pass's join under (step 4) off
  bool coverage = true;  // --no-coverage: fit.refine_coverage off
  // --hypotheses / --no-hypotheses: fit.orientation_hypotheses on / off (else the default).
  bool hypotheses = FitOptions{}.orientation_hypotheses;
  std::string dir = SQGRASP_DATA_DIR;
  std::FILE* dump = nullptr;  // --grasp-dump FILE
  for (int i = 1; i < argc; ++i) {
    long* flag = !std::strcmp(argv[i], "--reps")     ? &reps
                 : !std::strcmp(argv[i], "--scenes") ? &scenes
                 : !std::strcmp(argv[i], "--seed")   ? &seed
                                                     : nullptr;
    if (flag != nullptr && i + 1 < argc) {
      *flag = ParseWhole(argv[++i], flag == &reps ? 1 : 0);
      if (*flag < 0) return Usage();
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--no-regions")) {
      regions = false;
    } else if (!std::strcmp(argv[i], "--no-coverage")) {
      coverage = false;
    } else if (!std::strcmp(argv[i], "--hypotheses")) {
      hypotheses = true;
    } else if (!std::strcmp(argv[i], "--no-hypotheses")) {
      hypotheses = false;
    } else if (!std::strcmp(argv[i], "--grasp-dump") && i + 1 < argc) {
      dump = bench::OpenGraspDump("bench_frames", argv[++i]);
      if (dump == nullptr) return 2;
    } else if (!std::strcmp(argv[i], "--no-join")) {
      join = false;
    } else if (argv[i][0] == '-') {
      return Usage();
    } else {
      dir = argv[i];
    }
  }

  // The real clouds.
  std::vector<std::string> files = bench::SharedRealClouds(dir);
  Column real{"real", {}};
  {
    PipelineOptions options;
    options.regions.enabled = regions;
    options.fit.refine_coverage = coverage;
    options.fit.orientation_hypotheses = hypotheses;
    options.regions.join = join;
    Pipeline pipeline{options};
    FrameResult result = pipeline.MakeResult();
    for (const std::string& path : files) {
      io::PcdData pcd;
      try {
        pcd = io::ReadPcdFile(path);
      } catch (const io::FormatError& e) {
        std::fprintf(stderr, "bench_frames: %s\n", e.what());
        return 2;
      }
      real.frames.push_back(Measure(pipeline, result, pcd.cloud, reps));
      if (dump != nullptr) {
        bench::DumpGrasps(dump, std::filesystem::path(path).filename().string().c_str(), result);
      }
      if (verbose) {
        const FrameFigures& f = real.frames.back();
        std::printf(
            "%-36s %2d objects %6.2f ms (perception %.2f: plane %.2f, normals %.2f, segment "
            "%.2f, outliers %.2f, pose %.2f; fit %.2f, grasp %.2f)\n",
            std::filesystem::path(path).filename().string().c_str(), f.objects, f.ms[kFrame],
            f.ms[kPerception], f.ms[kPlane], f.ms[kNormals], f.ms[kSegment], f.ms[kOutliers],
            f.ms[kPose], f.ms[kFit], f.ms[kGrasp]);
      }
    }
  }

  // Synthetic clutter, as bench_grasp makes it (the same table, camera and generator).
  Column synthetic{"synthetic", {}};
  {
    const Table table;
    const CameraPose camera{0.9, 50.0, 0.0};
    PipelineOptions options;  // the defaults, with bench_grasp's calibrated camera
    options.regions.enabled = regions;
    options.fit.refine_coverage = coverage;
    options.fit.orientation_hypotheses = hypotheses;
    options.regions.join = join;
    options.camera.has_extrinsics = true;
    options.camera.X_WC = CameraLookingAt(table.TopCenter(), camera);
    Pipeline pipeline{options};
    FrameResult result = pipeline.MakeResult();
    SceneRenderer renderer(options.capacities.max_objects);
    SensorFrame frame(Intrinsics::KinectV1Depth(), options.capacities.max_objects);
    SplitMix64 rng(static_cast<std::uint64_t>(seed));
    std::uint64_t scene_seed = static_cast<std::uint64_t>(seed) * 1000003ull;
    while (static_cast<long>(synthetic.frames.size()) < scenes) {
      SceneOptions scene_options;
      scene_options.table = table;
      scene_options.objects = 3 + static_cast<int>(rng.UniformInt(8));
      Scene scene;
      if (!PlaceObjects(scene_options, scene_seed++, &scene).ok()) continue;
      scene.X_WC = options.camera.X_WC;
      if (!renderer.Render(scene, SensorOptions{}, rng.Next(), &frame).ok()) continue;
      synthetic.frames.push_back(Measure(pipeline, result, frame.cloud, reps));
      if (dump != nullptr) {
        const std::string name = "synthetic " + std::to_string(synthetic.frames.size());
        bench::DumpGrasps(dump, name.c_str(), result);
      }
    }
  }

  if (dump != nullptr) std::fclose(dump);
  Column all{"all", real.frames};
  all.frames.insert(all.frames.end(), synthetic.frames.begin(), synthetic.frames.end());
  std::printf(
      "bench_frames: %zu real clouds and %zu synthetic clutter scenes (3-10 objects, seed "
      "%ld), %ld runs each; CPU ms, a frame's minimum over its runs (see the header)\n\n",
      real.frames.size(), synthetic.frames.size(), seed, reps);
  std::printf("%-13s", "stage");
  for (const Column* c : {&real, &synthetic, &all}) {
    std::printf(" %9s %-7s %9s %-7s", c->name, "median", c->name, "max");
  }
  std::printf("\n");
  for (int s = 0; s < kStageCount; ++s) {
    std::printf("%-13s", kStageNames[s]);
    for (const Column* c : {&real, &synthetic, &all}) {
      std::printf(" %17.3f %17.3f", c->Median(s), c->Max(s));
    }
    std::printf("\n");
  }
  int objects_real = 0, objects_synthetic = 0;
  for (const FrameFigures& f : real.frames) objects_real += f.fitted;
  for (const FrameFigures& f : synthetic.frames) objects_synthetic += f.fitted;
  std::printf("\nfitted objects: %d real, %d synthetic\n", objects_real, objects_synthetic);

  // Issue 15's targets hold over the real clouds and over the synthetic clutter: each set
  // is checked on its own (the median of all frames could pass with one set failing).
  const auto verdict = [](bool ok) { return ok ? "met" : "NOT met"; };
  std::printf("\ntargets (issue 15; thread CPU ms, each set on its own):\n");
  bool all_met = true;
  for (const Column* c : {&real, &synthetic}) {
    const double med = c->Median(kFrame), max = c->Max(kFrame), per = c->Median(kPerception);
    all_met = all_met && med <= 10.0 && max <= 20.0 && per <= 5.0;
    std::printf(
        "  %-9s frame median %6.2f <= 10 ms: %s; frame max %6.2f <= 20 ms: %s; "
        "perception median %5.2f <= 5 ms: %s\n",
        c->name, med, verdict(med <= 10.0), max, verdict(max <= 20.0), per, verdict(per <= 5.0));
  }
  const double fit_med = all.Median(kFitPerObject);
  all_met = all_met && fit_med <= 0.5;
  std::printf("  all       fit per object median %.3f <= 0.5 ms: %s\n", fit_med,
              verdict(fit_med <= 0.5));
  // Where a frame's time goes, by owner: segmentation and the fit, and the rest (plane,
  // normals with the candidate mask, outliers, pose, mirror, grasps); medians per frame.
  for (const Column* c : {&real, &synthetic}) {
    std::vector<double> seg_fit, rest;
    for (const FrameFigures& f : c->frames) {
      seg_fit.push_back(f.ms[kSegment] + f.ms[kFit]);
      rest.push_back(f.ms[kFrame] - f.ms[kSegment] - f.ms[kFit]);
    }
    std::printf("  %-9s per frame, median: segmentation + fit %.2f ms, the other stages %.2f ms\n",
                c->name, Median(seg_fit), Median(rest));
  }
  std::printf("  %s\n", all_met ? "all targets met" : "not every target met");
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
