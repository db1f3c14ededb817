// bench_real: the whole per-frame Pipeline (default configuration, no extrinsics) on the
// real Kinect clouds of ../shared/data: the milk and mug scenes and every mOSD scene. Per
// cloud: the support plane, the objects found and fitted, whether the frame has a grasp,
// and the medians over repeated runs of each stage's time and of the whole frame. Then:
//  - per object of the milk and mug scenes: where it is, its size, its grasps or why none;
//  - every mOSD scene scored against its per-pixel labels (data README: 1-9 the table,
//    10k + j object k - 1, part j): per labelled object and per labelled part the pixel IoU
//    with the segment that overlaps it best; over-segmented objects (two or more segments
//    lying mostly inside one object, each with at least 10 % of it), under-segmenting
//    segments (holding at least half of each of two or more objects), missed objects
//    (under 20 % of their pixels in any segment); the support plane against the table's
//    labelled pixels (share within plane.distance_threshold, angle to their least-squares
//    plane); whether the frame's best grasp is on a labelled object (at least half of its
//    pixels on one), and whether the frame has an object the gripper can hold (a labelled
//    object whose seen footprint on the table is narrower than the maximum opening);
//    per category (mOSD README: boxes, stacked, occluded, cylinders, mixed, complex) and
//    overall, for objects of at least 400 pixels and smaller ones apart. Labelled pixels
//    without depth are not scored (no segmentation of the cloud can place them);
//  - the occluder join (segment.occluder_join), the colour edges (segment.colour_edge), the
//    side seams (segment.side_seam_deg),
//    stacked objects kept apart (segment.stacked_apart) and the quantiles its heights are
//    taken at (segment.stacked_quantile; off: the extremes), the region pass (regions.enabled)
//    and its join under (regions.join) each on and off:
//    per labelled object whether the feature moved it across IoU 0.8 (helped) or back (hurt).
// The segm column is wall-clock, as the pipeline times it; segmCPU is the segmentation's
// thread CPU time (a FrameMonitor reads CLOCK_THREAD_CPUTIME_ID as the stages end).
//
// With --pictures DIR, each mOSD scene is written as DIR/NAME.png: its colour, the
// segmentation and the labelled objects side by side (one colour per segment or object).
//
// With --detail, every labelled object of >= 400 px under IoU 0.8 is listed with the
// segments that overlap it (their index, pixels inside the object, size) and its pixels
// with no depth or in no segment: what to look at first.
//
// --set KEY VALUE sets a colour-edge option (segment.colour_edge, colour_weak_step,
// colour_weak_bend_deg), the side seams (segment.side_seam_deg), a stacked-objects option
// (segment.stacked_apart, stacked_min_height, stacked_colour, stacked_quantile) or a region-pass
// option (regions.enabled, min_step, min_top_pixels, outside_share, join, join_tolerance,
// join_cover, join_colour) for experiments.
//
//   build/tools/bench_real [--reps N] [--detail] [--pictures DIR] [--set KEY VALUE]... [DATA_DIR]
#include <time.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/core/geometry2d.hpp"
#include "sqgrasp/io/format_error.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp {
namespace {

using bench::Median;
using bench::ParseWhole;

int Usage() {
  std::fprintf(stderr,
               "usage: bench_real [--reps N] [--detail] [--pictures DIR] [--set KEY VALUE]... "
               "[DATA_DIR]  (N >= 1, "
               "default 5)\n");
  return 2;
}

// The thread's CPU time at the end of each whole-frame stage (FrameMonitor): the machine
// may be shared, so the segm column is the segmentation's CPU time, not wall-clock.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

class CpuMonitor final : public FrameMonitor {
 public:
  void OnStage(PipelineStage stage, int object, std::int64_t, std::int64_t) override {
    if (object >= 0) return;
    const double now = ThreadCpuMs();
    if (stage == PipelineStage::kNormals) normals_end_ = now;
    if (stage == PipelineStage::kSegment) segment_ms_ = now - normals_end_;
  }
  double segment_ms() const { return segment_ms_; }

