// bench_fit: accuracy and speed of the superquadric fit, as the paper's Table II.
//
// The five Table II objects at the issue's sizes, each in 5 poses on a table, seen by the
// synthetic Kinect (sqgrasp_scene: disparity noise, quantisation, lateral jitter,
// dropouts) from 0.6, 0.9 and 1.2 m. Every view goes through the real per-object stages
// (outlier removal, pose, mirroring) with the true table plane, then the fitter. Per fit:
// the radial error against the TRUE surface (points sampled on it, their radial distance
// to the fitted surface over their distance from its centre, averaged; reference.md
// section 1), the symmetric Chamfer distance between the two surfaces, the fit time,
// iterations and starts. Ablations change one thing of the default configuration each.
// Then the exponent range (issue 17): seeded superellipsoids for every pair of exponent
// classes (kExponentClasses, for e1 and e2), upright and lying, through the same stages,
// reported per class for the default, for the fitter without the orientation hypotheses
// (fit.orientation_hypotheses: false) and for the refinement limits before the range (same
// run).
// Then the clutter scenes: the whole Pipeline on seeded cluttered tables, every object
// fitted, counting non-finite results.
//
//   bench_fit [--clutter-scenes N] [--verbose] [--quick] [--without DEFECT]...
// --quick: the default, the refine-limits, the no-hypotheses and the no-coverage rows only, no
// clutter;
// --verbose: every range view.
// BENCH_FIT_ONLY / BENCH_FIT_RANGE (environment): more configurations by name, for the
// ablation table / also on the exponent range.
//
// Times are wall-clock (steady_clock) and thread CPU medians of one run on this machine;
// everything else is deterministic.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/core/random.hpp"
#include "sqgrasp/fit/fitter.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/perception/mirror.hpp"
#include "sqgrasp/perception/outliers.hpp"
#include "sqgrasp/perception/pose.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

struct Kind {
  const char* name;
  SuperquadricShape shape;
};

// Table II's objects at the issue's sizes (semi-axes, m).
const Kind kKinds[] = {
    {"toy cylinder", {{0.023, 0.023, 0.075}, 0.1, 1.0}},
    {"ball", {{0.035, 0.035, 0.035}, 1.0, 1.0}},
    {"cheese box", {{0.07, 0.045, 0.0225}, 0.1, 0.1}},
    {"die", {{0.025, 0.025, 0.025}, 0.1, 0.1}},
    {"Pringles can", {{0.0375, 0.0375, 0.115}, 0.1, 1.0}},
};
constexpr int kKindCount = 5;
constexpr int kPoses = 5;
const double kDistances[] = {0.6, 0.9, 1.2};
constexpr int kDistanceCount = 3;

// The exponent range (issue 17): e1 and e2 each drawn within one of these classes, every
// pair of classes, kRangeShapes shapes per pair, each upright and lying, at every distance.
const double kExponentClasses[][2] = {{0.1, 0.5}, {0.5, 1.0}, {1.0, 1.5}, {1.5, 1.9}};
constexpr int kExponentClassCount = 4;
constexpr int kRangeShapes = 2;
constexpr double kRangeMinAxis = 0.015;  // semi-axes drawn in [15, 120] mm
constexpr double kRangeMaxAxis = 0.120;

// One rendered view after outlier removal: the visible points, the plane, the truth.
struct View {
  int kind{0};  // index into kKinds; -1 for a view of the exponent range
  int pose{0};
  int distance{0};
  // Exponent-range views: the class of e1 and of e2 (kExponentClasses), and whether the
  // object lies on its side (a horizontal S axis z) or stands (S's z up).
  int e1_class{-1};
  int e2_class{-1};
  bool lying{false};
  std::vector<Point3f> visible_C;
  std::vector<Point3f> silhouette_C;  // the outlier stage's silhouette, for the pose's hull
  Plane plane_C;
  Superquadric truth_C;
};

struct Variant {
  const char* name;
  FitOptions fit;
  CentreMethod centre{CentreMethod::kFootprint};
  MirrorMethod mirror{MirrorMethod::kHalfTurn};
  bool oracle_pose{false};  // diagnostic: mirror and fit about the TRUE centre and yaw
  int remirror{0};          // rounds of: mirror again about the fitted centre, fit again
};

struct Sample {
  double radial{0.0};   // fraction
  double chamfer{0.0};  // m
  double time_ms{0.0};
  double cpu_ms{0.0};  // thread CPU time: what the fit costs whatever else the machine runs
  int iterations{0};
  int starts{0};
  double misfit{0.0};     // the fit's rms radial residual over its mean semi-axis
  const char* solve{""};  // the solve that produced it (FitSolve)
  bool finite{true};
  bool ok{true};
  double centre_error{0.0};  // pose stage centre vs true centre, m
  SuperquadricShape shape;
};

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

// Symmetric Chamfer distance: mean nearest-neighbour distance each way, averaged.
double Chamfer(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  auto one_way = [](const std::vector<Eigen::Vector3d>& p, const std::vector<Eigen::Vector3d>& q) {
    double sum = 0.0;
    for (const Eigen::Vector3d& x : p) {
      double best = 1e30;
      for (const Eigen::Vector3d& y : q) best = std::min(best, (x - y).squaredNorm());
      sum += std::sqrt(best);
    }
    return sum / static_cast<double>(p.size());
  };
  if (a.empty() || b.empty()) return NAN;
  return 0.5 * (one_way(a, b) + one_way(b, a));
}

