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
// Families (sim/scene.hpp, Placement): `upright` is the original benchmark (its scenes,
// draws and figures unchanged); `lying`, `stacked`, `touching` and `occluded` are the
// clutter families, each run on --family-scenes scenes (default --scenes) with their own
// seeds, printed one by one, then pooled ("the new families together"), then a summary
// table. For the new families the benchmark also prints, from the exact geometry, how
// many objects touch another (gap <= 1 mm), lie, stand on a box or are hidden by >= 10 %,
// and for each object below IoU 0.8 what happened (missed; merged: its segment holds
// >= 15 % of another object; split: >= 15 % of it in two segments; partial: otherwise)
// against what the object is.
//
//   bench_perception [--scenes N] [--families LIST|all] [--family-scenes N] [--seed S]
//                    [--extrinsics] [--sensor calibrated|uncalibrated] [--set KEY VALUE]...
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

using bench::ForEachListItem;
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

// What one family's scenes measured (all frames of one placement family).
struct FamilyStats {
  Placement family{Placement::kUpright};
  std::vector<double> plane_err_deg;
  std::vector<double> t_plane, t_normals, t_segment, t_outliers, t_pose, t_mirror, t_fit, t_total;
  std::vector<double> iou_all;
  int eligible{0}, eligible_ok{0}, flush_objects{0}, flush_ok{0}, touching_objects{0},
      touching_ok{0}, over{0}, under{0}, missed{0}, scenes_run{0}, plane_fail{0}, objects_total{0};
  std::array<KindStats, kObjectKindCount> kinds{};
  // The new families' measures on the exact geometry, over every placed object.
  int placed{0}, placed_touching{0}, placed_lying{0}, placed_stacked{0};
  std::vector<double> visible_fraction;  // of objects hidden by > 1 %
  int placed_hidden{0};                  // visible fraction < 0.9
  // Eligible objects below IoU 0.8, by what happened and what the object is.
  enum Why { kMissed, kMerged, kSplit, kPartial, kWhyCount };
  enum What { kLying, kStackedUpper, kStackedLower, kTouching, kHidden, kPlain, kWhatCount };
  std::array<std::array<int, kWhatCount>, kWhyCount> failures{};
  std::array<int, kWhatCount> with{};  // eligible objects with the attribute
  std::array<int, kWhatCount> with_ok{};

  void Merge(const FamilyStats& o) {
    auto cat = [](std::vector<double>* a, const std::vector<double>& b) {
      a->insert(a->end(), b.begin(), b.end());
    };
    cat(&plane_err_deg, o.plane_err_deg), cat(&t_plane, o.t_plane), cat(&t_normals, o.t_normals),
        cat(&t_segment, o.t_segment), cat(&t_outliers, o.t_outliers), cat(&t_pose, o.t_pose),
        cat(&t_mirror, o.t_mirror), cat(&t_fit, o.t_fit), cat(&t_total, o.t_total),
        cat(&iou_all, o.iou_all), cat(&visible_fraction, o.visible_fraction);
    eligible += o.eligible, eligible_ok += o.eligible_ok, flush_objects += o.flush_objects,
        flush_ok += o.flush_ok, touching_objects += o.touching_objects,
        touching_ok += o.touching_ok, over += o.over, under += o.under, missed += o.missed,
        scenes_run += o.scenes_run, plane_fail += o.plane_fail, objects_total += o.objects_total;
    placed += o.placed, placed_touching += o.placed_touching, placed_lying += o.placed_lying,
        placed_stacked += o.placed_stacked, placed_hidden += o.placed_hidden;
    for (int k = 0; k < kObjectKindCount; ++k) {
      KindStats& a = kinds[k];
      const KindStats& b = o.kinds[k];
      cat(&a.centre_paper_mm, b.centre_paper_mm),
          cat(&a.centre_footprint_mm, b.centre_footprint_mm), cat(&a.yaw_deg, b.yaw_deg),
          cat(&a.height_mm, b.height_mm);
      a.objects += b.objects, a.matched += b.matched, a.iou_ok += b.iou_ok;
    }
    for (int w = 0; w < kWhyCount; ++w)
      for (int a = 0; a < kWhatCount; ++a) failures[w][a] += o.failures[w][a];
    for (int a = 0; a < kWhatCount; ++a) with[a] += o.with[a], with_ok[a] += o.with_ok[a];
  }
};