 private:
  double normals_end_{0.0};
  double segment_ms_{0.0};
};

constexpr int kLargeObjectPixels = 400;
constexpr double kIouTarget = 0.8;
constexpr double kDegPerRad = 57.29577951308232;

// The mOSD category of a scene file (learn0..44, test0..65), by its README.
const char* Category(const std::string& name) {
  const bool learn = name.rfind("learn", 0) == 0;
  const int n = std::atoi(name.c_str() + (learn ? 5 : 4));
  if (learn) return n <= 16 ? "boxes" : n <= 24 ? "stacked" : n <= 32 ? "occluded" : "cylinders";
  return n <= 15   ? "boxes"
         : n <= 23 ? "stacked"
         : n <= 30 ? "occluded"
         : n <= 42 ? "cylinders"
         : n <= 54 ? "mixed"
                   : "complex";
}

struct Labelled {
  int pixels{0};
  double best_iou{0.0};
  bool over{false};
  bool missed{false};
};

struct SceneScore {
  std::string name;
  std::string category;
  std::vector<Labelled> objects;  // every labelled object
  std::vector<Labelled> parts;    // every labelled part
  int under{0};                   // segments holding half of two or more objects
  int segments{0};
  double plane_share{0.0};  // labelled table pixels within the inlier band
  double plane_angle_deg{0.0};
  bool holdable{false};    // an object the gripper can hold is labelled
  int best_on_object{-1};  // -1 no best grasp, 0 on none, 1 on a labelled object
};

// Pixel IoU of every labelled group (key(label) > 0) against the segmentation `seg` (object
// index or -1): the best segment's IoU, over-segmentation and missed, as the header says.
std::vector<Labelled> ScoreGroups(const std::vector<std::uint32_t>& labels,
                                  const std::vector<int>& seg, int segments,
                                  std::uint32_t (*key)(std::uint32_t)) {
  std::map<std::uint32_t, int> index;
  for (std::uint32_t l : labels) {
    const std::uint32_t k = key(l);
    if (k != 0 && !index.count(k)) index.emplace(k, static_cast<int>(index.size()));
  }
  const int g = static_cast<int>(index.size());
  std::vector<int> size(g, 0), seg_size(segments, 0);
  std::vector<int> inter(static_cast<std::size_t>(g) * segments, 0);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const std::uint32_t k = key(labels[i]);
    const int gi = k != 0 ? index[k] : -1;
    if (gi >= 0) ++size[gi];
    if (seg[i] >= 0) {
      ++seg_size[seg[i]];
      if (gi >= 0) ++inter[static_cast<std::size_t>(gi) * segments + seg[i]];
    }
  }
  std::vector<Labelled> out(g);
  for (int a = 0; a < g; ++a) {
    Labelled& L = out[a];
    L.pixels = size[a];
    int covered = 0, mostly_inside = 0;
    for (int b = 0; b < segments; ++b) {
      const int in = inter[static_cast<std::size_t>(a) * segments + b];
      covered += in;
      if (in > 0) {
        L.best_iou = std::max(L.best_iou, static_cast<double>(in) / (size[a] + seg_size[b] - in));
      }
      if (2 * in >= seg_size[b] && in > 0 && 10 * in >= size[a]) ++mostly_inside;
    }
    L.over = mostly_inside >= 2;
    L.missed = 5 * covered < size[a];
  }
  return out;
}

std::uint32_t ObjectKey(std::uint32_t l) { return l >= 20 ? l / 10 : 0; }
std::uint32_t PartKey(std::uint32_t l) { return l >= 20 ? l : 0; }

