// bench_baseline: sqgrasp against the usual PCL way of building the paper's pipeline
// (issue 15), on the same frames, in one run.
//
// Frames: the shared real clouds (milk, mug, every mOSD scene of DATA_DIR) and --synthetic
// seeded clutter scenes of 3 to 10 objects (the scenes, camera and noise of bench_grasp's
// clutter part), which have ground truth. Variants: sqgrasp's Pipeline (default options;
// with the synthetic camera's extrinsics on the synthetic frames, as bench_grasp) and the
// PCL pipeline of pcl_pipeline.hpp with (a) region growing, (b) supervoxels + LCCP, (c)
// Euclidean clustering, each at full resolution and on a 5 mm voxel grid. The baselines'
// fits go to sqgrasp's own grasp planner, so both columns plan grasps the same way.
//
// Every variant runs in its own process (this program with --variant NAME), so that its
// peak resident memory (getrusage ru_maxrss) is its own. Per stage and frame: wall-clock
// ms (steady_clock); sqgrasp runs each frame --reps times and reports the run with the
// median whole-frame time, the baselines run each frame once. Full-resolution baselines
// run every --full-every'th frame of each set (they take seconds per frame); their ratios
// and quality are compared with sqgrasp on the same frames.
//
// Quality, synthetic frames only (ground truth): share of the true objects (100 or more
// visible pixels) whose best-matching segment has IoU >= 0.8; mean radial error (the
// paper's Table II measure, fit/superquadric.hpp MeanRadialErrorRatio) of the fits of the
// true superellipsoids (spheres, boxes, cylinders, superellipsoids) matched with IoU >=
// 0.5; first-ranked grasp success through the evaluator (sim/grasp_eval.hpp) on the true
// shapes.
//
// Usage: bench_baseline [--synthetic N] [--full-every K] [--reps R] [--seed S] [--jobs J]
//                       [--png PATH] [--only NAME,NAME] [--store DIR] [DATA_DIR]
// --jobs: baseline processes run at once (after sqgrasp, which runs alone); the CPU-time
// ratios do not depend on it, the wall-clock ones do on a busy machine. --store: each
// baseline's run is kept in DIR (one file per variant and set of frames) and read from
// there by later runs instead of run again; sqgrasp always runs. With the environment
// variable BASELINE_DEBUG set, a baseline variant prints each frame's plane, segments and
// fits (and the true objects of a synthetic frame) to stderr.
//        bench_baseline --variant NAME [same options]   (one variant; the driver runs these)
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "pcl_pipeline.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/format_error.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/grasp_eval.hpp"
#include "sqgrasp/sim/scene.hpp"
#include "stage_figure.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
// This thread's CPU time, ms: what a frame costs whatever else the shared machine runs.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// Wall-clock stages, the whole frame (wall), the whole frame's thread CPU time.
constexpr int kStages = 9;
constexpr int kFrame = 7;
constexpr int kCpu = 8;
const char* const kStageNames[kStages] = {"input", "plane", "normals", "segment",  "objects",
                                          "fit",   "grasp", "frame",   "frame cpu"};

struct VariantSpec {
  const char* name;
  const char* label;  // for the figure
  bool pcl;
  baseline::Segmenter segmenter;
  double leaf;
  int min_points;
};
const VariantSpec kVariants[] = {
    {"sqgrasp", "SQGRASP", false, baseline::Segmenter::kRegionGrowing, 0.0, 0},
    {"rg_full", "RG FULL", true, baseline::Segmenter::kRegionGrowing, 0.0, 400},
    {"rg_5mm", "RG 5MM", true, baseline::Segmenter::kRegionGrowing, 0.005, 30},
    {"lccp_full", "LCCP FULL", true, baseline::Segmenter::kLccp, 0.0, 400},
    {"lccp_5mm", "LCCP 5MM", true, baseline::Segmenter::kLccp, 0.005, 30},
    {"ec_full", "EC FULL", true, baseline::Segmenter::kEuclidean, 0.0, 400},
    {"ec_5mm", "EC 5MM", true, baseline::Segmenter::kEuclidean, 0.005, 30},
};

struct Options {
  int synthetic{20};
  int full_every{1};
  int reps{5};
  int jobs{1};  // baseline processes at a time
  std::uint64_t seed{1};
  std::string png;
  std::string only;
  std::string variant;
  std::string store;  // directory of stored baseline runs (--store), empty for none
  std::string data_dir{SQGRASP_DATA_DIR};
};