const char* kWhyNames[FamilyStats::kWhyCount] = {"missed", "merged", "split", "partial"};
const char* kWhatNames[FamilyStats::kWhatCount] = {"lying",    "stacked upper", "stacked lower",
                                                   "touching", "hidden >= 10%", "none of these"};

struct Bench {
  Config config;
  Pipeline pipeline{Config{}.pipeline};
  FrameResult frame;
  SceneRenderer renderer{32};
  SensorFrame sensor{Intrinsics::KinectV1Depth(), 32};
  SensorOptions sensor_options;
  bool extrinsics{false};
};

void RunFamily(Bench& b, Placement family, int scenes, std::uint64_t seed, FamilyStats* out) {
  FamilyStats& st = *out;
  st.family = family;
  Pipeline& pipeline = b.pipeline;
  FrameResult& frame = b.frame;
  SensorFrame& sensor = b.sensor;
  for (int s = 0; s < scenes; ++s) {
    // The upright family draws exactly as this benchmark always did.
    const std::uint64_t family_salt =
        family == Placement::kUpright ? 0 : 0x9e3779b97f4a7c15ULL * static_cast<int>(family);
    SplitMix64 rng(seed * 1000003ull + static_cast<std::uint64_t>(s) + family_salt);
    SceneOptions so;
    so.objects = 2 + rng.UniformInt(9);
    so.placement = family;
    CameraPose pose;
    pose.distance = rng.Uniform(0.6, 1.5);
    pose.elevation_deg = rng.Uniform(30.0, 90.0);
    pose.yaw_deg = rng.Uniform(0.0, 360.0);
    Scene scene;
    Status status = MakeScene(so, pose, rng.Next(), &scene);
    while (!status.ok() && so.objects > 2) {  // crowded: fewer objects
      --so.objects;
      status = MakeScene(so, pose, rng.Next(), &scene);
    }
    if (!status.ok()) continue;
    if (!b.renderer.Render(scene, b.sensor_options, rng.Next(), &sensor).ok()) continue;
    ++st.scenes_run;
    if (b.extrinsics) {
      // The pipeline is rebuilt only when the camera changes; cheap next to rendering.
      b.config.pipeline.camera.X_WC = scene.X_WC;
      pipeline = Pipeline(b.config.pipeline);
    }
    const Status ps = pipeline.ProcessFrame(sensor.cloud, &frame);
    (void)ps;
    const StageTiming& t = frame.timing;
    st.t_plane.push_back(t.plane_ms), st.t_normals.push_back(t.normals_ms),
        st.t_segment.push_back(t.segment_ms), st.t_outliers.push_back(t.outliers_ms),
        st.t_pose.push_back(t.pose_ms), st.t_mirror.push_back(t.mirror_ms),
        st.t_fit.push_back(t.fit_ms), st.t_total.push_back(t.total_ms);

    // What the scene is, from the exact geometry (not for the upright family: its
    // figures stay those of the original benchmark).
    const int n_placed = static_cast<int>(scene.objects.size());
    std::vector<char> exact_touching(n_placed, 0), upper(n_placed, 0), lower(n_placed, 0),
        lying(n_placed, 0), hidden(n_placed, 0);
    if (family != Placement::kUpright) {
      st.placed += n_placed;
      st.placed_touching += TouchingObjects(scene, 1e-3, &exact_touching);
      std::vector<double> visible;
      VisibleFractions(scene, 2, &visible);
      for (int k = 0; k < n_placed; ++k) {
        const SceneObject& o = scene.objects[k];
        const Eigen::Matrix3d& R = o.X_WO.linear();
        lying[k] = std::abs(R(2, 2)) < 0.99;
        const double bottom = o.X_WO.translation().z() + LowestPoint(o.shape, R);
        upper[k] = bottom > scene.table.height + 1e-4;
        for (int j = 0; j < n_placed; ++j) {
          const SceneObject& q = scene.objects[j];
          const double top = q.X_WO.translation().z() + HighestPoint(q.shape, q.X_WO.linear());
          if (j != k && std::abs(top - bottom) < 1e-6) lower[j] = 1;
        }
        hidden[k] = std::isfinite(visible[k]) && visible[k] < 0.9;
        if (std::isfinite(visible[k]) && visible[k] < 0.99)
          st.visible_fraction.push_back(visible[k]);
        st.placed_lying += lying[k];
        st.placed_stacked += upper[k];
        st.placed_hidden += hidden[k];
      }
    }

    const Plane truth = scene.TablePlaneInCamera();
    if (!frame.plane.found) {
      ++st.plane_fail;
      st.plane_err_deg.push_back(180.0);
      continue;
    }
    st.plane_err_deg.push_back(AngleBetween(frame.plane.plane.n, truth.n) * 180.0 / kPi);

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
    std::vector<char> merged_segment(n_pred + 1, 0);
    for (int p = 1; p <= n_pred; ++p) {  // under-segmentation: one segment, several objects
      int big = 0;
      for (int g = 1; g <= n_gt; ++g) big += gt_size[g] > 0 && cell(g, p) >= 0.15 * gt_size[g];
      st.under += big >= 2;
      merged_segment[p] = big >= 2;
    }
    std::vector<char> flush, touching;
    FlushObjects(sensor, &flush);
    TouchingObjects(sensor, &touching);
    for (int g = 1; g <= n_gt; ++g) {
      const int k = g - 1;
      if (sensor.visible_pixels[k] < kMinVisible) continue;
      ++st.objects_total;
      int best_p = 0;
      double best_iou = 0.0;
      int parts = 0;
      for (int p = 1; p <= n_pred; ++p) {
        const int inter = cell(g, p);
        parts += inter >= 0.15 * gt_size[g];
        const double iou = static_cast<double>(inter) / (gt_size[g] + pred_size[p] - inter);
        if (iou > best_iou) best_iou = iou, best_p = p;
      }
      st.over += parts >= 2;
      st.missed += best_p == 0;
      const bool ok = best_iou >= 0.8;
      if (flush[k]) {
        ++st.flush_objects;
        st.flush_ok += ok;
      } else {
        ++st.eligible;
        st.eligible_ok += ok;
        st.iou_all.push_back(best_iou);
      }
      if (touching[k]) {
        ++st.touching_objects;
        st.touching_ok += ok;
      }
      if (family != Placement::kUpright) {
        const bool what[FamilyStats::kWhatCount] = {
            lying[k] != 0,
            upper[k] != 0,
            lower[k] != 0,
            exact_touching[k] != 0,
            hidden[k] != 0,
            !lying[k] && !upper[k] && !lower[k] && !exact_touching[k] && !hidden[k]};
        int why = FamilyStats::kPartial;
        if (best_p == 0 || best_iou < 0.05) {
          why = FamilyStats::kMissed;
        } else if (merged_segment[best_p]) {
          why = FamilyStats::kMerged;
        } else if (parts >= 2) {
          why = FamilyStats::kSplit;
        }
        for (int a = 0; a < FamilyStats::kWhatCount; ++a) {
          if (!what[a]) continue;
          ++st.with[a];
          st.with_ok[a] += ok;
          if (!ok) ++st.failures[why][a];
        }
      }
      // Pose errors against the true bounding box centre and axes, for matched objects.
      KindStats& ks = st.kinds[static_cast<int>(scene.objects[k].kind)];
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
      // The true height above its lowest point (the box's for an upright object).
      const Eigen::Matrix3d& R_WO = scene.objects[k].X_WO.linear();
      const double height =
          HighestPoint(scene.objects[k].shape, R_WO) - LowestPoint(scene.objects[k].shape, R_WO);
      ks.height_mm.push_back(1000.0 * std::abs(o.pose.extent.z() - height));
      // Yaw only where the footprint has a long side (ratio > 1.2), upright objects.
      const double hx = box.half_extents.x(), hy = box.half_extents.y();
      if (std::max(hx, hy) > 1.2 * std::min(hx, hy) && std::abs(R_WO(2, 2)) > 0.99) {
        const Eigen::Vector3d long_C = X_CO.linear().col(hx >= hy ? 0 : 1);
        const Eigen::Vector3d x_C = o.pose.X_CO.linear().col(0);
        // Angle between the axes as lines (a rectangle's x is defined up to sign).
        double ang = std::acos(std::min(1.0, std::abs(long_C.dot(x_C)))) * 180.0 / kPi;
        ks.yaw_deg.push_back(ang);
      }
    }
  }
}