// A colour for index k (-1: black).
Rgb IndexColour(int k) {
  if (k < 0) return Rgb{};
  const std::uint32_t h = static_cast<std::uint32_t>(k + 1) * 2654435761u;
  return Rgb{static_cast<std::uint8_t>(64 + (h >> 24) % 192),
             static_cast<std::uint8_t>(64 + (h >> 16) % 192),
             static_cast<std::uint8_t>(64 + (h >> 8) % 192)};
}

// The --pictures image of one scene (see the header).
void WritePicture(const std::string& path, const io::PcdData& pcd, const std::vector<int>& seg) {
  const int W = pcd.cloud.width(), H = pcd.cloud.height();
  std::vector<Rgb> image(static_cast<std::size_t>(3 * W) * H);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const std::size_t o = static_cast<std::size_t>(v) * 3 * W + u;
      image[o] = pcd.cloud.has_rgb() ? pcd.cloud.rgb(i) : Rgb{};
      image[o + W] = IndexColour(seg[i]);
      const std::uint32_t key = ObjectKey(pcd.labels[i]);
      image[o + 2 * W] =
          IsFinite(pcd.cloud[i]) ? IndexColour(key != 0 ? 100 + key : -1) : Rgb{40, 0, 0};
    }
  }
  io::WritePngRgb(path, 3 * W, H, image);
}

// The --detail listing of one scene (see the header).
void PrintFailures(const std::string& name, const io::PcdData& pcd,
                   const std::vector<std::uint32_t>& labels, const std::vector<int>& seg,
                   int segments) {
  std::map<std::uint32_t, int> size, no_depth, no_segment;
  std::map<std::uint32_t, std::map<int, int>> inter;
  std::vector<int> seg_size(segments, 0);
  for (std::size_t i = 0; i < pcd.labels.size(); ++i) {
    if (seg[i] >= 0) ++seg_size[seg[i]];
    const std::uint32_t o = ObjectKey(pcd.labels[i]);
    if (o != 0 && ObjectKey(labels[i]) == 0) {
      ++no_depth[o];
      continue;
    }
    if (o == 0) continue;
    ++size[o];
    if (seg[i] < 0) {
      ++no_segment[o];
    } else {
      ++inter[o][seg[i]];
    }
  }
  for (const auto& [o, px] : size) {
    if (px < kLargeObjectPixels) continue;
    double best = 0.0;
    for (const auto& [b, in] : inter[o]) {
      best = std::max(best, static_cast<double>(in) / (px + seg_size[b] - in));
    }
    if (best >= kIouTarget) continue;
    std::printf(
        "  %-8s object %3u: %6d px with depth, IoU %.3f, no depth %d, in no segment %d; "
        "segments",
        name.c_str(), o, px, best, no_depth[o], no_segment[o]);
    for (const auto& [b, in] : inter[o]) {
      if (in * 50 >= px) std::printf(" #%d %d/%d", b, in, seg_size[b]);
    }
    std::printf("\n");
  }
}