std::vector<Eigen::Vector3d> SurfaceIn(const Superquadric& sq, double spacing) {
  std::vector<Eigen::Vector3d> out = SampleSurface(sq.shape, spacing);
  for (Eigen::Vector3d& p : out) p = sq.X_FS * p;
  return out;
}

// Renders one object placed by X_WO (resting on the table) from `distance` and runs the
// outlier stage, as the pipeline does (at most half the pipeline's object capacity seen).
class ViewRenderer {
 public:
  explicit ViewRenderer(const SensorOptions& sensor)
      : sensor_(sensor),
        renderer_(4),
        frame_(Intrinsics::KinectV1Depth(), 4),
        outlier_ws_(outlier_options_, 640 * 480),
        object_(640 * 480) {}

  View Render(const SuperquadricShape& shape, const RigidTransform& X_WO, double distance,
              std::uint64_t seed) {
    Scene scene;
    SceneObject obj;
    obj.kind = ObjectKind::kSuperellipsoid;
    obj.shape = Shape::Superellipsoid(shape);
    obj.X_WO = X_WO;
    obj.X_WO.translation() += scene.table.TopCenter();
    scene.objects.push_back(obj);
    CameraPose cam;
    cam.distance = distance;
    // Look at the object so that every view sees it whole.
    scene.X_WC = CameraLookingAt(obj.X_WO.translation(), cam);
    if (Status st = renderer_.Render(scene, sensor_, seed, &frame_); !st.ok()) {
      std::fprintf(stderr, "render failed: %s\n", st.reason());
      std::exit(1);
    }
    indices_.clear();
    for (int i = 0; i < 640 * 480; ++i)
      if (frame_.labels[static_cast<std::size_t>(i)] == 1 &&
          IsFinite(frame_.cloud[static_cast<std::size_t>(i)]))
        indices_.push_back(i);
    OutlierInput in;
    in.cloud = &frame_.cloud;
    in.indices = indices_.data();
    in.count = static_cast<int>(indices_.size());
    in.max_visible = kMaxPointsPerObject / 2;
    OutlierResult out;
    if (Status st = RunOutliers(outlier_options_, in, outlier_ws_, &object_, &out); !st.ok()) {
      std::fprintf(stderr, "outliers failed: %s\n", st.reason());
      std::exit(1);
    }
    View v;
    v.visible_C.assign(object_.points.begin(), object_.points.begin() + object_.visible);
    v.silhouette_C.assign(out.silhouette, out.silhouette + out.silhouette_count);
    v.plane_C = scene.TablePlaneInCamera();
    v.truth_C.shape = shape;
    v.truth_C.X_FS = scene.X_CO(0);
    return v;
  }

  // The pipeline's per-object capacity (visible + mirrored), as shipped.
  static constexpr int kMaxPointsPerObject = 40000;

 private:
  SensorOptions sensor_;
  SceneRenderer renderer_;
  SensorFrame frame_;
  OutlierOptions outlier_options_;
  OutlierWorkspace outlier_ws_;
  ObjectCloud object_;
  std::vector<std::int32_t> indices_;
};

RigidTransform Yawed(double yaw_rad, const Eigen::Vector3d& position) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = position;
  return X;
}

std::vector<View> RenderViews(const SensorOptions& sensor) {
  std::vector<View> views;
  ViewRenderer renderer(sensor);
  const double yaws_deg[kPoses] = {0.0, 25.0, 50.0, 80.0, 125.0};
  const double dx[kPoses] = {0.0, 0.06, -0.05, 0.03, -0.08};
  const double dy[kPoses] = {0.0, -0.04, 0.05, 0.08, -0.02};
  for (int k = 0; k < kKindCount; ++k) {
    for (int p = 0; p < kPoses; ++p) {
      for (int d = 0; d < kDistanceCount; ++d) {
        const std::uint64_t seed = 1000u + static_cast<std::uint64_t>(100 * k + 10 * p + d);
        const RigidTransform X_WO =
            Yawed(yaws_deg[p] * kPi / 180.0, Eigen::Vector3d(dx[p], dy[p], kKinds[k].shape.a.z()));
        View v = renderer.Render(kKinds[k].shape, X_WO, kDistances[d], seed);
        v.kind = k;
        v.pose = p;
        v.distance = d;
        views.push_back(std::move(v));
      }
    }
  }
  return views;
}