struct FrameSpec {
  std::string name;
  bool synthetic{false};
  int index_in_set{0};
  std::string path;  // real
  Scene scene;       // synthetic
  std::uint64_t noise_seed{0};
};

Config SyntheticConfig() {
  Config config;
  config.pipeline.camera.has_extrinsics = true;
  config.pipeline.camera.X_WC = CameraLookingAt(Table{}.TopCenter(), CameraPose{0.9, 50.0, 0.0});
  return config;
}

// The frames, the same in every process.
std::vector<FrameSpec> MakeFrames(const Options& o) {
  std::vector<FrameSpec> frames;
  std::vector<std::string> files = bench::SharedRealClouds(o.data_dir);
  for (std::size_t i = 0; i < files.size(); ++i) {
    FrameSpec f;
    f.name = std::filesystem::path(files[i]).stem().string();
    f.index_in_set = static_cast<int>(i);
    f.path = files[i];
    frames.push_back(f);
  }
  // bench_grasp's clutter scenes.
  const Config config = SyntheticConfig();
  SplitMix64 rng(o.seed);
  std::uint64_t scene_seed = o.seed * 1000003ull;
  int made = 0;
  while (made < o.synthetic) {
    SceneOptions options;
    options.objects = 3 + static_cast<int>(rng.UniformInt(8));
    FrameSpec f;
    if (!PlaceObjects(options, scene_seed++, &f.scene).ok()) continue;
    f.scene.X_WC = config.pipeline.camera.X_WC;
    f.noise_seed = rng.Next();
    f.synthetic = true;
    f.index_in_set = made;
    f.name = "synthetic_" + std::to_string(made) + " (" + std::to_string(options.objects) + ")";
    frames.push_back(f);
    ++made;
  }
  return frames;
}

bool Runs(const VariantSpec& v, const FrameSpec& f, const Options& o) {
  return !v.pcl || v.leaf > 0.0 || f.index_in_set % o.full_every == 0;
}

// ---------------------------------------------------------------------------------------
// Quality on a synthetic frame.

struct Prediction {
  const std::int32_t* pixels{nullptr};
  int count{0};
  bool fitted{false};
  Superquadric sq_C;
};

struct Quality {
  int eligible{0};
  int iou_ok{0};
  int radial_n{0};
  double radial_sum{0.0};
  int grasp_ok{0};
};

Quality Evaluate(const Scene& scene, const SensorFrame& frame,
                 const std::vector<Prediction>& predictions, const Grasp* best_W,
                 const Eigen::Vector3d& best_centre_W, const GripperOptions& gripper) {
  Quality q;
  const int n_pixels = static_cast<int>(frame.cloud.size());
  std::vector<int> owner(n_pixels, -1);
  for (int p = 0; p < static_cast<int>(predictions.size()); ++p)
    for (int i = 0; i < predictions[p].count; ++i) owner[predictions[p].pixels[i]] = p;
  const int n_true = static_cast<int>(scene.objects.size());
  for (int k = 0; k < n_true; ++k) {
    if (frame.visible_pixels[k] < 100) continue;
    ++q.eligible;
    std::map<int, int> inter;
    int gt = 0;
    for (int i = 0; i < n_pixels; ++i) {
      if (frame.labels[i] != k + 1 || !IsFinite(frame.cloud[i])) continue;
      ++gt;
      if (owner[i] >= 0) ++inter[owner[i]];
    }
    double best = 0.0;
    int best_p = -1;
    for (const auto& [p, count] : inter) {
      const double iou = static_cast<double>(count) / (gt + predictions[p].count - count);
      if (iou > best) best = iou, best_p = p;
    }
    q.iou_ok += best >= 0.8;
    if (best >= 0.5 && predictions[best_p].fitted &&
        scene.objects[k].shape.kind == ShapeKind::kSuperellipsoid) {
      const Superquadric truth_C{scene.objects[k].shape.superquadric, scene.X_CO(k)};
      q.radial_sum += MeanRadialErrorRatio(truth_C, predictions[best_p].sq_C, 0.002);
      ++q.radial_n;
    }
  }
  if (best_W != nullptr) {
    int target = 0;
    double best_d = HUGE_VAL;
    for (int k = 0; k < n_true; ++k) {
      const double d = (scene.objects[k].X_WO.translation() - best_centre_W).head<2>().norm();
      if (d < best_d) best_d = d, target = k;
    }
    q.grasp_ok = eval::EvaluateGrasp(scene, target, gripper, *best_W).success ? 1 : 0;
  }
  return q;
}