SceneScore ScoreScene(const std::string& name, const io::PcdData& pcd, const FrameResult& r,
                      const PipelineOptions& options, bool detail,
                      const std::string& pictures = "") {
  SceneScore sc;
  sc.name = name;
  sc.category = Category(name);
  // Labelled pixels without depth are not scored: no segmentation of the cloud can place
  // them (test63 labels a 130,000-pixel object of which 96 % has no depth).
  std::vector<std::uint32_t> labels = pcd.labels;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (!IsFinite(pcd.cloud[i]) && labels[i] >= 20) labels[i] = 0;
  }
  const std::size_t n = labels.size();
  std::vector<int> seg(n, -1);
  for (int k = 0; k < r.object_count; ++k) {
    for (int i = 0; i < r.objects[k].pixel_count; ++i) seg[r.objects[k].pixels[i]] = k;
  }
  sc.segments = r.object_count;
  if (detail) PrintFailures(name, pcd, labels, seg, r.object_count);
  if (!pictures.empty()) WritePicture(pictures + "/" + name + ".png", pcd, seg);
  sc.objects = ScoreGroups(labels, seg, r.object_count, ObjectKey);
  sc.parts = ScoreGroups(labels, seg, r.object_count, PartKey);
  // Under-segmentation: a segment holding at least half of each of two or more objects.
  std::map<std::uint32_t, int> object_size;
  std::map<std::pair<int, std::uint32_t>, int> in_segment;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t o = ObjectKey(labels[i]);
    if (o == 0) continue;
    ++object_size[o];
    if (seg[i] >= 0) ++in_segment[{seg[i], o}];
  }
  std::vector<int> halves(r.object_count, 0);
  for (const auto& [key, count] : in_segment) {
    if (2 * count >= object_size[key.second]) ++halves[key.first];
  }
  for (int h : halves) sc.under += h >= 2;
  // The support plane against the labelled table pixels.
  std::vector<Eigen::Vector3d> table;
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] >= 1 && labels[i] <= 9 && IsFinite(pcd.cloud[i])) {
      table.push_back(pcd.cloud[i].cast<double>());
    }
  }
  if (r.plane.found && table.size() >= 3) {
    const Plane& p = r.plane.plane;
    int within = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& q : table) {
      within += std::abs(p.n.dot(q) + p.d) <= options.plane.distance_threshold;
      mean += q;
    }
    mean /= static_cast<double>(table.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& q : table) cov += (q - mean) * (q - mean).transpose();
    const Eigen::Vector3d normal =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
    sc.plane_share = static_cast<double>(within) / static_cast<double>(table.size());
    sc.plane_angle_deg = std::acos(std::min(1.0, std::abs(normal.dot(p.n)))) * kDegPerRad;
  }
  // An object the gripper can hold: its seen footprint on the table narrower than the opening.
  if (r.plane.found) {
    std::map<std::uint32_t, std::vector<Eigen::Vector2d>> footprints;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t o = ObjectKey(labels[i]);
      if (o != 0 && IsFinite(pcd.cloud[i])) {
        const Eigen::Vector3d q = pcd.cloud[i].cast<double>();
        footprints[o].emplace_back(r.plane.e1.dot(q), r.plane.e2.dot(q));
      }
    }
    for (auto& [o, pts] : footprints) {
      if (pts.size() < static_cast<std::size_t>(kLargeObjectPixels)) continue;
      std::vector<Eigen::Vector2d> hull(pts.size() + 1);
      const int h = ConvexHull2d(pts.data(), static_cast<int>(pts.size()), hull.data());
      if (h >= 3 && MinAreaRectangle(hull.data(), h).width < options.gripper.max_opening) {
        sc.holdable = true;
      }
    }
  }
  // The best grasp on a labelled object: at least half of its pixels on one.
  if (r.best_object >= 0) {
    const DetectedObject& o = r.objects[r.best_object];
    std::map<std::uint32_t, int> votes;
    for (int i = 0; i < o.pixel_count; ++i) ++votes[ObjectKey(labels[o.pixels[i]])];
    int most = 0;
    for (const auto& [key, count] : votes) {
      if (key != 0) most = std::max(most, count);
    }
    sc.best_on_object = 2 * most >= o.pixel_count ? 1 : 0;
  }
  return sc;
}

struct Tally {
  int large{0}, large_ok{0}, small{0}, small_ok{0}, parts{0}, parts_ok{0};
  int over{0}, under{0}, missed{0}, frames{0}, holdable{0}, best_on{0}, best_off{0};
  std::vector<double> ious, plane_share;
  double max_angle{0.0};

