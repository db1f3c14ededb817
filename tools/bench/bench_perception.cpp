// bench_perception: the perception front end against the synthetic Kinect's ground truth.
//
// Renders N cluttered tables (2-10 objects of every kind, camera 0.6-1.5 m away at 30-90
// degrees of elevation, Kinect v1 defects on), runs the Pipeline on each 640x480 frame and
// prints: the support-plane normal error, per-object IoU against the ground-truth labels
// (objects with >= 200 visible pixels), over- and under-segmentation counts, centre and yaw
// errors per object kind for both centre methods (paper: mean of the visible points;
// footprint: min-area rectangle centre at half height), and per-stage timing medians.
// Objects that touch another with a flush, coplanar face (no depth or normal cue at all)
// are reported separately and left out of the IoU target. Not a test: run it by hand.
//
//   bench_perception [--scenes N] [--seed S] [--extrinsics] [--sensor calibrated|uncalibrated]
//                    [--set KEY VALUE]...
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

using bench::Median;

constexpr int kMinVisible = 200;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

struct KindStats {
  std::vector<double> centre_paper_mm, centre_footprint_mm, yaw_deg, height_mm;
  int objects{0};
  int matched{0};  // IoU >= 0.5: pose errors measured
  int iou_ok{0};   // IoU >= 0.8
};

// Exact point of pixel i from the renderer's noise-free depth.
Eigen::Vector3d TruePoint(const SensorFrame& f, int i) {
  const int W = f.intrinsics.width;
  return f.intrinsics.Unproject(i % W, i / W, f.true_depth[i]);
}

// Objects touching another along a flush, coplanar face: >= 10 depth-continuous border
// pixel pairs on the exact geometry, most of them flat across the border (the points two
// pixels either side lie on one line to within 1 mm).
void FlushObjects(const SensorFrame& f, std::vector<char>* flush) {
  const int W = f.intrinsics.width, H = f.intrinsics.height;
  const int n = f.object_count;
  std::vector<int> border(static_cast<std::size_t>(n) * n, 0), flat(border.size(), 0);
  auto label = [&](int u, int v) { return f.labels[static_cast<std::size_t>(v) * W + u]; };
  for (int v = 2; v < H - 2; ++v) {
    for (int u = 2; u < W - 2; ++u) {
      const int a = label(u, v);
      if (a == 0 || !std::isfinite(f.true_depth[v * W + u])) continue;
      for (int dir = 0; dir < 2; ++dir) {
        const int du = dir == 0 ? 1 : 0, dv = 1 - du;
        const int b = label(u + du, v + dv);
        if (b == 0 || b == a) continue;
        const int ip = v * W + u, iq = (v + dv) * W + u + du;
        const int ia = (v - 2 * dv) * W + u - 2 * du, ib = (v + 3 * dv) * W + u + 3 * du;
        if (!std::isfinite(f.true_depth[iq]) || !std::isfinite(f.true_depth[ia]) ||
            !std::isfinite(f.true_depth[ib]) || label(u - 2 * du, v - 2 * dv) != a ||
            label(u + 3 * du, v + 3 * dv) != b) {
          continue;
        }
        const Eigen::Vector3d p = TruePoint(f, ip), q = TruePoint(f, iq);
        if ((p - q).norm() > 0.01) continue;  // not touching here
        const Eigen::Vector3d pa = TruePoint(f, ia), pb = TruePoint(f, ib);
        const Eigen::Vector3d line = (pb - pa).normalized();
        const double dp = ((p - pa) - (p - pa).dot(line) * line).norm();
        const double dq = ((q - pa) - (q - pa).dot(line) * line).norm();
        const int k = (a - 1) * n + (b - 1);
        const int k2 = (b - 1) * n + (a - 1);
        ++border[k], ++border[k2];
        if (dp < 0.001 && dq < 0.001) ++flat[k], ++flat[k2];
      }
    }
  }
  flush->assign(n, 0);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const int k = a * n + b;
      if (border[k] >= 10 && flat[k] * 2 >= border[k]) (*flush)[a] = 1;
    }
  }
}

