// bench_real: the whole per-frame Pipeline (default configuration, no extrinsics) on the
// real Kinect clouds of ../shared/data: the milk and mug scenes and every mOSD scene. Per
// cloud: the support plane, the objects found and fitted, whether the frame has a grasp,
// and the medians over repeated runs of each stage's time and of the whole frame.
//
//   build/tools/bench_real [--reps N] [DATA_DIR]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/io/format_error.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

int Usage() {
  std::fprintf(stderr, "usage: bench_real [--reps N] [DATA_DIR]  (N >= 1, default 5)\n");
  return 2;
}

int Run(int argc, char** argv) {
  long reps = 5;
  std::string dir = SQGRASP_DATA_DIR;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) {
      reps = ParseWhole(argv[++i], 1);
      if (reps < 0) return Usage();
    } else if (argv[i][0] == '-') {
      return Usage();
    } else {
      dir = argv[i];
    }
  }
  std::vector<std::string> files = {dir + "/milk_cartoon_all_small_clorox.pcd",
                                    dir + "/table_scene_mug_stereo_textured.pcd"};
  std::vector<std::string> mosd;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/mosd", ec)) {
    if (e.path().extension() == ".pcd") mosd.push_back(e.path().string());
  }
  std::sort(mosd.begin(), mosd.end());
  files.insert(files.end(), mosd.begin(), mosd.end());

  Pipeline pipeline{PipelineOptions{}};
  FrameResult result = pipeline.MakeResult();
  std::printf(
      "bench_real: the whole Pipeline (default configuration) on %zu real clouds, %ld runs "
      "each\n\n",
      files.size(), reps);
  std::printf("%-36s %6s %7s %6s %5s %8s %8s %7s %7s %7s %7s\n", "cloud", "plane", "objects",
              "fitted", "grasp", "median", "max", "normal", "segm", "fit", "grasp");
  std::vector<double> all_median, all_max, perception, fit_per_object;
  for (const std::string& path : files) {
    io::PcdData pcd;
    try {
      pcd = io::ReadPcdFile(path);
    } catch (const io::FormatError& e) {
      std::fprintf(stderr, "bench_real: %s\n", e.what());
      return 2;
    }
    std::vector<double> total, normals, segment, fit, grasp;
    int objects = 0, fitted = 0;
    bool plane = false, has_grasp = false;
    for (long r = 0; r < reps; ++r) {
      pipeline.ProcessFrame(pcd.cloud, &result).IgnoreError();
      const StageTiming& t = result.timing;
      total.push_back(t.total_ms);
      normals.push_back(t.normals_ms);
      segment.push_back(t.segment_ms);
      fit.push_back(t.fit_ms);
      grasp.push_back(t.grasp_ms);
      perception.push_back(t.plane_ms + t.normals_ms + t.segment_ms + t.outliers_ms + t.pose_ms +
                           t.mirror_ms);
      objects = result.object_count;
      fitted = 0;
      for (int k = 0; k < objects; ++k) fitted += result.objects[k].fit.status.ok();
      if (fitted > 0) fit_per_object.push_back(t.fit_ms / fitted);
      plane = result.plane.found;
      has_grasp = result.best_object >= 0;
    }
    double max = 0.0;
    for (double v : total) max = std::max(max, v);
    all_median.push_back(Median(total));
    all_max.push_back(max);
    std::printf("%-36s %6s %7d %6d %5s %6.1fms %6.1fms %7.2f %7.2f %7.2f %7.2f\n",
                std::filesystem::path(path).filename().string().c_str(), plane ? "yes" : "no",
                objects, fitted, has_grasp ? "yes" : "no", Median(total), max, Median(normals),
                Median(segment), Median(fit), Median(grasp));
  }
  double worst = 0.0;
  for (double v : all_max) worst = std::max(worst, v);
  std::printf(
      "\n(stage columns: medians in ms)\nover all %zu clouds: frame median of medians %.1f ms, "
      "worst frame %.1f ms; perception median %.2f ms; fit per fitted object median %.2f ms\n",
      files.size(), Median(all_median), worst, Median(perception), Median(fit_per_object));
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