  void Add(const SceneScore& s) {
    ++frames;
    for (const Labelled& L : s.objects) {
      const bool ok = L.best_iou >= kIouTarget;
      if (L.pixels >= kLargeObjectPixels) {
        ++large;
        large_ok += ok;
        ious.push_back(L.best_iou);
        over += L.over;
        missed += L.missed;
      } else {
        ++small;
        small_ok += ok;
      }
    }
    for (const Labelled& L : s.parts) {
      if (L.pixels < kLargeObjectPixels) continue;
      ++parts;
      parts_ok += L.best_iou >= kIouTarget;
    }
    under += s.under;
    plane_share.push_back(s.plane_share);
    max_angle = std::max(max_angle, s.plane_angle_deg);
    if (s.holdable) {
      ++holdable;
      best_on += s.best_on_object == 1;
    }
    best_off += s.best_on_object == 0;
  }
  double Share() const { return large > 0 ? 100.0 * large_ok / large : 0.0; }
};

void PrintScores(const std::vector<SceneScore>& scores) {
  std::printf(
      "\nmOSD scored per pixel against its labels (objects of >= %d px; IoU with the best "
      "segment)\n\n",
      kLargeObjectPixels);
  std::printf("%-12s %-10s %8s %9s %7s %5s %5s %6s %7s %7s %5s\n", "scene", "category", "objects",
              "IoU>=0.8", "medIoU", "over", "under", "missed", "table", "angle", "best");
  for (const SceneScore& s : scores) {
    Tally t;
    t.Add(s);
    std::printf("%-12s %-10s %8d %9d %7.3f %5d %5d %6d %6.1f%% %6.2fd %5s\n", s.name.c_str(),
                s.category.c_str(), t.large, t.large_ok, bench::Median(t.ious), t.over, t.under,
                t.missed, 100.0 * s.plane_share, s.plane_angle_deg,
                s.best_on_object < 0    ? (s.holdable ? "NONE" : "none")
                : s.best_on_object == 1 ? "obj"
                                        : "OFF");
  }
  std::printf("\n%-10s %6s %16s %7s %14s %14s %5s %5s %6s %7s %7s %14s\n", "category", "scenes",
              "IoU>=0.8 (>=400)", "medIoU", "parts >=400", "small (<400)", "over", "under",
              "missed", "table", "angle", "best on object");
  const char* cats[] = {"boxes", "stacked", "occluded", "cylinders", "mixed", "complex", "overall"};
  Tally overall, complex;
  for (const char* c : cats) {
    Tally t;
    for (const SceneScore& s : scores) {
      if (std::strcmp(c, "overall") == 0 || s.category == c) t.Add(s);
    }
    if (t.frames == 0) continue;
    if (std::strcmp(c, "overall") == 0) overall = t;
    if (std::strcmp(c, "complex") == 0) complex = t;
    std::printf(
        "%-10s %6d %7d/%-3d %5.1f%% %7.3f %6d/%-3d %3.0f%% %6d/%-3d %3.0f%% %5d %5d %6d "
        "%6.1f%% %6.2fd %6d/%-3d off %d\n",
        c, t.frames, t.large_ok, t.large, t.Share(), bench::Median(t.ious), t.parts_ok, t.parts,
        t.parts ? 100.0 * t.parts_ok / t.parts : 0.0, t.small_ok, t.small,
        t.small ? 100.0 * t.small_ok / t.small : 0.0, t.over, t.under, t.missed,
        100.0 * bench::Median(t.plane_share), t.max_angle, t.best_on, t.holdable, t.best_off);
  }
  std::printf(
      "\n(table: median share of the labelled table pixels within plane.distance_threshold; "
      "angle: largest angle to their least-squares plane; best: obj = the frame's best grasp "
      "is on a labelled object, OFF = it is not, NONE = no grasp though an object is holdable; "
      "best on object counts frames with a holdable object)\n");
  std::printf(
      "targets: IoU >= 0.8 for >= 90%% of objects >= %d px overall: %s (%.1f%%); >= 85%% in "
      "the complex scenes: %s (%.1f%%); a best grasp on an object in every frame with a "
      "holdable object: %s (%d/%d)\n",
      kLargeObjectPixels, overall.Share() >= 90.0 ? "met" : "NOT met", overall.Share(),
      complex.Share() >= 85.0 ? "met" : "NOT met", complex.Share(),
      overall.best_on == overall.holdable ? "met" : "NOT met", overall.best_on, overall.holdable);
}