// The figures of one family (or several pooled), as this benchmark always printed them.
void PrintFamily(const FamilyStats& st, const char* name, std::uint64_t seed, bool extrinsics) {
  std::printf("\n== %s ==\n", name);
  std::printf("bench_perception: %d scenes (seed %llu), 640x480, %s\n", st.scenes_run,
              static_cast<unsigned long long>(seed),
              extrinsics ? "with extrinsics (world up)" : "no extrinsics (camera-frame prior)");
  int plane_within = 0;
  for (double e : st.plane_err_deg) plane_within += e <= 1.0;
  std::printf(
      "plane: normal error median %.3f deg, max %.3f deg; within 1 deg in %d/%d scenes "
      "(%d without a plane)\n",
      Median(st.plane_err_deg),
      st.plane_err_deg.empty()
          ? 0.0
          : *std::max_element(st.plane_err_deg.begin(), st.plane_err_deg.end()),
      plane_within, static_cast<int>(st.plane_err_deg.size()), st.plane_fail);
  std::printf("objects with >= %d visible pixels: %d (flush coplanar touching: %d, touching: %d)\n",
              kMinVisible, st.objects_total, st.flush_objects, st.touching_objects);
  std::printf("IoU >= 0.8: %d/%d = %.1f %% (target 95 %%), median IoU %.3f, 5th percentile %.3f\n",
              st.eligible_ok, st.eligible, st.eligible ? 100.0 * st.eligible_ok / st.eligible : 0.0,
              Median(st.iou_all), Quantile(st.iou_all, 0.05));
  std::printf("  touching objects: %d/%d with IoU >= 0.8; flush coplanar (excluded): %d/%d\n",
              st.touching_ok, st.touching_objects, st.flush_ok, st.flush_objects);
  std::printf("over-segmented objects: %d, under-segmented segments: %d, missed objects: %d\n",
              st.over, st.under, st.missed);
  if (st.placed > 0) {
    std::printf(
        "placed objects (exact geometry): %d; touching another (gap <= 1 mm): %d = %.1f %%; "
        "lying: %d; stacked on a box: %d; hidden by >= 10 %%: %d (visible fraction of the "
        "objects hidden by > 1 %%: median %.2f, 10th percentile %.2f, n %zu)\n",
        st.placed, st.placed_touching, 100.0 * st.placed_touching / st.placed, st.placed_lying,
        st.placed_stacked, st.placed_hidden, Median(st.visible_fraction),
        Quantile(st.visible_fraction, 0.1), st.visible_fraction.size());
    std::printf(
        "objects below IoU 0.8 by cause (rows) and what the object is (columns; an object\n"
        "may be several):\n%-8s",
        "");
    for (int a = 0; a < FamilyStats::kWhatCount; ++a) std::printf(" %14s", kWhatNames[a]);
    std::printf("\n");
    for (int w = 0; w < FamilyStats::kWhyCount; ++w) {
      std::printf("%-8s", kWhyNames[w]);
      for (int a = 0; a < FamilyStats::kWhatCount; ++a) std::printf(" %14d", st.failures[w][a]);
      std::printf("\n");
    }
    std::printf("%-8s", "IoU>=.8");
    for (int a = 0; a < FamilyStats::kWhatCount; ++a) {
      char cell[32];
      std::snprintf(cell, sizeof(cell), "%d/%d", st.with_ok[a], st.with[a]);
      std::printf(" %14s", cell);
    }
    std::printf("\n");
  }
  std::printf("\n%-15s %7s %7s %7s | %-23s | %-23s | %-15s | %s\n", "kind", "objects", "IoU>.8",
              "IoU>.5", "centre paper mm med/p90", "centre footpr mm med/p90", "yaw deg med/p90",
              "height err mm med");
  for (int k = 0; k < kObjectKindCount; ++k) {
    const KindStats& ks = st.kinds[k];
    if (ks.objects == 0) continue;
    std::printf("%-15s %7d %7d %7d | %10.1f / %10.1f | %10.1f / %10.1f | %6.1f / %6.1f | %6.1f\n",
                ToString(static_cast<ObjectKind>(k)), ks.objects, ks.iou_ok, ks.matched,
                Median(ks.centre_paper_mm), Quantile(ks.centre_paper_mm, 0.9),
                Median(ks.centre_footprint_mm), Quantile(ks.centre_footprint_mm, 0.9),
                Median(ks.yaw_deg), Quantile(ks.yaw_deg, 0.9), Median(ks.height_mm));
  }
  std::vector<double> perception;  // everything up to and including the mirroring
  for (std::size_t i = 0; i < st.t_total.size(); ++i) {
    perception.push_back(st.t_plane[i] + st.t_normals[i] + st.t_segment[i] + st.t_outliers[i] +
                         st.t_pose[i] + st.t_mirror[i]);
  }
  std::printf(
      "\nper-stage time, median over frames (ms): plane %.2f, normals %.2f, segment %.2f, "
      "outliers %.2f, pose %.2f, mirror %.2f; perception %.2f (p90 %.2f); fit %.2f, total %.2f\n",
      Median(st.t_plane), Median(st.t_normals), Median(st.t_segment), Median(st.t_outliers),
      Median(st.t_pose), Median(st.t_mirror), Median(perception), Quantile(perception, 0.9),
      Median(st.t_fit), Median(st.t_total));
  // The targets: plane within 1 degree in every scene, IoU >= 0.8 for 95 % of the
  // objects with >= kMinVisible pixels (flush coplanar pairs left out). Times are printed
  // above, not judged here: they depend on what else the machine runs.
  const bool plane_met =
      st.plane_fail == 0 && plane_within == static_cast<int>(st.plane_err_deg.size());
  const bool iou_met = st.eligible > 0 && st.eligible_ok >= 0.95 * st.eligible;
  std::printf(
      "\ntargets: plane within 1 deg in every scene: %s; IoU >= 0.8 for >= 95 %% of "
      "objects: %s\n",
      plane_met ? "met" : "NOT met", iou_met ? "met" : "NOT met");
}