// ---------------------------------------------------------------------------------------
// One variant in this process: prints "T", "Q" and "R" lines for the driver.

void PrintTimes(int index, const std::array<double, kStages>& t, int objects) {
  std::printf("T %d", index);
  for (double v : t) std::printf(" %.4f", v);
  std::printf(" %d\n", objects);
}

void PrintQuality(int index, const Quality& q) {
  std::printf("Q %d %d %d %d %.6f %d\n", index, q.eligible, q.iou_ok, q.radial_n, q.radial_sum,
              q.grasp_ok);
}

bool LoadReal(const FrameSpec& f, io::PcdData* pcd) {
  try {
    *pcd = io::ReadPcdFile(f.path);
  } catch (const io::FormatError& e) {
    std::fprintf(stderr, "bench_baseline: %s\n", e.what());
    return false;
  }
  return true;
}

int RunSqgrasp(const std::vector<FrameSpec>& frames, const Options& o) {
  const auto stages = [](const FrameResult& r, double cpu_ms) {
    const StageTiming& t = r.timing;
    return std::array<double, kStages>{
        0.0,      t.plane_ms, t.normals_ms, t.segment_ms, t.outliers_ms + t.pose_ms + t.mirror_ms,
        t.fit_ms, t.grasp_ms, t.total_ms,   cpu_ms};
  };
  const auto run = [&](Pipeline& pipeline, FrameResult* result, const OrganizedCloud& cloud) {
    std::vector<std::array<double, kStages>> runs;
    for (int r = 0; r < o.reps; ++r) {
      const double cpu0 = ThreadCpuMs();
      pipeline.ProcessFrame(cloud, result).IgnoreError();
      runs.push_back(stages(*result, ThreadCpuMs() - cpu0));
    }
    std::sort(runs.begin(), runs.end(),
              [](const auto& a, const auto& b) { return a[kFrame] < b[kFrame]; });
    return runs[runs.size() / 2];
  };
  {
    Pipeline pipeline{PipelineOptions{}};
    FrameResult result = pipeline.MakeResult();
    io::PcdData pcd;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (frames[i].synthetic) continue;
      if (!LoadReal(frames[i], &pcd)) return 2;
      PrintTimes(static_cast<int>(i), run(pipeline, &result, pcd.cloud), result.object_count);
    }
  }
  const Config config = SyntheticConfig();
  Pipeline pipeline{config.pipeline};
  FrameResult result = pipeline.MakeResult();
  SceneRenderer renderer(config.pipeline.capacities.max_objects);
  SensorFrame frame(Intrinsics::KinectV1Depth(), config.pipeline.capacities.max_objects);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].synthetic) continue;
    if (!renderer.Render(frames[i].scene, SensorOptions{}, frames[i].noise_seed, &frame).ok())
      return 2;
    PrintTimes(static_cast<int>(i), run(pipeline, &result, frame.cloud), result.object_count);
    std::vector<Prediction> predictions;
    for (int k = 0; k < result.object_count; ++k) {
      const DetectedObject& d = result.objects[k];
      predictions.push_back(
          {d.pixels, d.pixel_count, d.status.ok() && d.fit.status.ok(), d.fit.sq});
    }
    const Grasp* best = nullptr;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    if (result.best_object >= 0) {
      best = &result.objects[result.best_object].grasps.grasps[result.best_grasp];
      centre = result.objects[result.best_object].sq_F.X_FS.translation();
    }
    PrintQuality(static_cast<int>(i), Evaluate(frames[i].scene, frame, predictions, best, centre,
                                               config.pipeline.gripper));
  }
  return 0;
}