// Per object of a scene without labels (milk, mug): where it is, its size, its grasps.
void PrintObjects(const std::string& name, const FrameResult& r) {
  std::printf("\n%s: %d objects; best grasp: %s\n", name.c_str(), r.object_count,
              r.best_object >= 0 ? ("object " + std::to_string(r.best_object)).c_str()
                                 : r.best_status.reason());
  std::printf("  %3s %7s %7s %7s %18s %7s  %s\n", "id", "pixels", "range", "height", "extent (mm)",
              "grasps", "rejections / reason");
  for (int k = 0; k < r.object_count; ++k) {
    const DetectedObject& o = r.objects[k];
    const Eigen::Vector3d c_C = (r.X_FC.inverse() * o.X_FO).translation();
    std::string why;
    if (!o.status.ok()) {
      why = o.status.reason();
    } else if (o.grasps.count == 0 && o.grasps.candidates == 0) {
      why = o.grasps.status.reason();
    } else {
      for (int q = 0; q < kRejectReasonCount; ++q) {
        if (o.grasps.rejected[q] == 0) continue;
        why += std::string(ToString(static_cast<RejectReason>(q))) + " " +
               std::to_string(o.grasps.rejected[q]) + " ";
      }
    }
    std::printf("  %3d %7d %6.2fm %6.3fm %5.0f x%4.0f x%4.0f %7d  %s\n", k, o.pixel_count,
                c_C.norm(), o.pose.extent.z(), 1e3 * o.pose.extent.x(), 1e3 * o.pose.extent.y(),
                1e3 * o.pose.extent.z(), o.grasps.count, why.c_str());
  }
}

// Every mOSD scene through `pipeline` and through a pipeline of `without` (one feature
// off): per labelled object of >= 400 px whether the feature moved it across IoU 0.8
// (helped) or back (hurt), and how many segments it changed.
void CompareWithout(const char* feature, const std::vector<std::string>& mosd, Pipeline& pipeline,
                    FrameResult& result, const PipelineOptions& without) {
  Pipeline off{without};
  FrameResult off_result = off.MakeResult();
  int joins = 0, join_frames = 0, helped = 0, hurt = 0, ok_on = 0, ok_off = 0, large = 0;
  int segments_on = 0, segments_off = 0;
  std::string moved;
  for (const std::string& path : mosd) {
    const io::PcdData pcd = io::ReadPcdFile(path);
    const std::string name = std::filesystem::path(path).stem().string();
    pipeline.ProcessFrame(pcd.cloud, &result).IgnoreError();
    off.ProcessFrame(pcd.cloud, &off_result).IgnoreError();
    joins += result.segment.joined_occluded - off_result.segment.joined_occluded;
    join_frames += result.object_count != off_result.object_count;
    segments_on += result.object_count;
    segments_off += off_result.object_count;
    const SceneScore on = ScoreScene(name, pcd, result, pipeline.options(), false);
    const SceneScore no = ScoreScene(name, pcd, off_result, off.options(), false);
    for (std::size_t k = 0; k < on.objects.size() && k < no.objects.size(); ++k) {
      if (on.objects[k].pixels < kLargeObjectPixels) continue;
      ++large;
      const bool a = on.objects[k].best_iou >= kIouTarget, b = no.objects[k].best_iou >= kIouTarget;
      ok_on += a;
      ok_off += b;
      helped += a && !b;
      hurt += b && !a;
      if (a != b) moved += " " + name + (a ? "+" : "-");
    }
  }
  std::printf(
      "\n%s: segments %d with it, %d without (%d frames differ; occluder pairs joined %+d); "
      "objects >= %d px with IoU >= 0.8: %d/%d with it, %d/%d without; helped %d, hurt %d:%s\n",
      feature, segments_on, segments_off, join_frames, joins, kLargeObjectPixels, ok_on, large,
      ok_off, large, helped, hurt, moved.c_str());
}