int Run(int argc, char** argv) {
  int scenes = 200;
  int family_scenes = -1;  // default: --scenes
  std::uint64_t seed = 1;
  bool extrinsics = false;
  bool uncalibrated = false;
  std::vector<Placement> families;
  std::vector<std::pair<std::string, double>> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scenes" && i + 1 < argc) {
      scenes = std::atoi(argv[++i]);
    } else if (a == "--family-scenes" && i + 1 < argc) {
      family_scenes = std::atoi(argv[++i]);
    } else if (a == "--families" && i + 1 < argc) {
      const std::string bad = ForEachListItem(argv[++i], [&](const std::string& name) {
        Placement p{};
        if (name == "all") {
          for (int f = 0; f < kPlacementCount; ++f) families.push_back(static_cast<Placement>(f));
          return true;
        }
        if (!ParsePlacement(name, &p)) return false;
        families.push_back(p);
        return true;
      });
      if (!bad.empty()) {
        std::fprintf(stderr,
                     "bench_perception: unknown family '%s' (upright, lying, stacked, "
                     "touching, occluded, all)\n",
                     bad.c_str());
        return 2;
      }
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
                   "usage: bench_perception [--scenes N] [--families LIST] [--family-scenes N] "
                   "[--seed S] [--extrinsics] [--sensor calibrated|uncalibrated] "
                   "[--set KEY VALUE]...\n");
      return a == "--help" ? 0 : 2;
    }
  }
  if (families.empty()) {
    for (int f = 0; f < kPlacementCount; ++f) families.push_back(static_cast<Placement>(f));
  }
  if (family_scenes < 0) family_scenes = scenes;

  Bench b;
  Config& config = b.config;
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
    } else if (key == "regions.enabled") {
      config.pipeline.regions.enabled = value != 0.0;
    } else if (key == "regions.min_step") {
      config.pipeline.regions.min_step = value;
    } else if (key == "regions.min_top_pixels") {
      config.pipeline.regions.min_top_pixels = static_cast<int>(value);
    } else if (key == "regions.outside_share") {
      config.pipeline.regions.outside_share = value;
    } else if (key == "regions.margin") {
      config.pipeline.regions.margin = value;
    } else if (key == "regions.join") {
      config.pipeline.regions.join = value != 0.0;
    } else if (key == "regions.join_tolerance") {
      config.pipeline.regions.join_tolerance = value;
    } else if (key == "regions.join_cover") {
      config.pipeline.regions.join_cover = value;
    } else if (key == "regions.join_colour") {
      config.pipeline.regions.join_colour = value;
    } else if (key == "segment.colour_edge") {
      config.pipeline.segment.colour_edge = value;
    } else if (key == "segment.stacked_apart") {
      config.pipeline.segment.stacked_apart = value != 0.0;
    } else if (key == "segment.stacked_min_height") {
      config.pipeline.segment.stacked_min_height = value;
    } else if (key == "segment.stacked_colour") {
      config.pipeline.segment.stacked_colour = value;
    } else if (key == "segment.side_seam_deg") {
      config.pipeline.segment.side_seam_deg = value;
    } else if (key == "segment.stacked_quantile") {
      config.pipeline.segment.stacked_quantile = value;
    } else if (key == "normals.smoothing_radius") {
      config.pipeline.normals.smoothing_radius = static_cast<int>(value);
    } else if (key == "normals.tangent_offset") {
      config.pipeline.normals.tangent_offset = static_cast<int>(value);
    } else if (key == "plane.refine_stride") {
      config.pipeline.plane.refine_stride = static_cast<int>(value);
    } else if (key == "outliers.max_points") {
      config.pipeline.outliers.max_points = static_cast<int>(value);
    } else {
      std::fprintf(stderr, "bench_perception: --set does not know %s\n", key.c_str());
      return 2;
    }
    std::printf("override %s = %g\n", key.c_str(), value);
  }
  b.pipeline = Pipeline(config.pipeline);
  b.frame = b.pipeline.MakeResult();
  b.extrinsics = extrinsics;
  b.sensor_options = uncalibrated ? SensorOptions::KinectV1Uncalibrated() : SensorOptions{};
  std::printf("sensor: %s\n", uncalibrated ? "uncalibrated (before bench_sensor)"
                                           : "calibrated against real frames (default)");

  std::vector<FamilyStats> results;
  FamilyStats pooled;
  int pooled_count = 0;
  for (Placement family : families) {
    FamilyStats st;
    RunFamily(b, family, family == Placement::kUpright ? scenes : family_scenes, seed, &st);
    PrintFamily(st, ToString(family), seed, extrinsics);
    if (family != Placement::kUpright) {
      pooled.Merge(st);
      ++pooled_count;
    }
    results.push_back(std::move(st));
  }
  if (pooled_count > 1) {
    PrintFamily(pooled, "the new families together", seed, extrinsics);
  }
  if (pooled_count > 0) results.push_back(pooled);

  std::printf(
      "\nsummary (objects with >= %d visible pixels; flush coplanar pairs excluded from "
      "IoU as always):\n",
      kMinVisible);
  std::printf("%-12s %6s %8s %18s %8s %14s %10s %10s %14s\n", "family", "scenes", "objects",
              "IoU >= 0.8", "median", "over/under/miss", "flush", "touching", "hidden>=10%");
  for (std::size_t i = 0; i < results.size(); ++i) {
    const FamilyStats& st = results[i];
    const bool is_pooled = pooled_count > 0 && i + 1 == results.size();
    char iou[48], oum[48], touch[32];
    std::snprintf(iou, sizeof(iou), "%d/%d = %.1f%%", st.eligible_ok, st.eligible,
                  st.eligible ? 100.0 * st.eligible_ok / st.eligible : 0.0);
    std::snprintf(oum, sizeof(oum), "%d/%d/%d", st.over, st.under, st.missed);
    if (st.placed > 0) {
      std::snprintf(touch, sizeof(touch), "%.0f%%", 100.0 * st.placed_touching / st.placed);
    } else {
      std::snprintf(touch, sizeof(touch), "-");
    }
    std::printf("%-12s %6d %8d %18s %8.3f %14s %10d %10s %14d\n",
                is_pooled ? "new, all" : ToString(st.family), st.scenes_run, st.objects_total, iou,
                Median(st.iou_all), oum, st.flush_objects, touch, st.placed_hidden);
  }
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