// sqgrasp's grasp selection (Pipeline::RunGrasps) on the baseline's fits: objects whose fit
// explains their points (rms <= max_fit_rms) first, then the highest score. Frame F is W
// when X_WC is given (synthetic frames), else the camera frame. Returns the grasp time, ms.
double PlanBaselineGrasps(GraspPlanner* planner, const PipelineOptions& options,
                          const baseline::PclFrame& pf, bool world, const RigidTransform& X_WC,
                          int* best_object, Grasp* best_grasp) {
  const Clock::time_point t0 = Clock::now();
  *best_object = -1;
  if (!pf.plane_found || pf.objects.empty()) return MsSince(t0);
  const RigidTransform X_FC = world ? X_WC : RigidTransform::Identity();
  const int n = std::min<int>(static_cast<int>(pf.objects.size()), options.capacities.max_objects);
  std::vector<Superquadric> sqs(n);
  std::unique_ptr<bool[]> enabled(new bool[n]);
  for (int k = 0; k < n; ++k) {
    sqs[k] = {pf.objects[k].sq_C.shape, X_FC * pf.objects[k].sq_C.X_FS};
    enabled[k] = pf.objects[k].fitted;
  }
  Plane plane_F;
  plane_F.n = X_FC.linear() * pf.plane_C.n;
  plane_F.d = pf.plane_C.d - plane_F.n.dot(X_FC.translation());
  const Eigen::Vector3d up = world ? Eigen::Vector3d::UnitZ() : plane_F.n;
  if (!planner->SetScene(sqs.data(), n, plane_F, up, enabled.get()).ok()) return MsSince(t0);
  planner->SetViewpoint(X_FC.translation());
  for (int k = 0; k < n; ++k) {
    const baseline::PclObject& o = pf.objects[k];
    if (enabled[k])
      planner
          ->SetObjectPoints(k, o.points_C.data(), static_cast<int>(o.points_C.size()), X_FC,
                            o.visible)
          .IgnoreError();
  }
  double best_rank = -1.0;
  GraspSet set;
  for (int k = 0; k < n; ++k) {
    if (!enabled[k]) continue;
    planner->Plan(k, &set).IgnoreError();
    const bool trusted = pf.objects[k].rms_m <= options.grasp.max_fit_rms;
    const double rank = set.count > 0 ? set.grasps[0].score + (trusted ? 1.0 : 0.0) : -1.0;
    if (set.count > 0 && rank > best_rank) {
      best_rank = rank;
      *best_object = k;
      *best_grasp = set.grasps[0];
    }
  }
  return MsSince(t0);
}

int RunPcl(const VariantSpec& v, const std::vector<FrameSpec>& frames, const Options& o) {
  const Config config = SyntheticConfig();
  const PipelineOptions& po = config.pipeline;
  GraspPlanner planner(po.gripper, po.grasp, po.capacities);
  baseline::PclOptions options;
  options.segmenter = v.segmenter;
  options.voxel_leaf = v.leaf;
  options.min_object_points = v.min_points;
  SceneRenderer renderer(po.capacities.max_objects);
  SensorFrame frame(Intrinsics::KinectV1Depth(), po.capacities.max_objects);
  io::PcdData pcd;
  baseline::PclFrame pf;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const FrameSpec& f = frames[i];
    if (!Runs(v, f, o)) continue;
    const OrganizedCloud* cloud = &pcd.cloud;
    if (f.synthetic) {
      if (!renderer.Render(f.scene, SensorOptions{}, f.noise_seed, &frame).ok()) return 2;
      cloud = &frame.cloud;
    } else if (!LoadReal(f, &pcd)) {
      return 2;
    }
    const double cpu0 = ThreadCpuMs();
    baseline::RunPclPipeline(*cloud, options, &pf);
    if (std::getenv("BASELINE_DEBUG") != nullptr) {
      std::fprintf(stderr, "%s: in %d above %d plane %d n (%.3f %.3f %.3f) d %.3f objects %zu\n",
                   f.name.c_str(), pf.points_in, pf.points_above, pf.plane_found, pf.plane_C.n.x(),
                   pf.plane_C.n.y(), pf.plane_C.n.z(), pf.plane_C.d, pf.objects.size());
      for (const baseline::PclObject& obj : pf.objects) {
        const Eigen::Vector3d c = po.camera.X_WC * obj.sq_C.X_FS.translation();
        std::fprintf(stderr,
                     "  pts %zu vis %d fit %d a (%.3f %.3f %.3f) e (%.2f %.2f) rms %.4f c_W (%.3f "
                     "%.3f %.3f) evals %d\n",
                     obj.pixels.size(), obj.visible, obj.fitted, obj.sq_C.shape.a.x(),
                     obj.sq_C.shape.a.y(), obj.sq_C.shape.a.z(), obj.sq_C.shape.e1,
                     obj.sq_C.shape.e2, obj.rms_m, c.x(), c.y(), c.z(), obj.evaluations);
      }
      if (f.synthetic) {
        for (const SceneObject& so : f.scene.objects)
          std::fprintf(stderr, "  true %s at (%.3f %.3f %.3f)\n", ToString(so.kind),
                       so.X_WO.translation().x(), so.X_WO.translation().y(),
                       so.X_WO.translation().z());
      }
    }
    int best_object = -1;
    Grasp best_grasp;
    const double grasp_ms = PlanBaselineGrasps(&planner, po, pf, f.synthetic, po.camera.X_WC,
                                               &best_object, &best_grasp);
    const double cpu_ms = ThreadCpuMs() - cpu0;
    const baseline::PclTiming& t = pf.timing;
    PrintTimes(static_cast<int>(i),
               {t.input_ms, t.plane_ms, t.normals_ms, t.segment_ms, t.objects_ms, t.fit_ms,
                grasp_ms, t.Total() + grasp_ms, cpu_ms},
               static_cast<int>(pf.objects.size()));
    if (!f.synthetic) continue;
    std::vector<Prediction> predictions;
    for (const baseline::PclObject& obj : pf.objects) {
      predictions.push_back(
          {obj.pixels.data(), static_cast<int>(obj.pixels.size()), obj.fitted, obj.sq_C});
    }
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    if (best_object >= 0) centre = po.camera.X_WC * pf.objects[best_object].sq_C.X_FS.translation();
    PrintQuality(static_cast<int>(i),
                 Evaluate(f.scene, frame, predictions, best_object >= 0 ? &best_grasp : nullptr,
                          centre, po.gripper));
    std::fflush(stdout);
  }
  return 0;
}