int Run(int argc, char** argv) {
  long reps = 5;
  bool detail = false;
  std::string pictures;
  PipelineOptions options;
  std::string dir = SQGRASP_DATA_DIR;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) {
      reps = ParseWhole(argv[++i], 1);
      if (reps < 0) return Usage();
    } else if (std::strcmp(argv[i], "--detail") == 0) {
      detail = true;
    } else if (std::strcmp(argv[i], "--pictures") == 0 && i + 1 < argc) {
      pictures = argv[++i];
    } else if (std::strcmp(argv[i], "--set") == 0 && i + 2 < argc) {
      // Experiments: --set segment.colour_edge 0.06 (the colour-edge options).
      const std::string key = argv[++i];
      const double value = std::atof(argv[++i]);
      if (key == "segment.colour_edge") {
        options.segment.colour_edge = value;
      } else if (key == "segment.colour_weak_step") {
        options.segment.colour_weak_step = value;
      } else if (key == "segment.colour_weak_bend_deg") {
        options.segment.colour_weak_bend_deg = value;
      } else if (key == "segment.stacked_apart") {
        options.segment.stacked_apart = value != 0.0;
      } else if (key == "segment.stacked_min_height") {
        options.segment.stacked_min_height = value;
      } else if (key == "segment.stacked_colour") {
        options.segment.stacked_colour = value;
      } else if (key == "segment.side_seam_deg") {
        options.segment.side_seam_deg = value;
      } else if (key == "segment.stacked_quantile") {
        options.segment.stacked_quantile = value;
      } else if (key == "fit.refine_coverage") {
        options.fit.refine_coverage = value != 0.0;
      } else if (key == "fit.orientation_hypotheses") {
        options.fit.orientation_hypotheses = value != 0.0;
      } else if (key == "regions.enabled") {
        options.regions.enabled = value != 0.0;
      } else if (key == "regions.min_step") {
        options.regions.min_step = value;
      } else if (key == "regions.min_top_pixels") {
        options.regions.min_top_pixels = static_cast<int>(value);
      } else if (key == "regions.outside_share") {
        options.regions.outside_share = value;
      } else if (key == "regions.join") {
        options.regions.join = value != 0.0;
      } else if (key == "regions.join_tolerance") {
        options.regions.join_tolerance = value;
      } else if (key == "regions.join_cover") {
        options.regions.join_cover = value;
      } else if (key == "regions.join_colour") {
        options.regions.join_colour = value;
      } else {
        std::fprintf(stderr, "bench_real: --set does not know %s\n", key.c_str());
        return 2;
      }
    } else if (argv[i][0] == '-') {
      return Usage();
    } else {
      dir = argv[i];
    }
  }
  int mosd_count = 0;
  const std::vector<std::string> files = bench::SharedRealClouds(dir, &mosd_count);
  const std::vector<std::string> mosd(files.end() - mosd_count, files.end());

  Pipeline pipeline{options};
  FrameResult result = pipeline.MakeResult();
  std::printf(
      "bench_real: the whole Pipeline (default configuration) on %zu real clouds, %ld runs "
      "each\n\n",
      files.size(), reps);
  std::printf("%-36s %6s %7s %6s %5s %8s %8s %7s %7s %8s %7s %7s\n", "cloud", "plane", "objects",
              "fitted", "grasp", "median", "max", "normal", "segm", "segmCPU", "fit", "grasp");
  std::vector<double> all_median, all_max, perception, fit_per_object, all_segment_cpu;
  std::vector<SceneScore> scores;
  std::vector<std::string> unlabelled;
  for (const std::string& path : files) {
    io::PcdData pcd;
    try {
      pcd = io::ReadPcdFile(path);
    } catch (const io::FormatError& e) {
      std::fprintf(stderr, "bench_real: %s\n", e.what());
      return 2;
    }
    std::vector<double> total, normals, segment, segment_cpu, fit, grasp;
    int objects = 0, fitted = 0;
    bool plane = false, has_grasp = false;
    for (long r = 0; r < reps; ++r) {
      CpuMonitor monitor;
      FrameBudget budget;
      budget.monitor = &monitor;
      pipeline.ProcessFrame(pcd.cloud, &result, budget).IgnoreError();
      segment_cpu.push_back(monitor.segment_ms());
      all_segment_cpu.push_back(monitor.segment_ms());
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
    const std::string name = std::filesystem::path(path).filename().string();
    if (pcd.header.has_label) {
      scores.push_back(ScoreScene(name.substr(0, name.size() - 4), pcd, result, pipeline.options(),
                                  detail, pictures));
    } else {
      unlabelled.push_back(path);
    }
    double max = 0.0;
    for (double v : total) max = std::max(max, v);
    all_median.push_back(Median(total));
    all_max.push_back(max);
    std::printf("%-36s %6s %7d %6d %5s %6.1fms %6.1fms %7.2f %7.2f %8.2f %7.2f %7.2f\n",
                name.c_str(), plane ? "yes" : "no", objects, fitted, has_grasp ? "yes" : "no",
                Median(total), max, Median(normals), Median(segment), Median(segment_cpu),
                Median(fit), Median(grasp));
  }
  double worst = 0.0;
  for (double v : all_max) worst = std::max(worst, v);
  std::printf(
      "\n(stage columns: medians in ms)\nover all %zu clouds: frame median of medians %.1f ms, "
      "worst frame %.1f ms; perception median %.2f ms; fit per fitted object median %.2f ms\n",
      files.size(), Median(all_median), worst, Median(perception), Median(fit_per_object));
  double segment_cpu_worst = 0.0;
  for (double v : all_segment_cpu) segment_cpu_worst = std::max(segment_cpu_worst, v);
  std::printf("segmentation CPU time (thread): median %.2f ms, max %.2f ms over all runs\n",
              Median(all_segment_cpu), segment_cpu_worst);
  for (const std::string& path : unlabelled) {
    const io::PcdData pcd = io::ReadPcdFile(path);
    pipeline.ProcessFrame(pcd.cloud, &result).IgnoreError();
    PrintObjects(std::filesystem::path(path).filename().string(), result);
  }
  PrintScores(scores);
  // The occluder join (segment.hpp, 2c5) and the colour edges (2a) on and off, per
  // labelled object.
  PipelineOptions no_join = options;
  no_join.segment.occluder_join = false;
  CompareWithout("occluder join (segment.occluder_join)", mosd, pipeline, result, no_join);
  PipelineOptions no_colour = options;
  no_colour.segment.colour_edge = 0.0;
  CompareWithout("colour edges (segment.colour_edge)", mosd, pipeline, result, no_colour);
  PipelineOptions no_stacked = options;
  no_stacked.segment.stacked_apart = false;
  CompareWithout("stacked apart (segment.stacked_apart)", mosd, pipeline, result, no_stacked);
  PipelineOptions no_seam = options;
  no_seam.segment.side_seam_deg = 0.0;
  CompareWithout("side seams (segment.side_seam_deg)", mosd, pipeline, result, no_seam);
  PipelineOptions stacked_extremes = options;
  stacked_extremes.segment.stacked_quantile = 0.0;
  CompareWithout("stacked heights by quantile (segment.stacked_quantile; off: the extremes)", mosd,
                 pipeline, result, stacked_extremes);
  PipelineOptions no_regions = options;
  no_regions.regions.enabled = false;
  CompareWithout("region pass (regions.enabled)", mosd, pipeline, result, no_regions);
  PipelineOptions no_under = options;
  no_under.regions.join = false;
  CompareWithout("join under (regions.join)", mosd, pipeline, result, no_under);
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