// The exponent range: for every (e1 class, e2 class) kRangeShapes shapes with seeded
// semi-axes and exponents, each upright and lying (S's x or y vertical, alternately, and
// its z horizontal), at a seeded yaw, from every distance (to the object's nearest side:
// the camera stays clear of the sensor's minimum range for the large ones).
std::vector<View> RenderRangeViews(const SensorOptions& sensor) {
  std::vector<View> views;
  ViewRenderer renderer(sensor);
  SplitMix64 rng(17);
  int shape_index = 0;
  for (int c1 = 0; c1 < kExponentClassCount; ++c1) {
    for (int c2 = 0; c2 < kExponentClassCount; ++c2) {
      for (int r = 0; r < kRangeShapes; ++r, ++shape_index) {
        SuperquadricShape shape;
        for (int c = 0; c < 3; ++c) shape.a(c) = rng.Uniform(kRangeMinAxis, kRangeMaxAxis);
        shape.e1 = rng.Uniform(kExponentClasses[c1][0], kExponentClasses[c1][1]);
        shape.e2 = rng.Uniform(kExponentClasses[c2][0], kExponentClasses[c2][1]);
        const double yaw = rng.Uniform(0.0, kPi);
        const Eigen::Vector2d offset(rng.Uniform(-0.06, 0.06), rng.Uniform(-0.05, 0.05));
        for (int lying = 0; lying < 2; ++lying) {
          RigidTransform X_WO = Yawed(yaw, Eigen::Vector3d(offset.x(), offset.y(), shape.a.z()));
          if (lying == 1) {
            // On its side: S's y (even shapes) or x (odd) turned to vertical.
            const int up = shape_index % 2 == 0 ? 1 : 0;
            const Eigen::Vector3d axis =
                up == 1 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
            X_WO.linear() = X_WO.linear() * Eigen::AngleAxisd(kPi / 2, axis).toRotationMatrix();
            X_WO.translation().z() = shape.a(up);
          }
          for (int d = 0; d < kDistanceCount; ++d) {
            const std::uint64_t seed =
                50000u + static_cast<std::uint64_t>(10 * (2 * shape_index + lying) + d);
            View v = renderer.Render(shape, X_WO, kDistances[d] + shape.a.maxCoeff(), seed);
            v.kind = -1;
            v.pose = shape_index;
            v.distance = d;
            v.e1_class = c1;
            v.e2_class = c2;
            v.lying = lying == 1;
            views.push_back(std::move(v));
          }
        }
      }
    }
  }
  return views;
}

std::vector<Sample> RunConfig(const Variant& c, const std::vector<View>& views, bool chamfer) {
  std::vector<Sample> samples;
  const int capacity = ViewRenderer::kMaxPointsPerObject;
  ObjectCloud object(capacity);
  PoseOptions pose_options;
  pose_options.centre = c.centre;
  PoseWorkspace pose_ws(pose_options, capacity);
  SuperquadricFitter fitter(c.fit, capacity);
  fitter.SetViewpoint(Eigen::Vector3d::Zero());  // the views' points are in the camera frame
  for (const View& v : views) {
    Sample s;
    const int n = std::min(static_cast<int>(v.visible_C.size()), capacity / 2);
    std::copy(v.visible_C.begin(), v.visible_C.begin() + n, object.points.begin());
    object.visible = object.total = n;
    PoseInput pin;
    pin.points_C = object.points.data();
    pin.count = n;
    pin.plane = v.plane_C;
    pin.hull_points_C = v.silhouette_C.data();  // as the pipeline passes them
    pin.hull_count = static_cast<int>(v.silhouette_C.size());
    PoseResult pose;
    MirrorResult mirror;
    FitResult fit;
    if (!RunPose(pose_options, pin, pose_ws, &pose).ok()) {
      s.ok = false;
    } else {
      s.centre_error = (pose.X_CO.translation() - v.truth_C.X_FS.translation()).norm();
      if (std::getenv("BENCH_FIT_DEBUG")) {
        // Centre error split: up (table normal), along the view direction, lateral.
        const Eigen::Vector3d up = v.plane_C.n;
        const Eigen::Vector3d dc = pose.X_CO.translation() - v.truth_C.X_FS.translation();
        Eigen::Vector3d view = v.truth_C.X_FS.translation();
        view = (view - view.dot(up) * up).normalized();
        std::fprintf(
            stderr,
            "%s kind %d pose %d dist %d: centre error up %+.1f view %+.1f lateral %+.1f mm\n",
            c.name, v.kind, v.pose, v.distance, 1e3 * dc.dot(up), 1e3 * dc.dot(view),
            1e3 * dc.dot(up.cross(view)));
      }
      if (c.oracle_pose) pose.X_CO = v.truth_C.X_FS;
      MirrorOptions mo;
      mo.method = c.mirror;
      MirrorInput min;
      min.X_CO = pose.X_CO;
      if (!RunMirror(mo, min, &object, &mirror).ok()) s.ok = false;
    }
    if (s.ok) {
      const double c0 = ThreadCpuMs();
      const auto t0 = std::chrono::steady_clock::now();
      Status st = fitter.Fit(object.points.data(), object.total, pose.X_CO, &fit, &v.plane_C,
                             object.visible);
      for (int r = 0; r < c.remirror && st.ok(); ++r) {
        RigidTransform X = pose.X_CO;
        X.translation() = fit.sq.X_FS.translation();
        object.total = object.visible;
        MirrorOptions mo;
        mo.method = c.mirror;
        MirrorInput min;
        min.X_CO = X;
        if (!RunMirror(mo, min, &object, &mirror).ok()) break;
        st = fitter.Fit(object.points.data(), object.total, X, &fit, &v.plane_C);
      }
      const auto t1 = std::chrono::steady_clock::now();
      s.time_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
      s.cpu_ms = ThreadCpuMs() - c0;
      s.ok = st.ok();
      s.iterations = fit.iterations;
      s.starts = fit.starts;
      s.misfit = fit.rms_residual / std::max(fit.sq.shape.a.mean(), 1e-9);
      s.solve = ToString(fit.final_solve.solve);
      s.finite = fit.sq.shape.a.allFinite() && std::isfinite(fit.sq.shape.e1) &&
                 std::isfinite(fit.sq.shape.e2) && fit.sq.X_FS.matrix().allFinite() &&
                 std::isfinite(fit.cost);
    }
    if (s.ok && s.finite) {
      s.shape = fit.sq.shape;
      if (std::getenv("BENCH_FIT_DEBUG") && v.distance == 1) {
        const Eigen::Vector3d dc = fit.sq.X_FS.translation() - v.truth_C.X_FS.translation();
        std::fprintf(stderr,
                     "FIT %s kind %d pose %d: a %.1f %.1f %.1f e %.2f %.2f centre err %.1f %.1f "
                     "%.1f mm it %d\n",
                     c.name, v.kind, v.pose, 1e3 * fit.sq.shape.a.x(), 1e3 * fit.sq.shape.a.y(),
                     1e3 * fit.sq.shape.a.z(), fit.sq.shape.e1, fit.sq.shape.e2, 1e3 * dc.x(),
                     1e3 * dc.y(), 1e3 * dc.z(), fit.iterations);
      }
      s.radial = MeanRadialErrorRatio(v.truth_C, fit.sq, 0.002);
      if (chamfer) s.chamfer = Chamfer(SurfaceIn(v.truth_C, 0.004), SurfaceIn(fit.sq, 0.004));
    } else {
      s.radial = NAN;
    }
    samples.push_back(s);
  }
  return samples;
}