int RunVariant(const Options& o) {
  const std::vector<FrameSpec> frames = MakeFrames(o);
  int rc = 2;
  for (const VariantSpec& v : kVariants) {
    if (o.variant == v.name) rc = v.pcl ? RunPcl(v, frames, o) : RunSqgrasp(frames, o);
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("R %ld\n", usage.ru_maxrss);
  return rc;
}

// ---------------------------------------------------------------------------------------
// The driver.

struct VariantResult {
  std::map<int, std::array<double, kStages>> times;  // frame index -> stage ms
  std::map<int, int> objects;
  std::map<int, Quality> quality;
  long rss_kb{0};
  bool ran{false};
};

FILE* StartChild(const std::string& exe, const Options& o, const char* variant) {
  std::string cmd = "'" + exe + "' --variant " + variant + " --synthetic " +
                    std::to_string(o.synthetic) + " --full-every " + std::to_string(o.full_every) +
                    " --reps " + std::to_string(o.reps) + " --seed " + std::to_string(o.seed) +
                    " '" + o.data_dir + "'";
  return popen(cmd.c_str(), "r");
}

// Reads a variant's lines (T, Q, R) from `pipe`, copying each to `copy` when not null.
bool ReadVariant(FILE* pipe, VariantResult* out, FILE* copy) {
  char line[1024];
  while (std::fgets(line, sizeof line, pipe) != nullptr) {
    if (copy != nullptr) std::fputs(line, copy);
    std::istringstream in(line);
    std::string tag;
    in >> tag;
    if (tag == "T") {
      int index = 0, objects = 0;
      std::array<double, kStages> t{};
      in >> index;
      for (double& v : t) in >> v;
      in >> objects;
      out->times[index] = t;
      out->objects[index] = objects;
    } else if (tag == "Q") {
      int index = 0;
      Quality q;
      in >> index >> q.eligible >> q.iou_ok >> q.radial_n >> q.radial_sum >> q.grasp_ok;
      out->quality[index] = q;
    } else if (tag == "R") {
      in >> out->rss_kb;
    }
  }
  return true;
}

bool FinishChild(FILE* pipe, VariantResult* out, FILE* copy) {
  if (pipe == nullptr) return false;
  ReadVariant(pipe, out, copy);
  out->ran = pclose(pipe) == 0;
  return out->ran;
}

// The stored run of a baseline variant (--store):
// DIR/NAME-s<synthetic>-f<full_every>-seed<seed>.txt, so that a store holds runs of the same frames
// only.
std::string StorePath(const Options& o, const char* variant) {
  return o.store + "/" + variant + "-s" + std::to_string(o.synthetic) + "-f" +
         std::to_string(o.full_every) + "-seed" + std::to_string(o.seed) + ".txt";
}

// Nearest-rank quantile.
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t k = static_cast<std::size_t>(std::ceil(q * v.size()));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

struct QualitySum {
  int frames{0}, eligible{0}, iou_ok{0}, radial_n{0}, grasp_ok{0};
  double radial_sum{0.0};
  void Add(const Quality& q) {
    ++frames;
    eligible += q.eligible;
    iou_ok += q.iou_ok;
    radial_n += q.radial_n;
    radial_sum += q.radial_sum;
    grasp_ok += q.grasp_ok;
  }
  double IouShare() const { return eligible ? 100.0 * iou_ok / eligible : 0.0; }
  double Radial() const { return radial_n ? 100.0 * radial_sum / radial_n : std::nan(""); }
  double Grasp() const { return frames ? 100.0 * grasp_ok / frames : 0.0; }
};

std::string Ratio(double base, double sq) {
  char buf[32];
  if (!(sq > 1e-3) || !(base > 1e-3)) return "-";
  std::snprintf(buf, sizeof buf, "%.1fx", base / sq);
  return buf;
}

int Drive(const Options& o, const std::string& exe) {
  const std::vector<FrameSpec> frames = MakeFrames(o);
  int real = 0;
  for (const FrameSpec& f : frames) real += !f.synthetic;
  std::printf(
      "bench_baseline: sqgrasp against the usual PCL pipeline, %d real + %d synthetic frames; "
      "sqgrasp: median of %d runs per frame, baselines: 1 run; full-resolution baselines on "
      "every %d. frame of each set\n\n",
      real, o.synthetic, o.reps, o.full_every);
  std::fflush(stdout);
  std::map<std::string, VariantResult> results;
  // sqgrasp alone first, then the baselines --jobs at a time.
  std::vector<const VariantSpec*> todo;
  for (const VariantSpec& v : kVariants) {
    if (v.pcl && !o.only.empty() &&
        ("," + o.only + ",").find("," + std::string(v.name) + ",") == std::string::npos)
      continue;
    todo.push_back(&v);
  }
  // A stored baseline run (--store) is read instead of run again: the baselines do not
  // change with sqgrasp's code, sqgrasp always runs.
  if (!o.store.empty()) {
    std::vector<const VariantSpec*> run;
    for (const VariantSpec* v : todo) {
      FILE* stored = v->pcl ? std::fopen(StorePath(o, v->name).c_str(), "r") : nullptr;
      if (stored == nullptr) {
        run.push_back(v);
        continue;
      }
      VariantResult& r = results[v->name];
      ReadVariant(stored, &r, nullptr);
      std::fclose(stored);
      r.ran = r.rss_kb > 0;
      if (!r.ran) {
        std::fprintf(stderr, "bench_baseline: %s: incomplete stored run\n",
                     StorePath(o, v->name).c_str());
        return 2;
      }
      std::fprintf(stderr, "bench_baseline: %s read from %s\n", v->name,
                   StorePath(o, v->name).c_str());
    }
    todo = run;
  }
  for (std::size_t first = 0; first < todo.size();) {
    const std::size_t batch = todo[first]->pcl ? static_cast<std::size_t>(o.jobs) : 1;
    const std::size_t last = std::min(todo.size(), first + batch);
    const Clock::time_point t0 = Clock::now();
    std::vector<FILE*> pipes, copies;
    for (std::size_t k = first; k < last; ++k) {
      pipes.push_back(StartChild(exe, o, todo[k]->name));
      const std::string tmp = o.store.empty() ? "" : StorePath(o, todo[k]->name) + ".part";
      copies.push_back(todo[k]->pcl && !tmp.empty() ? std::fopen(tmp.c_str(), "w") : nullptr);
    }
    for (std::size_t k = first; k < last; ++k) {
      FILE* copy = copies[k - first];
      const bool ok = FinishChild(pipes[k - first], &results[todo[k]->name], copy);
      if (copy != nullptr) {
        std::fclose(copy);
        const std::string path = StorePath(o, todo[k]->name);
        if (ok) std::filesystem::rename(path + ".part", path);
      }
      if (!ok) {
        std::fprintf(stderr, "bench_baseline: variant %s failed\n", todo[k]->name);
        return 2;
      }
      std::fprintf(stderr, "bench_baseline: %s done after %.0f s\n", todo[k]->name,
                   MsSince(t0) / 1e3);
    }
    first = last;
  }
  const VariantResult& sq = results["sqgrasp"];

  // Per baseline: the stage table on the frames it ran.
  struct Summary {
    const VariantSpec* v;
    int frames;
    double med, p99, ratio_med, ratio_min, cpu_ratio_med, cpu_ratio_min;
    QualitySum base_q, sq_q;
  };
  std::vector<Summary> summaries;
  for (const VariantSpec& v : kVariants) {
    if (!v.pcl || !results.count(v.name)) continue;
    const VariantResult& b = results[v.name];
    std::printf("%s (%s) against sqgrasp on the same %zu frames, ms per frame:\n", v.name,
                v.leaf > 0 ? "5 mm voxel grid" : "full resolution", b.times.size());
    std::printf("  %-8s | %9s %9s | %9s %9s | %8s %8s\n", "stage", "sq med", "sq p99", "base med",
                "base p99", "x med", "x p99");
    Summary s{&v, static_cast<int>(b.times.size()), 0, 0, 0, 0, 0, 0, {}, {}};
    for (int st = 0; st < kStages; ++st) {
      std::vector<double> sv, bv, ratio;
      for (const auto& [index, t] : b.times) {
        const auto it = sq.times.find(index);
        if (it == sq.times.end()) continue;
        sv.push_back(it->second[st]);
        bv.push_back(t[st]);
        if (st >= kFrame) ratio.push_back(t[st] / it->second[st]);
      }
      const double smed = Median(sv), sp99 = Quantile(sv, 0.99);
      const double bmed = Median(bv), bp99 = Quantile(bv, 0.99);
      std::printf("  %-8s | %9.2f %9.2f | %9.2f %9.2f | %8s %8s\n", kStageNames[st], smed, sp99,
                  bmed, bp99, Ratio(bmed, smed).c_str(), Ratio(bp99, sp99).c_str());
      if (st == kFrame) {
        s.med = bmed;
        s.p99 = bp99;
        s.ratio_med = Median(ratio);
        s.ratio_min = ratio.empty() ? 0.0 : *std::min_element(ratio.begin(), ratio.end());
      } else if (st == kCpu) {
        s.cpu_ratio_med = Median(ratio);
        s.cpu_ratio_min = ratio.empty() ? 0.0 : *std::min_element(ratio.begin(), ratio.end());
      }
    }
    for (const auto& [index, q] : b.quality) {
      s.base_q.Add(q);
      const auto it = sq.quality.find(index);
      if (it != sq.quality.end()) s.sq_q.Add(it->second);
    }
    std::printf(
        "  per-frame speed-up of sqgrasp (baseline / sqgrasp whole frame): wall clock median "
        "%.1fx, smallest %.1fx; CPU time median %.1fx, smallest %.1fx\n\n",
        s.ratio_med, s.ratio_min, s.cpu_ratio_med, s.cpu_ratio_min);
    summaries.push_back(s);
  }

  // The summary.
  std::vector<double> sq_total;
  QualitySum sq_all;
  for (const auto& [index, t] : sq.times) sq_total.push_back(t[kFrame]);
  for (const auto& [index, q] : sq.quality) sq_all.Add(q);
  std::printf(
      "summary: whole-frame wall ms over each variant's frames; x = per-frame ratio baseline / "
      "sqgrasp (wall clock, thread CPU time), median and smallest; quality on its synthetic "
      "frames, sqgrasp's on the same frames in brackets\n");
  std::printf("%-10s %6s %9s %9s %7s %7s %7s %7s %7s | %15s | %15s | %15s | %s\n", "variant",
              "frames", "frame med", "frame p99", "x wall", "x min", "x cpu", "x min", "RSS MB",
              "IoU>=0.8 %", "radial err %", "grasp %", "target");
  std::printf(
      "%-10s %6zu %9.2f %9.2f %7s %7s %7s %7s %7.1f | %6.1f %8s | %6.2f %8s | %6.1f %8s |\n",
      "sqgrasp", sq.times.size(), Median(sq_total), Quantile(sq_total, 0.99), "-", "-", "-", "-",
      sq.rss_kb / 1024.0, sq_all.IouShare(), "", sq_all.Radial(), "", sq_all.Grasp(), "");
  int met = 0;
  for (const Summary& s : summaries) {
    const double need = s.v->leaf > 0 ? 5.0 : 50.0;
    const bool fast = std::min(s.ratio_med, s.cpu_ratio_med) >= need;
    const bool quality = s.sq_q.IouShare() >= s.base_q.IouShare() &&
                         !(s.sq_q.Radial() > s.base_q.Radial()) &&
                         s.sq_q.Grasp() >= s.base_q.Grasp();
    met += fast && quality;
    char iou[16], radial[16], grasp[16];
    std::snprintf(iou, sizeof iou, "(%.1f)", s.sq_q.IouShare());
    std::snprintf(radial, sizeof radial, "(%.2f)", s.sq_q.Radial());
    std::snprintf(grasp, sizeof grasp, "(%.1f)", s.sq_q.Grasp());
    std::printf(
        "%-10s %6d %9.1f %9.1f %6.0fx %6.0fx %6.0fx %6.0fx %7.1f | %6.1f %8s | %6.2f %8s | %6.1f "
        "%8s | >= %.0fx: %s; quality: %s\n",
        s.v->name, s.frames, s.med, s.p99, s.ratio_med, s.ratio_min, s.cpu_ratio_med,
        s.cpu_ratio_min, results[s.v->name].rss_kb / 1024.0, s.base_q.IouShare(), iou,
        s.base_q.Radial(), radial, s.base_q.Grasp(), grasp, need, fast ? "met" : "NOT met",
        quality ? "equal or better" : "WORSE");
  }
  std::printf(
      "\ntargets (>= 50x full resolution, >= 5x on the 5 mm grid, equal or better "
      "quality): %d of %zu baselines met\n",
      met, summaries.size());

  if (!o.png.empty()) {
    baseline::FigureSpec spec;
    spec.title = "MEDIAN TIME PER FRAME BY STAGE: SQGRASP AGAINST THE PCL PIPELINE";
    for (int st = 0; st < kFrame; ++st) {
      std::string s = kStageNames[st];
      std::transform(s.begin(), s.end(), s.begin(), [](char c) { return std::toupper(c); });
      spec.stages.push_back(s);
    }
    for (const VariantSpec& v : kVariants) {
      if (!results.count(v.name)) continue;
      const VariantResult& r = results[v.name];
      baseline::FigureBar bar;
      bar.label = v.label;
      for (int st = 0; st < kStages; ++st) {
        std::vector<double> values;
        for (const auto& [index, t] : r.times) values.push_back(t[st]);
        if (st < kFrame) {
          bar.stage_ms.push_back(Median(values));
        } else if (st == kFrame) {
          bar.total_ms = Median(values);
        }
      }
      spec.bars.push_back(bar);
    }
    try {
      baseline::WriteStageFigure(o.png, spec);
    } catch (const io::FormatError& e) {
      std::fprintf(stderr, "bench_baseline: %s\n", e.what());
      return 2;
    }
    std::printf("figure: %s\n", o.png.c_str());
  }
  return 0;
}

int Usage() {
  std::fprintf(stderr,
               "usage: bench_baseline [--synthetic N] [--full-every K] [--reps R] [--seed S] "
               "[--jobs J] [--png PATH] [--only NAME,...] [--store DIR] [--variant NAME] "
               "[DATA_DIR]\n");
  return 2;
}

int Main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const auto whole = [&](long lo, int* out) {
      if (i + 1 >= argc) return false;
      const long v = ParseWhole(argv[++i], lo);
      if (v < 0) return false;
      *out = static_cast<int>(v);
      return true;
    };
    if (!std::strcmp(argv[i], "--synthetic")) {
      if (!whole(0, &o.synthetic)) return Usage();
    } else if (!std::strcmp(argv[i], "--full-every")) {
      if (!whole(1, &o.full_every)) return Usage();
    } else if (!std::strcmp(argv[i], "--jobs")) {
      if (!whole(1, &o.jobs)) return Usage();
    } else if (!std::strcmp(argv[i], "--reps")) {
      if (!whole(1, &o.reps)) return Usage();
    } else if (!std::strcmp(argv[i], "--seed")) {
      int s = 0;
      if (!whole(0, &s)) return Usage();
      o.seed = static_cast<std::uint64_t>(s);
    } else if (!std::strcmp(argv[i], "--png") && i + 1 < argc) {
      o.png = argv[++i];
    } else if (!std::strcmp(argv[i], "--store") && i + 1 < argc) {
      o.store = argv[++i];
      std::error_code ec;
      std::filesystem::create_directories(o.store, ec);
      if (!std::filesystem::is_directory(o.store)) {
        std::fprintf(stderr, "bench_baseline: --store %s: not a directory\n", o.store.c_str());
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      o.only = argv[++i];
    } else if (!std::strcmp(argv[i], "--variant") && i + 1 < argc) {
      o.variant = argv[++i];
      bool known = false;
      for (const VariantSpec& v : kVariants) known |= o.variant == v.name;
      if (!known) {
        std::fprintf(stderr, "bench_baseline: unknown variant '%s'\n", o.variant.c_str());
        return 2;
      }
    } else if (argv[i][0] == '-') {
      return Usage();
    } else {
      o.data_dir = argv[i];
    }
  }
  if (!std::filesystem::is_regular_file(o.data_dir + "/milk_cartoon_all_small_clorox.pcd")) {
    std::fprintf(stderr, "bench_baseline: %s: no shared real clouds there\n", o.data_dir.c_str());
    return 2;
  }
  if (!o.variant.empty()) return RunVariant(o);
  char exe[4096];
  const ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (len <= 0) return 2;
  exe[len] = '\0';
  return Drive(o, exe);
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Main(argc, argv); }