// Touching objects: >= 5 border pixel pairs whose exact points are within 1 cm.
void TouchingObjects(const SensorFrame& f, std::vector<char>* touching) {
  const int W = f.intrinsics.width, H = f.intrinsics.height;
  const int n = f.object_count;
  std::vector<int> count(n, 0);
  for (int v = 0; v + 1 < H; ++v) {
    for (int u = 0; u + 1 < W; ++u) {
      const int i = v * W + u;
      const int a = f.labels[i];
      if (a == 0 || !std::isfinite(f.true_depth[i])) continue;
      for (int j : {i + 1, i + W}) {
        const int b = f.labels[j];
        if (b == 0 || b == a || !std::isfinite(f.true_depth[j])) continue;
        if ((TruePoint(f, i) - TruePoint(f, j)).norm() < 0.01) ++count[a - 1], ++count[b - 1];
      }
    }
  }
  touching->assign(n, 0);
  for (int k = 0; k < n; ++k) (*touching)[k] = count[k] >= 5;
}

int Run(int argc, char** argv) {
  int scenes = 200;
  std::uint64_t seed = 1;
  bool extrinsics = false;
  bool uncalibrated = false;
  std::vector<std::pair<std::string, double>> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scenes" && i + 1 < argc) {
      scenes = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--extrinsics") {
      extrinsics = true;
    } else if (a == "--sensor" && i + 1 < argc &&
               (std::strcmp(argv[i + 1], "calibrated") == 0 ||
                std::strcmp(argv[i + 1], "uncalibrated") == 0)) {
      uncalibrated = std::strcmp(argv[++i], "uncalibrated") == 0;
    } else if (a == "--set" && i + 2 < argc) {
      // Experiments: --set segment.concavity_tolerance_deg 20 (a few numeric options).
      overrides.emplace_back(argv[i + 1], std::atof(argv[i + 2]));
      i += 2;
    } else {
      std::fprintf(stderr,
                   "usage: bench_perception [--scenes N] [--seed S] [--extrinsics] "
                   "[--sensor calibrated|uncalibrated] [--set KEY VALUE]...\n");
      return a == "--help" ? 0 : 2;
    }
  }

  Config config;
  config.pipeline.camera.has_extrinsics = extrinsics;
  for (const auto& [key, value] : overrides) {
    if (key == "segment.concavity_tolerance_deg") {
      config.pipeline.segment.concavity_tolerance_deg = value;
    } else if (key == "segment.convexity_offset_px") {
      config.pipeline.segment.convexity_offset_px = static_cast<int>(value);
    } else if (key == "segment.merge_part_fraction") {
      config.pipeline.segment.merge_part_fraction = value;
    } else if (key == "segment.max_depth_step") {
      config.pipeline.segment.max_depth_step = value;
    } else if (key == "segment.max_normal_angle_deg") {
      config.pipeline.segment.max_normal_angle_deg = value;
    } else if (key == "segment.min_region_pixels") {
      config.pipeline.segment.min_region_pixels = static_cast<int>(value);
    } else if (key == "workspace.min_height") {
      config.pipeline.workspace.min_height = value;
    } else if (key == "workspace.base_height") {
      config.pipeline.workspace.base_height = value;
    } else if (key == "segment.thin_part_width") {
      config.pipeline.segment.thin_part_width = value;
    } else if (key == "segment.thin_min_border_px") {
      config.pipeline.segment.thin_min_border_px = static_cast<int>(value);
    } else if (key == "segment.touching_share") {
      config.pipeline.segment.touching_share = value;
    } else if (key == "segment.min_low_part_pixels") {
      config.pipeline.segment.min_low_part_pixels = static_cast<int>(value);
    } else if (key == "segment.round_min_arc_deg") {
      config.pipeline.segment.round_min_arc_deg = value;
    } else if (key == "segment.round_min_on_fraction") {
      config.pipeline.segment.round_min_on_fraction = value;
    } else if (key == "segment.low_part_margin") {
      config.pipeline.segment.low_part_margin = value;
    } else if (key == "segment.contained_share") {
      config.pipeline.segment.contained_share = value;
    } else if (key == "segment.merge_gap") {
      config.pipeline.segment.merge_gap = value;
    } else if (key == "segment.colour_edge") {
      config.pipeline.segment.colour_edge = value;
    } else if (key == "normals.smoothing_radius") {
      config.pipeline.normals.smoothing_radius = static_cast<int>(value);
    } else if (key == "normals.tangent_offset") {
      config.pipeline.normals.tangent_offset = static_cast<int>(value);
    } else {
      std::fprintf(stderr, "bench_perception: --set does not know %s\n", key.c_str());
      return 2;
    }
    std::printf("override %s = %g\n", key.c_str(), value);
  }
  Pipeline pipeline(config.pipeline);
  FrameResult frame = pipeline.MakeResult();
  SceneRenderer renderer(32);
  SensorFrame sensor(Intrinsics::KinectV1Depth(), 32);
  const SensorOptions sensor_options =
      uncalibrated ? SensorOptions::KinectV1Uncalibrated() : SensorOptions{};
  std::printf("sensor: %s\n", uncalibrated ? "uncalibrated (before bench_sensor)"
                                           : "calibrated against real frames (default)");

  std::vector<double> plane_err_deg;
  std::vector<double> t_plane, t_normals, t_segment, t_outliers, t_pose, t_mirror, t_fit, t_total;
  std::vector<double> iou_all;
  int eligible = 0, eligible_ok = 0, flush_objects = 0, flush_ok = 0, touching_objects = 0,
      touching_ok = 0, over = 0, under = 0, missed = 0, scenes_run = 0, plane_fail = 0,
      objects_total = 0;
  std::array<KindStats, kObjectKindCount> kinds{};

  for (int s = 0; s < scenes; ++s) {
    SplitMix64 rng(seed * 1000003ull + static_cast<std::uint64_t>(s));
    SceneOptions so;
    so.objects = 2 + rng.UniformInt(9);
    CameraPose pose;
    pose.distance = rng.Uniform(0.6, 1.5);
    pose.elevation_deg = rng.Uniform(30.0, 90.0);
    pose.yaw_deg = rng.Uniform(0.0, 360.0);
    Scene scene;
    Status st = MakeScene(so, pose, rng.Next(), &scene);
    while (!st.ok() && so.objects > 2) {  // crowded: fewer objects
      --so.objects;
      st = MakeScene(so, pose, rng.Next(), &scene);
    }
    if (!st.ok()) continue;
    if (!renderer.Render(scene, sensor_options, rng.Next(), &sensor).ok()) continue;
    ++scenes_run;
    if (extrinsics) {
      // The pipeline is rebuilt only when the camera changes; cheap next to rendering.
      config.pipeline.camera.X_WC = scene.X_WC;
      pipeline = Pipeline(config.pipeline);
    }
    const Status ps = pipeline.ProcessFrame(sensor.cloud, &frame);
    (void)ps;
    const StageTiming& t = frame.timing;
    t_plane.push_back(t.plane_ms), t_normals.push_back(t.normals_ms),
        t_segment.push_back(t.segment_ms), t_outliers.push_back(t.outliers_ms),
        t_pose.push_back(t.pose_ms), t_mirror.push_back(t.mirror_ms), t_fit.push_back(t.fit_ms),
        t_total.push_back(t.total_ms);
    const Plane truth = scene.TablePlaneInCamera();
    if (!frame.plane.found) {
      ++plane_fail;
      plane_err_deg.push_back(180.0);
      continue;
    }
    plane_err_deg.push_back(AngleBetween(frame.plane.plane.n, truth.n) * 180.0 / kPi);

    const int n_gt = sensor.object_count;
    const int n_pred = frame.object_count;
    const int N = static_cast<int>(sensor.cloud.size());
    // Contingency table: pixels with a depth reading, GT label x predicted object.
    std::vector<int> table(static_cast<std::size_t>(n_gt + 1) * (n_pred + 1), 0);
    for (int i = 0; i < N; ++i) {
      if (!IsFinite(sensor.cloud[i])) continue;
      const int g = sensor.labels[i];
      const int p = frame.segment.labels ? frame.segment.labels[i] + 1 : 0;
      ++table[static_cast<std::size_t>(g) * (n_pred + 1) + p];
    }
    auto cell = [&](int g, int p) { return table[static_cast<std::size_t>(g) * (n_pred + 1) + p]; };
    std::vector<int> gt_size(n_gt + 1, 0), pred_size(n_pred + 1, 0);
    for (int g = 0; g <= n_gt; ++g)
      for (int p = 0; p <= n_pred; ++p) gt_size[g] += cell(g, p), pred_size[p] += cell(g, p);
    for (int p = 1; p <= n_pred; ++p) {  // under-segmentation: one segment, several objects
      int big = 0;
      for (int g = 1; g <= n_gt; ++g) big += gt_size[g] > 0 && cell(g, p) >= 0.15 * gt_size[g];
      under += big >= 2;
    }
    std::vector<char> flush, touching;
    FlushObjects(sensor, &flush);
    TouchingObjects(sensor, &touching);
    for (int g = 1; g <= n_gt; ++g) {
      const int k = g - 1;
      if (sensor.visible_pixels[k] < kMinVisible) continue;
      ++objects_total;
      int best_p = 0;
      double best_iou = 0.0;
      int parts = 0;
      for (int p = 1; p <= n_pred; ++p) {
        const int inter = cell(g, p);
        parts += inter >= 0.15 * gt_size[g];
        const double iou = static_cast<double>(inter) / (gt_size[g] + pred_size[p] - inter);
        if (iou > best_iou) best_iou = iou, best_p = p;
      }
      over += parts >= 2;
      missed += best_p == 0;
      const bool ok = best_iou >= 0.8;
      if (flush[k]) {
        ++flush_objects;
        flush_ok += ok;
      } else {
        ++eligible;
        eligible_ok += ok;
        iou_all.push_back(best_iou);
      }
      if (touching[k]) {
        ++touching_objects;
        touching_ok += ok;
      }
      // Pose errors against the true bounding box centre and axes, for matched objects.
      KindStats& ks = kinds[static_cast<int>(scene.objects[k].kind)];
      ++ks.objects;
      ks.iou_ok += ok;
      if (best_iou < 0.5) continue;
      ++ks.matched;
      const DetectedObject& o = frame.objects[best_p - 1];
      if (!o.status.ok()) continue;
      const Aabb box = BoundingBox(scene.objects[k].shape);
      const RigidTransform X_CO = scene.X_CO(k);
      const Eigen::Vector3d c_C = X_CO * box.center;
      ks.centre_paper_mm.push_back(1000.0 * (o.pose.centre_paper_C - c_C).norm());
      ks.centre_footprint_mm.push_back(1000.0 * (o.pose.centre_footprint_C - c_C).norm());
      ks.height_mm.push_back(1000.0 * std::abs(o.pose.extent.z() - 2.0 * box.half_extents.z()));
      // Yaw only where the footprint has a long side (ratio > 1.2).
      const double hx = box.half_extents.x(), hy = box.half_extents.y();
      if (std::max(hx, hy) > 1.2 * std::min(hx, hy)) {
        const Eigen::Vector3d long_C = X_CO.linear().col(hx >= hy ? 0 : 1);
        const Eigen::Vector3d x_C = o.pose.X_CO.linear().col(0);
        // Angle between the axes as lines (a rectangle's x is defined up to sign).
        double ang = std::acos(std::min(1.0, std::abs(long_C.dot(x_C)))) * 180.0 / kPi;
        ks.yaw_deg.push_back(ang);
      }
    }
  }

  std::printf("bench_perception: %d scenes (seed %llu), 640x480, %s\n", scenes_run,
              static_cast<unsigned long long>(seed),
              extrinsics ? "with extrinsics (world up)" : "no extrinsics (camera-frame prior)");
  int plane_within = 0;
  for (double e : plane_err_deg) plane_within += e <= 1.0;
  std::printf(
      "plane: normal error median %.3f deg, max %.3f deg; within 1 deg in %d/%d scenes "
      "(%d without a plane)\n",
      Median(plane_err_deg),
      plane_err_deg.empty() ? 0.0 : *std::max_element(plane_err_deg.begin(), plane_err_deg.end()),
      plane_within, static_cast<int>(plane_err_deg.size()), plane_fail);
  std::printf("objects with >= %d visible pixels: %d (flush coplanar touching: %d, touching: %d)\n",
              kMinVisible, objects_total, flush_objects, touching_objects);
  std::printf("IoU >= 0.8: %d/%d = %.1f %% (target 95 %%), median IoU %.3f, 5th percentile %.3f\n",
              eligible_ok, eligible, eligible ? 100.0 * eligible_ok / eligible : 0.0,
              Median(iou_all), Quantile(iou_all, 0.05));
  std::printf("  touching objects: %d/%d with IoU >= 0.8; flush coplanar (excluded): %d/%d\n",
              touching_ok, touching_objects, flush_ok, flush_objects);
  std::printf("over-segmented objects: %d, under-segmented segments: %d, missed objects: %d\n",
              over, under, missed);
  std::printf("\n%-15s %7s %7s %7s | %-23s | %-23s | %-15s | %s\n", "kind", "objects", "IoU>.8",
              "IoU>.5", "centre paper mm med/p90", "centre footpr mm med/p90", "yaw deg med/p90",
              "height err mm med");
  for (int k = 0; k < kObjectKindCount; ++k) {
    const KindStats& ks = kinds[k];
    if (ks.objects == 0) continue;
    std::printf("%-15s %7d %7d %7d | %10.1f / %10.1f | %10.1f / %10.1f | %6.1f / %6.1f | %6.1f\n",
                ToString(static_cast<ObjectKind>(k)), ks.objects, ks.iou_ok, ks.matched,
                Median(ks.centre_paper_mm), Quantile(ks.centre_paper_mm, 0.9),
                Median(ks.centre_footprint_mm), Quantile(ks.centre_footprint_mm, 0.9),
                Median(ks.yaw_deg), Quantile(ks.yaw_deg, 0.9), Median(ks.height_mm));
  }
  std::vector<double> perception;  // everything up to and including the mirroring
  for (std::size_t i = 0; i < t_total.size(); ++i) {
    perception.push_back(t_plane[i] + t_normals[i] + t_segment[i] + t_outliers[i] + t_pose[i] +
                         t_mirror[i]);
  }
  std::printf(
      "\nper-stage time, median over frames (ms): plane %.2f, normals %.2f, segment %.2f, "
      "outliers %.2f, pose %.2f, mirror %.2f; perception %.2f (p90 %.2f); fit %.2f, total %.2f\n",
      Median(t_plane), Median(t_normals), Median(t_segment), Median(t_outliers), Median(t_pose),
      Median(t_mirror), Median(perception), Quantile(perception, 0.9), Median(t_fit),
      Median(t_total));
  // The targets: plane within 1 degree in every scene, IoU >= 0.8 for 95 % of the
  // objects with >= kMinVisible pixels (flush coplanar pairs left out). Times are printed
  // above, not judged here: they depend on what else the machine runs.
  const bool plane_met = plane_fail == 0 && plane_within == static_cast<int>(plane_err_deg.size());
  const bool iou_met = eligible > 0 && eligible_ok >= 0.95 * eligible;
  std::printf(
      "\ntargets: plane within 1 deg in every scene: %s; IoU >= 0.8 for >= 95 %% of "
      "objects: %s\n",
      plane_met ? "met" : "NOT met", iou_met ? "met" : "NOT met");
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