// The exponent-range table of one configuration: per (e1 class, e2 class) and orientation
// the median and the largest radial error over its views; returns whether the targets
// (median <= 3 % in every cell, no view above 10 %) hold. With `verbose`, every view.
bool ReportRange(const char* name, const std::vector<View>& views,
                 const std::vector<Sample>& samples, bool verbose) {
  std::printf(
      "\nExponent range, %s: radial error median / max %% per class (rows e1, columns e2)\n", name);
  bool met = true;
  double worst = 0.0;
  int fail = 0, cells_met = 0;
  std::vector<double> all, cpu;
  for (int lying = 0; lying < 2; ++lying) {
    std::printf("%-8s %-11s", lying ? "lying" : "upright", "e1 \\ e2");
    for (int c2 = 0; c2 < kExponentClassCount; ++c2)
      std::printf("    [%.1f, %.1f%c", kExponentClasses[c2][0], kExponentClasses[c2][1],
                  c2 + 1 == kExponentClassCount ? ']' : ')');
    std::printf("\n");
    for (int c1 = 0; c1 < kExponentClassCount; ++c1) {
      std::printf("%-8s [%.1f, %.1f%c  ", "", kExponentClasses[c1][0], kExponentClasses[c1][1],
                  c1 + 1 == kExponentClassCount ? ']' : ')');
      for (int c2 = 0; c2 < kExponentClassCount; ++c2) {
        std::vector<double> e;
        for (std::size_t i = 0; i < views.size(); ++i) {
          const View& v = views[i];
          if (v.e1_class != c1 || v.e2_class != c2 || v.lying != (lying == 1)) continue;
          const Sample& s = samples[i];
          const double r = s.ok && s.finite ? s.radial : 1.0;  // a failed fit counts as 100 %
          if (!(s.ok && s.finite)) ++fail;
          e.push_back(r);
          all.push_back(r);
          cpu.push_back(s.cpu_ms);
          worst = std::max(worst, r);
        }
        const double med = Median(e), mx = *std::max_element(e.begin(), e.end());
        if (!(med <= 0.03) || !(mx <= 0.10)) {
          met = false;
        } else {
          ++cells_met;
        }
        std::printf("  %5.2f / %5.1f", 100 * med, 100 * mx);
      }
      std::printf("\n");
    }
  }
  // Marginals: per class of one exponent, over every class of the other and both orientations.
  for (int which = 0; which < 2; ++which) {
    std::printf("per %s class:", which == 0 ? "e1" : "e2");
    for (int c = 0; c < kExponentClassCount; ++c) {
      std::vector<double> e;
      for (std::size_t i = 0; i < views.size(); ++i) {
        const View& v = views[i];
        if ((which == 0 ? v.e1_class : v.e2_class) != c) continue;
        const Sample& s = samples[i];
        e.push_back(s.ok && s.finite ? s.radial : 1.0);
      }
      std::printf("  [%.1f, %.1f%c %.2f / %.1f %%", kExponentClasses[c][0], kExponentClasses[c][1],
                  c + 1 == kExponentClassCount ? ']' : ')', 100 * Median(e),
                  100 * *std::max_element(e.begin(), e.end()));
    }
    std::printf("\n");
  }
  const auto over = std::count_if(all.begin(), all.end(), [](double r) { return r > 0.10; });
  std::printf(
      "all %zu views: median %.2f %%, worst %.1f %%, %ld over 10 %%, %d failed; cells meeting "
      "both targets %d of %d; thread CPU per fit median %.3f ms, max %.3f ms; targets (median "
      "<= 3 %% per class, no view > 10 %%): %s\n",
      all.size(), 100 * Median(all), 100 * worst, static_cast<long>(over), fail, cells_met,
      2 * kExponentClassCount * kExponentClassCount, Median(cpu),
      *std::max_element(cpu.begin(), cpu.end()), met ? "MET" : "NOT MET");
  if (verbose) {
    for (std::size_t i = 0; i < views.size(); ++i) {
      const View& v = views[i];
      const Sample& s = samples[i];
      const SuperquadricShape& g = v.truth_C.shape;
      std::printf(
          "  view %3zu %s d%d truth a %5.1f %5.1f %5.1f e %.2f %.2f | fit a %5.1f %5.1f %5.1f e "
          "%.2f %.2f | err %5.2f %% misfit %.3f %s it %d starts %d cpu %.2f ms\n",
          i, v.lying ? "lying  " : "upright", v.distance, 1e3 * g.a.x(), 1e3 * g.a.y(),
          1e3 * g.a.z(), g.e1, g.e2, 1e3 * s.shape.a.x(), 1e3 * s.shape.a.y(), 1e3 * s.shape.a.z(),
          s.shape.e1, s.shape.e2, 100 * s.radial, s.misfit, s.solve, s.iterations, s.starts,
          s.cpu_ms);
    }
  }
  return met;
}

// Clutter: the whole pipeline on seeded scenes; returns {objects fitted, failures, non-finite}.
void RunClutter(const FitOptions& fit_options, int scenes) {
  const sqgrasp::Config config;
  Pipeline pipeline(config.pipeline);
  FrameResult result = pipeline.MakeResult();
  SceneRenderer renderer(8);
  SensorFrame frame(config.pipeline.camera.intrinsics, 8);
  SuperquadricFitter fitter(fit_options, config.pipeline.capacities.max_points_per_object);
  fitter.SetViewpoint(Eigen::Vector3d::Zero());  // the pipeline's clouds are in the camera frame
  int objects = 0, failed = 0, nonfinite = 0;
  std::vector<double> times, radial;
  for (int k = 0; k < scenes; ++k) {
    SceneOptions so;
    so.objects = 5;
    Scene scene;
    CameraPose cam;
    cam.distance = 0.7 + 0.05 * (k % 8);
    if (!MakeScene(so, cam, 500u + static_cast<std::uint64_t>(k), &scene).ok()) continue;
    if (!renderer.Render(scene, SensorOptions{}, 900u + static_cast<std::uint64_t>(k), &frame).ok())
      continue;
    if (!pipeline.ProcessFrame(frame.cloud, &result).ok()) continue;
    for (int i = 0; i < result.object_count; ++i) {
      const DetectedObject& o = result.objects[static_cast<std::size_t>(i)];
      if (!o.status.ok()) continue;
      ++objects;
      FitResult fit;
      const auto t0 = std::chrono::steady_clock::now();
      const Status st = fitter.Fit(o.cloud.points.data(), o.cloud.total, o.pose.X_CO, &fit,
                                   &result.plane.plane, o.cloud.visible);
      times.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!st.ok()) ++failed;
      const bool finite = fit.sq.shape.a.allFinite() && std::isfinite(fit.sq.shape.e1) &&
                          std::isfinite(fit.sq.shape.e2) && fit.sq.X_FS.matrix().allFinite() &&
                          std::isfinite(fit.cost) && std::isfinite(fit.rms_residual);
      if (!finite) ++nonfinite;
    }
  }
  std::printf(
      "\nClutter (sqgrasp Pipeline on %d seeded 5-object scenes, all kinds incl. cones, mugs,\n"
      "bananas, screwdrivers; default fit): %d objects fitted, %d failed with a status, "
      "%d non-finite; fit time median %.3f ms, max %.3f ms\n",
      scenes, objects, failed, nonfinite, Median(times),
      times.empty() ? 0.0 : *std::max_element(times.begin(), times.end()));
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) {
  using namespace sqgrasp;
  int clutter_scenes = 20;
  bool verbose = false;  // --verbose: every exponent-range view
  bool quick = false;    // --quick: the default and the two comparison rows only, no clutter
  // --without DEFECT renders the views without one of the synthetic Kinect's defects: what
  // each costs the fit (the clutter scenes keep them all).
  SensorOptions sensor;
  std::string without;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const std::string next = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--verbose") {
      verbose = true;
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--clutter-scenes" && i + 1 < argc && ParseWhole(argv[i + 1], 0) >= 0) {
      clutter_scenes = static_cast<int>(ParseWhole(argv[++i], 0));
    } else if (a == "--without" && (next == "lateral" || next == "noise" || next == "quantize" ||
                                    next == "grazing" || next == "shadow")) {
      ++i;
      without += " " + next;
      if (next == "lateral") sensor.lateral_noise = false;
      if (next == "noise") sensor.disparity_noise = false;
      if (next == "quantize") sensor.quantize = false;
      if (next == "grazing") sensor.grazing_dropout = false;
      if (next == "shadow") sensor.projector_shadow = false;
    } else {
      std::fprintf(stderr,
                   "usage: bench_fit [--clutter-scenes N] [--verbose] [--quick] "
                   "[--without lateral|noise|quantize|grazing|shadow]...\n");
      return 2;
    }
  }
  const std::vector<View> views = RenderViews(sensor);
  const std::vector<View> range_views = RenderRangeViews(sensor);

  // The default row is the shipped configuration (config/sqgrasp.yaml = Config{}).
  const sqgrasp::Config shipped;
  const FitOptions base = shipped.pipeline.fit;
  const CentreMethod centre = shipped.pipeline.pose.centre;
  const MirrorMethod mirror = shipped.pipeline.mirror.method;
  const CentreMethod other_centre =
      centre == CentreMethod::kPaper ? CentreMethod::kFootprint : CentreMethod::kPaper;
  const MirrorMethod other_mirror =
      mirror == MirrorMethod::kHalfTurn ? MirrorMethod::kPointReflection : MirrorMethod::kHalfTurn;
  std::vector<Variant> configs;
  configs.push_back({"default", base, centre, mirror});
  // The refinement's plausibility limits before the exponent range (issue 5's 0.35, 0.2):
  // the comparison the exponent range is reported against, in the same run.
  FitOptions issue5 = base;
  issue5.refine_max_shift = 0.35;
  issue5.refine_max_axis_change = 0.2;
  configs.push_back({"refine limits 0.35 / 0.2 (before)", issue5, centre, mirror});
  // The fitter without the orientation hypotheses (on by default since they give way to the
  // free-space evidence), the exponent range's comparison, same run.
  FitOptions with_hypotheses = base;
  with_hypotheses.orientation_hypotheses = true;
  FitOptions no_hypotheses = base;
  no_hypotheses.orientation_hypotheses = false;
  configs.push_back({"no orientation hypotheses (fit.orientation_hypotheses: false)", no_hypotheses,
                     centre, mirror});
  // The free-space evidence off (fit.refine_coverage: false): the fitter before it.
  FitOptions no_coverage = base;
  no_coverage.refine_coverage = false;
  configs.push_back(
      {"no coverage check (fit.refine_coverage: false)", no_coverage, centre, mirror});
  configs.push_back(
      {other_centre == CentreMethod::kPaper ? "paper centre (mean of visible)" : "footprint centre",
       base, other_centre, mirror});
  configs.push_back(
      {other_mirror == MirrorMethod::kPointReflection ? "point reflection (paper)" : "half turn",
       base, centre, other_mirror});
  configs.push_back({"other centre + other mirror", base, other_centre, other_mirror});
  configs.push_back({"TRUE pose (diagnostic)", base, centre, mirror, true});
  {
    FitOptions o = base;
    o.refine_visible = !base.refine_visible;
    configs.push_back(
        {base.refine_visible ? "no visible refinement" : "visible refinement", o, centre, mirror});
    for (double wm : {0.1, 0.3}) {
      o = base;
      o.refine_mirrored_weight = wm;
      configs.push_back({wm == 0.1 ? "refine, mirrored weight 0.1" : "refine, mirrored weight 0.3",
                         o, centre, mirror});
    }
  }
  {
    FitOptions o = base;
    o.support_weight = 0.0;
    configs.push_back({"no support-plane contact", o, centre, mirror});
  }
  {
    FitOptions o = base;
    o.mode = FitMode::kShapeYaw;
    configs.push_back({"visible only, mode b", o, centre, MirrorMethod::kNone});
    o.exponent_starts = 4;
    configs.push_back({"visible only, mode b, 4 starts", o, centre, MirrorMethod::kNone});
    o.mode = FitMode::kFull;
    configs.push_back({"visible only, mode c, 4 starts", o, centre, MirrorMethod::kNone});
  }
  {
    FitOptions o = base;
    o.mode = FitMode::kShape;
    configs.push_back({"mode a (5, pose fixed)", o, centre, mirror});
    o = base;
    o.mode = FitMode::kShapeYaw;
    configs.push_back({"mode b (9: + position, yaw)", o, centre, mirror});
    o = base;
    o.mode = FitMode::kFull;
    configs.push_back({"mode c (11)", o, centre, mirror});
    o = base;
    o.loss = FitLoss::kNone;
    configs.push_back({"no robust loss", o, centre, mirror});
    o = base;
    o.loss = FitLoss::kHuber;
    configs.push_back({"Huber loss", o, centre, mirror});
    o = base;
    o.loss = FitLoss::kCauchy;
    configs.push_back({"Cauchy loss", o, centre, mirror});
    for (FitResidual r : {FitResidual::kRadial, FitResidual::kAuthors, FitResidual::kSolina}) {
      if (r == base.residual) continue;
      o = base;
      o.residual = r;
      configs.push_back({r == FitResidual::kRadial    ? "radial residual"
                         : r == FitResidual::kAuthors ? "authors' residual"
                                                      : "Solina residual",
                         o, centre, mirror});
    }
    o = base;
    o.refine_round = !base.refine_round;
    configs.push_back(
        {base.refine_round ? "no round refinement" : "round refinement", o, centre, mirror});
    o = base;
    o.diamond_check = !base.diamond_check;
    configs.push_back(
        {base.diamond_check ? "no diamond check" : "diamond check", o, centre, mirror});
    o = base;
    o.init = FitInit::kCovariance;
    configs.push_back({"covariance init (paper)", o, centre, mirror});
    o = base;
    o.exponent_starts = 2;
    configs.push_back({"2 exponent starts", o, centre, mirror});
    o.start_iterations = o.max_iterations;
    configs.push_back({"2 exponent starts, each to the end", o, centre, mirror});
    o.start_iterations = 5;
    configs.push_back({"2 exponent starts, 5 it each", o, centre, mirror});
    o = base;
    o.exponent_starts = 4;
    configs.push_back({"4 exponent starts", o, centre, mirror});
    o = base;
    o.exponent_starts = 4;
    o.axis_permutations = 3;
    configs.push_back({"12 starts", o, centre, mirror});
    o = base;
    o.switching = !base.switching;
    configs.push_back({base.switching ? "no switching" : "EMS switching", o, centre, mirror});
    o = base;
    o.cost_tolerance = 1e-9;
    o.step_tolerance = 1e-8;
    o.max_iterations = 100;
    configs.push_back({"tight stopping (1e-9, 100 it)", o, centre, mirror});
    o = base;
    o.coarse_points = 0;
    configs.push_back({"fine only (coarse_points 0)", o, centre, mirror});
    o = base;
    o.cost_tolerance = 1e-4;
    configs.push_back({"cost tolerance 1e-4", o, centre, mirror});
    o = base;
    o.cost_tolerance = 1e-5;
    configs.push_back({"cost tolerance 1e-5 (before)", o, centre, mirror});
    o = base;
    o.max_iterations = 20;
    configs.push_back({"20 iterations", o, centre, mirror});
    o = base;
    o.refine_iterations = 8;
    configs.push_back({"8 refinement iterations", o, centre, mirror});
    o = base;
    o.point_budget = 300;
    configs.push_back({"300 points", o, centre, mirror});
    o = base;
    o.coarse_points = 50;
    configs.push_back({"coarse 50 points", o, centre, mirror});
    o = with_hypotheses;
    o.hypothesis_completed_misfit = base.hypothesis_misfit;
    configs.push_back({"hypotheses only above misfit 0.12", o, centre, mirror});
    o = with_hypotheses;
    o.hypothesis_iterations = base.max_iterations;
    configs.push_back({"hypotheses to max_iterations", o, centre, mirror});
    o = with_hypotheses;
    o.hypothesis_misfit = 0.5 * base.hypothesis_misfit;
    configs.push_back({"hypothesis misfit / 2", o, centre, mirror});
    o = with_hypotheses;
    o.hypothesis_misfit = 2.0 * base.hypothesis_misfit;
    configs.push_back({"hypothesis misfit x 2", o, centre, mirror});
    o = base;
    o.point_budget = 200;
    configs.push_back({"200 points", o, centre, mirror});
    o = base;
    o.point_budget = 1500;
    configs.push_back({"1500 points", o, centre, mirror});
    o = base;
    o.mode = FitMode::kShape;
    o.exponent_starts = 1;
    o.switching = false;
    o.loss = FitLoss::kNone;
    o.init = FitInit::kCovariance;
    configs.push_back({"paper (a, cov, 1 start, reflect)", o, CentreMethod::kPaper,
                       MirrorMethod::kPointReflection});
  }

  // Configurations also run on the exponent range (summary lines), by name.
  std::vector<Variant> range_configs{configs[2], configs[1], configs[3]};
  if (const char* names = std::getenv("BENCH_FIT_RANGE")) {
    for (const Variant& c : configs)
      if (std::strstr(names, c.name) != nullptr) range_configs.push_back(c);
  }
  if (quick) configs.resize(4);
  // BENCH_FIT_ONLY="name;name": the default, the two comparison rows and the named ones.
  if (const char* names = std::getenv("BENCH_FIT_ONLY")) {
    std::vector<Variant> kept{configs[0], configs[1], configs[2], configs[3]};
    for (std::size_t c = 4; c < configs.size(); ++c)
      if (std::strstr(names, configs[c].name) != nullptr) kept.push_back(configs[c]);
    configs = kept;
  }
  std::printf(
      "bench_fit: %d kinds x %d poses x %d distances = %zu views, synthetic Kinect v1%s%s\n",
      kKindCount, kPoses, kDistanceCount, views.size(), without.empty() ? "" : " without",
      without.c_str());
  std::printf(
      "default: centre %s, mirror %s, mode %s, residual %s, loss %s (scale %.3f), "
      "%d points, %d x %d starts, switching %s, diamond check %s, round refinement %s, "
      "<= %d iterations\n\n",
      ToString(centre), ToString(mirror), ToString(base.mode), ToString(base.residual),
      ToString(base.loss), base.loss_scale, base.point_budget, base.exponent_starts,
      base.axis_permutations, base.switching ? "on" : "off", base.diamond_check ? "on" : "off",
      base.refine_round ? "on" : "off", base.max_iterations);

  std::vector<std::vector<Sample>> all;
  for (std::size_t c = 0; c < configs.size(); ++c)
    all.push_back(RunConfig(configs[c], views, c == 0));

  // Table II, default configuration.
  const std::vector<Sample>& d = all[0];
  std::printf("Table II (default configuration; mean over 5 poses)\n");
  std::printf("%-13s %-32s %-32s %6s %6s %6s %8s %7s %7s %5s %6s\n", "object",
              "truth a1 a2 a3 (mm) e1 e2", "fit @0.9 m a1 a2 a3 (mm) e1 e2", "err.6", "err.9",
              "err1.2", "chamf.9", "t med", "t max", "iter", "starts");
  for (int k = 0; k < kKindCount; ++k) {
    std::vector<double> err[3], ch, t;
    std::vector<double> it, st;
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    double e1 = 0.0, e2 = 0.0;
    int na = 0;
    for (std::size_t i = 0; i < views.size(); ++i) {
      if (views[i].kind != k) continue;
      const Sample& s = d[i];
      err[views[i].distance].push_back(s.radial);
      t.push_back(s.time_ms);
      it.push_back(s.iterations);
      st.push_back(s.starts);
      if (views[i].distance == 1) {
        ch.push_back(s.chamfer);
        a += s.shape.a;
        e1 += s.shape.e1;
        e2 += s.shape.e2;
        ++na;
      }
    }
    a /= na;
    const SuperquadricShape& g = kKinds[k].shape;
    char truth[64], fit[64];
    std::snprintf(truth, sizeof truth, "%5.1f %5.1f %5.1f  %4.2f %4.2f", 1e3 * g.a.x(),
                  1e3 * g.a.y(), 1e3 * g.a.z(), g.e1, g.e2);
    std::snprintf(fit, sizeof fit, "%5.1f %5.1f %5.1f  %4.2f %4.2f", 1e3 * a.x(), 1e3 * a.y(),
                  1e3 * a.z(), e1 / na, e2 / na);
    std::printf("%-13s %-32s %-32s %5.2f%% %5.2f%% %5.2f%% %6.2fmm %5.3fms %5.3fms %5.1f %6.1f\n",
                kKinds[k].name, truth, fit, 100 * Mean(err[0]), 100 * Mean(err[1]),
                100 * Mean(err[2]), 1e3 * Mean(ch), Median(t),
                *std::max_element(t.begin(), t.end()), Mean(it), Mean(st));
  }
  std::printf("(paper, Table II: 5.23 to 9.2 %% radial error, 0.535 to 0.95 s per object)\n\n");

  std::printf("Ablations: mean radial error %% at 0.9 m per object, all distances, fit time\n");
  int name_width = 34;  // the longest configuration name
  for (const Variant& c : configs)
    name_width = std::max(name_width, static_cast<int>(std::strlen(c.name)));
  std::printf("%-*s", name_width, "configuration");
  for (const Kind& k : kKinds) std::printf(" %9.9s", k.name);
  std::printf(" %8s %8s %8s %8s %8s %5s %7s\n", "all", "worst", "t med", "t max", "cpu med", "fail",
              "c.err");
  for (std::size_t c = 0; c < configs.size(); ++c) {
    std::printf("%-*s", name_width, configs[c].name);
    for (int k = 0; k < kKindCount; ++k) {
      std::vector<double> e;
      for (std::size_t i = 0; i < views.size(); ++i)
        if (views[i].kind == k && views[i].distance == 1 && std::isfinite(all[c][i].radial))
          e.push_back(all[c][i].radial);
      std::printf(" %8.2f%%", 100 * Mean(e));
    }
    std::vector<double> e, t, cpu;
    double worst = 0.0;
    int fail = 0;
    std::vector<double> ce;
    for (const Sample& s : all[c]) {
      ce.push_back(s.centre_error);
      if (!s.ok || !s.finite) {
        ++fail;
        continue;
      }
      e.push_back(s.radial);
      worst = std::max(worst, s.radial);
      t.push_back(s.time_ms);
      cpu.push_back(s.cpu_ms);
    }
    std::printf(" %7.2f%% %7.2f%% %6.3fms %6.3fms %6.3fms %5d %5.1fmm\n", 100 * Mean(e),
                100 * worst, Median(t), t.empty() ? 0.0 : *std::max_element(t.begin(), t.end()),
                Median(cpu), fail, 1e3 * Mean(ce));
  }

  // Targets at the default configuration.
  bool met = true;
  std::vector<double> t, cpu;
  int nonfinite = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    t.push_back(d[i].time_ms);
    cpu.push_back(d[i].cpu_ms);
    if (!d[i].finite) ++nonfinite;
  }
  std::printf(
      "\nDefault fit time over all %zu views: wall median %.3f ms, max %.3f ms; thread CPU "
      "median %.3f ms, max %.3f ms\n",
      views.size(), Median(t), *std::max_element(t.begin(), t.end()), Median(cpu),
      *std::max_element(cpu.begin(), cpu.end()));
  for (int k = 0; k < kKindCount; ++k) {
    std::vector<double> e;
    for (std::size_t i = 0; i < views.size(); ++i)
      if (views[i].kind == k && views[i].distance == 1) e.push_back(d[i].radial);
    if (!(Mean(e) <= 0.03)) met = false;
  }
  if (!(Median(t) <= 1.0) || nonfinite > 0) met = false;
  const std::vector<Sample> range_default = RunConfig(configs[0], range_views, false);
  const bool range_met = ReportRange("default", range_views, range_default, verbose);
  for (const Variant& c : range_configs)
    ReportRange(c.name, range_views, RunConfig(c, range_views, false), false);
  if (!quick) RunClutter(base, clutter_scenes);
  std::printf(
      "\nTargets (default configuration): radial error <= 3 %% for every kind at 0.9 m, "
      "median fit <= 1 ms, no NaN: %s\n",
      met ? "MET" : "NOT MET");
  std::printf("Targets (exponent range): %s\n", range_met ? "MET" : "NOT MET");
  return 0;
}
