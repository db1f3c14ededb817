// Segmentation: touching boxes split at their concave seam, or of different colours at a
// weak step (the same colour, or no geometric cue, stays one), a cylinder seen from one side
// stays whole, the wall beside a table is not an object, the candidate band, determinism,
// unorganized input, no allocation; the contained-part rules on the synthetic Kinect's mug
// (its inside, floor, rim arcs and handle are one object from above and from the side) and
// screwdriver (the thin shaft joins the handle it touches, a block beside it stays apart);
// the occluder join (an object split by a pole in front is one, two behind it stay two); a
// bowl standing on its holder stays two objects (the contained-part merge keeps stacked
// objects apart).
#include "sqgrasp/perception/segment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

#include "alloc_counter.hpp"
#include "kinect_scene.hpp"
#include "perception_fixtures.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

using testing::KinectScene;
using testing::Orbit;
using testing::TestMug;
using testing::TestScene;

using Stages = testing::SegmentStages;

struct Rendered {
  OrganizedCloud cloud;
  std::vector<int> labels;
};

Rendered Render(const TestScene& scene, double distance, double elevation, double azimuth = -90) {
  Rendered r;
  scene.Render(Intrinsics{}, Orbit(Eigen::Vector3d::Zero(), distance, elevation, azimuth), &r.cloud,
               &r.labels, 1.4e-3);
  return r;
}

// The object best matching truth label `t`, and its IoU.
double BestIoU(const SegmentResult& s, const std::vector<int>& labels, int t) {
  double best = 0.0;
  for (int k = 0; k < s.object_count; ++k)
    best = std::max(best, testing::IoU(s.labels, k, labels, t));
  return best;
}

TEST(SegmentTest, TwoTouchingBoxesOfDifferentHeightsSplit) {
  // Side by side, touching along a face, backs aligned; the lower box is shallower, so the
  // taller box's side shows above and in front of it and meets its top and front in
  // concave seams (or, seen straight on, behind a depth step).
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.18), 1);
  scene.AddBox(0.05, 0.02, 0.0, Eigen::Vector3d(0.10, 0.06, 0.10), 2);
  for (double azimuth : {-90.0, -60.0, -120.0}) {
    const Rendered r = Render(scene, 0.9, 45.0, azimuth);
    Stages st;
    ASSERT_TRUE(st.Run(r.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.segment.object_count, 2) << azimuth;
    EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.85) << azimuth;
    EXPECT_GT(BestIoU(st.segment, r.labels, 2), 0.85) << azimuth;
  }
}

TEST(SegmentTest, FlushCoplanarBoxesHaveNoCue) {
  // Equal boxes touching face to face, seen from the front: tops and fronts are flush, so
  // nothing in the geometry separates them. This documents the limit (one object).
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.10), 1);
  scene.AddBox(0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.10), 2);
  const Rendered r = Render(scene, 0.9, 45.0);
  Stages st;
  ASSERT_TRUE(st.Run(r.cloud).ok());
  EXPECT_EQ(st.segment.object_count, 1);
}

// The rendered cloud with colour: label l's colour (the table's for labels without one),
// each pixel darkened by a shading that varies over the image and from pixel to pixel by
// up to half (chromaticity, which the colour edges compare, stays).
OrganizedCloud WithColour(const Rendered& r, const std::vector<Rgb>& colour_of_label) {
  OrganizedCloud c(r.cloud.width(), r.cloud.height(), /*with_rgb=*/true);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    c[i] = r.cloud[i];
    const int l = r.labels[i];
    const Rgb base = l >= 1 && l < static_cast<int>(colour_of_label.size()) ? colour_of_label[l]
                                                                            : Rgb{170, 140, 100};
    const double u = static_cast<double>(i % r.cloud.width()) / r.cloud.width();
    const double jitter = static_cast<double>((i * 2654435761u) % 1000) / 1000.0;
    const double shade = 0.5 + 0.3 * u + 0.2 * jitter;
    auto ch = [shade](std::uint8_t v) { return static_cast<std::uint8_t>(v * shade + 0.5); };
    c.rgb(i) = Rgb{ch(base.r), ch(base.g), ch(base.b)};
  }
  return c;
}

// Two boxes touching face to face, the second 6 mm lower and 3 mm farther back: steps
// smaller than max_depth_step, so depth alone sees one object from 30 and 60 degrees up.
TestScene SteppedTouchingBoxes() {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.10), 1);
  scene.AddBox(0.05, 0.003, 0.0, Eigen::Vector3d(0.10, 0.10, 0.094), 2);
  return scene;
}
constexpr double kSteppedElevations[] = {30.0, 60.0};

TEST(SegmentTest, TouchingBoxesOfDifferentColourSplitAtAWeakStep) {
  for (double elevation : kSteppedElevations) {
    const Rendered r = Render(SteppedTouchingBoxes(), 0.9, elevation);
    Stages depth_only;
    ASSERT_TRUE(depth_only.Run(r.cloud).ok());
    EXPECT_EQ(depth_only.segment.object_count, 1) << elevation;  // the limit of depth alone
    const OrganizedCloud coloured = WithColour(r, {Rgb{}, Rgb{200, 40, 40}, Rgb{40, 80, 200}});
    Stages st;
    ASSERT_TRUE(st.Run(coloured).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.segment.object_count, 2) << elevation;
    EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.85) << elevation;
    EXPECT_GT(BestIoU(st.segment, r.labels, 2), 0.85) << elevation;
    // Off: the colour is ignored.
    Stages off;
    off.segment_options.colour_edge = 0.0;
    ASSERT_TRUE(off.Run(coloured).ok());
    EXPECT_EQ(off.segment.object_count, 1) << elevation;
  }
}

TEST(SegmentTest, SameColourOrNoGeometricCueStaysOne) {
  // The same stepped pair in one colour (shaded unevenly) stays one, as without colour.
  for (double elevation : kSteppedElevations) {
    const Rendered stepped = Render(SteppedTouchingBoxes(), 0.9, elevation);
    Stages same;
    ASSERT_TRUE(same.Run(WithColour(stepped, {Rgb{}, Rgb{200, 40, 40}, Rgb{200, 40, 40}})).ok());
    EXPECT_EQ(same.segment.object_count, 1) << elevation;
    // A black colour plane (a source without colour) is depth alone.
    Stages black;
    ASSERT_TRUE(black.Run(WithColour(stepped, {Rgb{}, Rgb{}, Rgb{}})).ok());
    EXPECT_EQ(black.segment.object_count, 1) << elevation;
  }
  // Flush coplanar boxes of different colours: no geometric cue at all, and a colour edge
  // alone (print on a box) cuts nothing.
  TestScene flush;
  flush.AddTable(0.6, 0.4);
  flush.AddBox(-0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.10), 1);
  flush.AddBox(0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.10), 2);
  const Rendered r = Render(flush, 0.9, 45.0);
  Stages st;
  ASSERT_TRUE(st.Run(WithColour(r, {Rgb{}, Rgb{200, 40, 40}, Rgb{40, 80, 200}})).ok());
  EXPECT_EQ(st.segment.object_count, 1);
}

TEST(SegmentTest, CylinderSeenFromOneSideIsOneObject) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddCylinder(0.0, 0.0, 0.04, 0.15, 1);
  for (double elevation : {20.0, 45.0, 80.0}) {
    const Rendered r = Render(scene, 0.8, elevation);
    Stages st;
    ASSERT_TRUE(st.Run(r.cloud).ok());
    EXPECT_EQ(st.segment.object_count, 1) << elevation;
    EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.9) << elevation;
  }
}

TEST(SegmentTest, WallLargerThanTableIsNotAnObject) {
  TestScene scene;
  scene.AddTable(0.3, 0.2);
  scene.AddBox(0.0, 0.0, 0.5, Eigen::Vector3d(0.08, 0.06, 0.12), 1);
  scene.AddWall(Eigen::Vector3d(0.0, 0.5, 0.2), Eigen::Vector3d(0, -1, 0), 2.0, 1.5, 2);
  const Rendered r = Render(scene, 0.9, 30.0);
  Stages st;
  ASSERT_TRUE(st.Run(r.cloud).ok());
  ASSERT_EQ(st.segment.object_count, 1);
  EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.85);
  // The wall meets the table's plane along its back edge, so its foot is on the table's
  // footprint; it is dropped as standing on the footprint's edge, not over it.
  EXPECT_EQ(st.segment.dropped_tall, 1);
}

TEST(SegmentTest, SpansAndBoundsMatchLabels) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.15, 0.0, 0.2, Eigen::Vector3d(0.08, 0.08, 0.1), 1);
  scene.AddSphere(0.12, 0.0, 0.05, 2);
  const Rendered r = Render(scene, 0.9, 50.0);
  Stages st;
  ASSERT_TRUE(st.Run(r.cloud).ok());
  ASSERT_EQ(st.segment.object_count, 2);
  EXPECT_GE(st.segment.objects[0].count, st.segment.objects[1].count);  // biggest first
  for (int k = 0; k < 2; ++k) {
    const ObjectSpan& o = st.segment.objects[k];
    for (int j = 0; j < o.count; ++j) {
      const int i = st.segment.pixel_indices[o.offset + j];
      ASSERT_EQ(st.segment.labels[i], k);
      const int u = i % 640, v = i / 640;
      ASSERT_TRUE(u >= o.bbox_px[0] && u <= o.bbox_px[2] && v >= o.bbox_px[1] && v <= o.bbox_px[3]);
    }
  }
}

TEST(SegmentTest, DeterministicAndAllocationFree) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.05, 0.0, 0.0, Eigen::Vector3d(0.10, 0.10, 0.18), 1);
  scene.AddBox(0.05, 0.02, 0.0, Eigen::Vector3d(0.10, 0.06, 0.10), 2);
  scene.AddCylinder(0.0, 0.15, 0.03, 0.1, 3);
  const Rendered r = Render(scene, 0.9, 45.0);
  Stages st;
  ASSERT_TRUE(st.Run(r.cloud).ok());
  std::vector<std::int32_t> first(st.segment.labels, st.segment.labels + 640 * 480);
  const SegmentInput in{&r.cloud, &st.mask, &st.normals, &st.plane.plane};
  testing::AllocationScope scope;
  const Status s = RunSegment(st.segment_options, in, st.segment_ws, &st.segment);
  const Status m = MarkCandidates(st.workspace_options, r.cloud, st.plane, &st.mask);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
  EXPECT_TRUE(m.ok());
  EXPECT_EQ(std::memcmp(first.data(), st.segment.labels, first.size() * sizeof(std::int32_t)), 0);
}

TEST(SegmentTest, ColourEdgesAreDeterministicAndAllocationFree) {
  const Rendered r = Render(SteppedTouchingBoxes(), 0.9, kSteppedElevations[0]);
  const OrganizedCloud coloured = WithColour(r, {Rgb{}, Rgb{200, 40, 40}, Rgb{40, 80, 200}});
  Stages st;
  ASSERT_TRUE(st.Run(coloured).ok());
  ASSERT_EQ(st.segment.object_count, 2);
  std::vector<std::int32_t> first(st.segment.labels, st.segment.labels + 640 * 480);
  const SegmentInput in{&coloured, &st.mask, &st.normals, &st.plane.plane};
  testing::AllocationScope scope;
  const Status s = RunSegment(st.segment_options, in, st.segment_ws, &st.segment);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(std::memcmp(first.data(), st.segment.labels, first.size() * sizeof(std::int32_t)), 0);
}

// The flood fill takes the pixels at least convexity_offset_px + 2 from the frame's edges on
// an inlined path without bounds tests, the rest on the general one. The coloured stepped
// boxes cut by the frame's left and top edges segment the same, pixel for pixel, as the same
// frame shifted 8 pixels right and down (NaN where nothing was, the same normals), where
// every pixel the first frame has at its edges lies inside.
TEST(SegmentTest, PixelsAtTheFrameEdgesSegmentAsThoseInside) {
  constexpr int W = 640, H = 480, kShift = 8, kCut = 6;
  const Rendered r = Render(SteppedTouchingBoxes(), 0.9, 30.0);
  const OrganizedCloud coloured = WithColour(r, {Rgb{}, Rgb{200, 40, 40}, Rgb{40, 80, 200}});
  int u0 = W, u1 = -1, v0 = H, v1 = -1;
  for (int i = 0; i < W * H; ++i) {
    if (r.labels[i] != 1 && r.labels[i] != 2) continue;
    u0 = std::min(u0, i % W), u1 = std::max(u1, i % W);
    v0 = std::min(v0, i / W), v1 = std::max(v1, i / W);
  }
  ASSERT_LT(u0, u1);
  // `edge`: the frame from kCut pixels into the boxes on (they reach its left and top edges,
  // not the others); `inside`: edge moved by kShift.
  const int cu = u0 + kCut, cv = v0 + kCut;
  ASSERT_LT(u1 - cu + kShift, W);
  ASSERT_LT(v1 - cv + kShift, H);
  OrganizedCloud edge(W, H, true), inside(W, H, true);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const bool in = u + cu < W && v + cv < H;
      edge.at(u, v) = in ? coloured.at(u + cu, v + cv) : NanPoint();
      edge.rgb(v * W + u) = in ? coloured.rgb((v + cv) * W + u + cu) : Rgb{};
    }
  }
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const bool in = u >= kShift && v >= kShift;
      inside.at(u, v) = in ? edge.at(u - kShift, v - kShift) : NanPoint();
      inside.rgb(v * W + u) = in ? edge.rgb((v - kShift) * W + u - kShift) : Rgb{};
    }
  }
  // One plane for both, the candidates by height and range alone (no footprint: the pinhole
  // would see the shift), the edge frame's normals moved with it.
  Stages st;
  st.workspace_options.require_footprint = false;
  ASSERT_TRUE(st.Run(edge).ok()) << st.segment.status.reason();
  CandidateMask inside_mask(W * H);
  ASSERT_TRUE(MarkCandidates(st.workspace_options, inside, st.plane, &inside_mask).ok());
  ASSERT_EQ(inside_mask.count(), st.mask.count());
  std::vector<Point3f> moved(static_cast<std::size_t>(W) * H, NanPoint());
  for (int v = kShift; v < H; ++v) {
    for (int u = kShift; u < W; ++u) {
      moved[v * W + u] = st.normals.normals[(v - kShift) * W + u - kShift];
      ASSERT_EQ(inside_mask.data()[v * W + u], st.mask.data()[(v - kShift) * W + u - kShift]);
    }
  }
  NormalsResult inside_normals = st.normals;
  inside_normals.normals = moved.data();
  SegmentWorkspace inside_ws(W, H, 32);
  SegmentResult moved_result;
  const SegmentInput in{&inside, &inside_mask, &inside_normals, &st.plane.plane,
                        st.workspace_options.max_height};
  ASSERT_TRUE(RunSegment(st.segment_options, in, inside_ws, &moved_result).ok());
  const SegmentResult& a = st.segment;
  const SegmentResult& b = moved_result;
  ASSERT_GE(a.object_count, 2);  // the colour edge splits the boxes
  EXPECT_EQ(a.object_count, b.object_count);
  EXPECT_EQ(a.regions, b.regions);
  EXPECT_EQ(a.merged_small, b.merged_small);
  EXPECT_EQ(a.dropped_small, b.dropped_small);
  EXPECT_EQ(a.dropped_fragments, b.dropped_fragments);
  EXPECT_EQ(a.joined_occluded, b.joined_occluded);
  int at_edge = 0;  // object pixels of `edge` the general path takes
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const int la = a.labels[v * W + u];
      at_edge += la >= 0 && (u < st.segment_options.convexity_offset_px + 2 ||
                             v < st.segment_options.convexity_offset_px + 2);
      if (u + kShift < W && v + kShift < H) {
        ASSERT_EQ(la, b.labels[(v + kShift) * W + u + kShift]) << u << " " << v;
      }
    }
  }
  EXPECT_GT(at_edge, 100);
}

// The passes visit the candidates alone and reset the last frame's labels: one workspace
// after another scene gives the label image a fresh workspace gives (-1 off the objects).
TEST(SegmentTest, WorkspaceReuseLeavesNoStaleLabels) {
  TestScene a;
  a.AddTable(0.6, 0.4);
  a.AddBox(-0.15, 0.0, 0.2, Eigen::Vector3d(0.08, 0.08, 0.1), 1);
  a.AddSphere(0.12, 0.0, 0.05, 2);
  TestScene b;
  b.AddTable(0.6, 0.4);
  b.AddCylinder(0.1, 0.1, 0.03, 0.1, 1);
  const Rendered ra = Render(a, 0.9, 50.0), rb = Render(b, 0.8, 40.0);
  Stages reused, fresh;
  ASSERT_TRUE(reused.Run(ra.cloud).ok());
  ASSERT_TRUE(reused.Run(rb.cloud).ok());
  ASSERT_TRUE(fresh.Run(rb.cloud).ok());
  ASSERT_EQ(reused.segment.object_count, fresh.segment.object_count);
  ASSERT_GE(fresh.segment.object_count, 1);
  int off_objects = 0;
  for (int i = 0; i < 640 * 480; ++i) {
    ASSERT_EQ(reused.segment.labels[i], fresh.segment.labels[i]) << "pixel " << i;
    off_objects += fresh.segment.labels[i] == -1;
  }
  EXPECT_GT(off_objects, 200000);
}

// The sensor model the synthetic-Kinect cases here were tuned on (every defect on); the
// calibrated default (issue 17) loses mug rims and insides (bench_perception), which is the
// segmentation's to handle.
SensorOptions TunedSensor() { return SensorOptions::KinectV1Uncalibrated(); }

// Segments a mug on a table seen from 0.95 m with `options`; the object count and the
// best IoU with the mug.
std::pair<int, double> SegmentMug(const SegmentOptions& options, double elevation, double yaw,
                                  std::uint64_t seed) {
  KinectScene ks;
  ks.Add(ObjectKind::kMug, Shape::Mug(TestMug()), 0.0, 0.0, 0.4);
  EXPECT_TRUE(ks.Render(0.95, elevation, yaw, TunedSensor(), seed).ok());
  Stages st;
  st.segment_options = options;
  EXPECT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
  return {st.segment.object_count, ks.BestIoU(st.segment, 0)};
}

TEST(SegmentTest, MugFromAboveRimArcsJoin) {
  // Seen from above the rim is a ring a few pixels wide that breaks into arcs; the handle
  // hangs below the rim and grows with one of them, which then sticks out of every
  // footprint: half inside the others' footprints and touching them, or inside but for a
  // thin protrusion (the handle), it joins.
  const auto [count, iou] = SegmentMug(SegmentOptions{}, 85.0, 300.0, 5);
  EXPECT_EQ(count, 1);
  EXPECT_GT(iou, 0.9);
  SegmentOptions off;
  off.touching_share = 1.01;  // never
  off.thin_part_width = 0.0;
  EXPECT_EQ(SegmentMug(off, 85.0, 300.0, 5).first, 2);
  // From 78 degrees the handle grows with a short piece of the rim: what of it lies
  // outside the mug's footprint is a strip the handle's width across.
  EXPECT_EQ(SegmentMug(SegmentOptions{}, 78.0, 30.0, 3).first, 1);
  SegmentOptions no_thin;
  no_thin.thin_part_width = 0.0;
  EXPECT_EQ(SegmentMug(no_thin, 78.0, 30.0, 3).first, 2);
}

TEST(SegmentTest, MugFloorInTheBaseBandJoins) {
  // The floor of the mug lies 8 mm above the table, in the base band: it grows as low
  // regions, which join the mug as contained parts.
  const double with = SegmentMug(SegmentOptions{}, 85.0, 30.0, 3).second;
  SegmentOptions off;
  off.min_low_part_pixels = 1 << 24;  // no low region is ever considered
  const double without = SegmentMug(off, 85.0, 30.0, 3).second;
  EXPECT_GT(with, 0.95);
  EXPECT_GT(with, without + 0.01);
}

TEST(SegmentTest, MugFromTheSideOuterWallAndInsideJoin) {
  // From the side the outer wall covers the near half of the mug's circle and the inside
  // (back wall and floor) the far half: their footprints together are round.
  const auto [count, iou] = SegmentMug(SegmentOptions{}, 55.0, 300.0, 5);
  EXPECT_EQ(count, 1);
  EXPECT_GT(iou, 0.9);
  SegmentOptions off;
  off.round_min_arc_deg = 0.0;
  EXPECT_EQ(SegmentMug(off, 55.0, 300.0, 5).first, 2);
}

TEST(SegmentTest, ContainedPartMergeIsDeterministicAndAllocationFree) {
  // A mug from above and a screwdriver beside it exercise every contained-part rule.
  ScrewdriverShape sd;
  KinectScene ks;
  ks.Add(ObjectKind::kMug, Shape::Mug(TestMug()), 0.0, 0.0, 0.4);
  ks.Add(ObjectKind::kScrewdriver, Shape::Screwdriver(sd), 0.02, 0.1, 0.3);
  ASSERT_TRUE(ks.Render(0.95, 80.0, 30.0, TunedSensor(), 3).ok());
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok());
  EXPECT_GT(st.segment.merged_small, 0);
  std::vector<std::int32_t> first(st.segment.labels, st.segment.labels + 640 * 480);
  const SegmentInput in = st.Input(ks.frame.cloud);
  testing::AllocationScope scope;
  const Status s = RunSegment(st.segment_options, in, st.segment_ws, &st.segment);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(std::memcmp(first.data(), st.segment.labels, first.size() * sizeof(std::int32_t)), 0);
}

TEST(SegmentTest, WorkspaceReusedAcrossFramesSegmentsEachAsAFreshOne) {
  // The contained-part merge remembers its rules' answers per pair of slots for as long as
  // neither group changes: frames that reuse the slots of another frame before them must
  // get nothing of it.
  ScrewdriverShape sd;
  KinectScene above, side;
  above.Add(ObjectKind::kMug, Shape::Mug(TestMug()), 0.0, 0.0, 0.4);
  above.Add(ObjectKind::kScrewdriver, Shape::Screwdriver(sd), 0.02, 0.1, 0.3);
  ASSERT_TRUE(above.Render(0.95, 80.0, 30.0, TunedSensor(), 3).ok());
  side.Add(ObjectKind::kMug, Shape::Mug(TestMug()), 0.0, 0.0, 0.4);
  ASSERT_TRUE(side.Render(0.9, 55.0, 300.0, TunedSensor(), 5).ok());
  const OrganizedCloud* clouds[2] = {&above.frame.cloud, &side.frame.cloud};
  std::vector<std::int32_t> fresh_labels[2];
  int fresh_merged[2] = {0, 0};
  for (int f = 0; f < 2; ++f) {
    Stages fresh;
    ASSERT_TRUE(fresh.Run(*clouds[f]).ok());
    EXPECT_GT(fresh.segment.merged_small, 0);
    fresh_labels[f].assign(fresh.segment.labels, fresh.segment.labels + 640 * 480);
    fresh_merged[f] = fresh.segment.merged_small;
  }
  Stages shared;
  for (int f : {0, 1, 0, 1}) {
    ASSERT_TRUE(shared.Run(*clouds[f]).ok());
    EXPECT_EQ(shared.segment.merged_small, fresh_merged[f]) << f;
    EXPECT_EQ(std::memcmp(fresh_labels[f].data(), shared.segment.labels,
                          fresh_labels[f].size() * sizeof(std::int32_t)),
              0)
        << f;
  }
}

TEST(SegmentTest, BlockTouchingACylinderStaysApart) {
  // The cylinder's footprint is round and the block touches it: the round-footprint rule
  // must not join them (the block lies outside the cylinder's circle).
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddCylinder(0.0, 0.0, 0.045, 0.12, 1);
  scene.AddBox(0.065, 0.0, 0.3, Eigen::Vector3d(0.04, 0.04, 0.07), 2);
  for (double azimuth : {-90.0, -45.0, -135.0}) {
    const Rendered r = Render(scene, 0.9, 50.0, azimuth);
    Stages st;
    ASSERT_TRUE(st.Run(r.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.segment.object_count, 2) << azimuth;
    EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.85) << azimuth;
    EXPECT_GT(BestIoU(st.segment, r.labels, 2), 0.85) << azimuth;
  }
}

TEST(SegmentTest, MugHandleIsAThinPart) {
  // Seen from low the handle is cut off from the wall by concave junctions; its footprint
  // is a strip the tube's width across, too narrow to stand alone.
  const auto [count, iou] = SegmentMug(SegmentOptions{}, 40.0, 30.0, 3);
  EXPECT_EQ(count, 1);
  EXPECT_GT(iou, 0.9);
  SegmentOptions off;
  off.thin_part_width = 0.0;
  EXPECT_EQ(SegmentMug(off, 40.0, 30.0, 3).first, 2);
}

TEST(SegmentTest, ThinShaftJoinsItsHandleNotTheBlockBesideIt) {
  // A screwdriver lying on the table: the shaft (6 mm across) meets the handle's end face
  // in a concave corner, so it grows as a region of its own; nothing that narrow stands
  // alone beside an object it touches. A block beside the screwdriver stays an object.
  ScrewdriverShape sd;
  sd.handle_radius = 0.015;
  sd.handle_length = 0.1;
  sd.shaft_radius = 0.003;
  sd.shaft_length = 0.12;
  KinectScene ks;
  ks.Add(ObjectKind::kScrewdriver, Shape::Screwdriver(sd), 0.0, 0.0, 0.0);
  ks.Add(ObjectKind::kBox, Shape::Superellipsoid({Eigen::Vector3d(0.03, 0.03, 0.04), 0.1, 0.1}),
         -0.05, 0.06, 0.0);
  ASSERT_TRUE(ks.Render(0.8, 60.0, 10.0, TunedSensor(), 9).ok());
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
  EXPECT_EQ(st.segment.object_count, 2);
  EXPECT_GT(ks.BestIoU(st.segment, 0), 0.85);
  EXPECT_GT(ks.BestIoU(st.segment, 1), 0.85);
  // Without the thin-part rule the shaft is an object of its own.
  Stages off;
  off.segment_options.thin_part_width = 0.0;
  ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
  EXPECT_EQ(off.segment.object_count, 3);
}

TEST(SegmentTest, ObjectStandingOnAnotherStaysApart) {
  // A wide cylinder (a bowl, 12 cm across) standing on a narrow one (its holder, 7 cm):
  // the holder lies inside the bowl's footprint and no higher than its top, as the inside of
  // a mug lies in its outer wall, but all of it lies below the bowl. The concave seam under
  // the bowl's rim cuts the two apart in region growing; the contained-part merge must not
  // join them again.
  for (const double elevation : {30.0, 45.0, 60.0}) {
    KinectScene ks;
    ks.Add(ObjectKind::kCylinder,
           Shape::Superellipsoid({Eigen::Vector3d(0.035, 0.035, 0.04), 0.1, 1.0}), 0.0, 0.0, 0.0);
    ks.Add(ObjectKind::kCylinder,
           Shape::Superellipsoid({Eigen::Vector3d(0.06, 0.06, 0.03), 0.1, 1.0}), 0.0, 0.0, 0.0,
           0.08);
    ASSERT_TRUE(ks.Render(0.8, elevation, 0.0, SensorOptions{}, 3).ok());
    Stages st;
    ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.segment.object_count, 2) << elevation;
    EXPECT_GT(ks.BestIoU(st.segment, 0), 0.9) << elevation;
    EXPECT_GT(ks.BestIoU(st.segment, 1), 0.9) << elevation;
    // Without the rule the holder is taken for a part inside the bowl.
    Stages off;
    off.segment_options.stacked_apart = false;
    ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
    EXPECT_EQ(off.segment.object_count, 1) << elevation;
  }
  SegmentOptions bad;
  bad.stacked_min_height = -0.01;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(SegmentTest, BoxOnABoxStaysApartByItsHeightQuantiles) {
  // Two pairs of bench_perception's stacked family that the contained-part merge joined: a
  // box lying turned on a box, seen from 0.7 and 1 m. Region growing gives the upper box a
  // few pixels of the lower one at its edges and the far frame's depth noise spreads both
  // boxes' heights, so the upper one's lowest point lies 1.5 to 2 cm below the lower one's
  // highest; their height quantiles (segment.stacked_quantile) do not.
  struct Pair {
    Eigen::Vector3d lower, upper;  // half sizes, m
    double lx, ly, lyaw, ux, uy, uyaw, base;
    double distance, elevation, yaw;
  };
  const Pair pairs[] = {
      {{0.0446, 0.0387, 0.0234},
       {0.0463, 0.0352, 0.0262},
       0.067,
       -0.0009,
       81.5,
       0.0697,
       -0.0158,
       -121.2,
       0.0467,
       0.698,
       33.2,
       89.1},
      {{0.0381, 0.024, 0.032},
       {0.0207, 0.051, 0.0331},
       -0.1161,
       -0.0747,
       166.8,
       -0.1222,
       -0.072,
       143.7,
       0.064,
       1.035,
       52.5,
       163.0},
  };
  int apart = 0, apart_off = 0;
  for (const Pair& p : pairs) {
    for (const double d_elevation : {0.0, 5.0}) {
      for (const std::uint64_t seed : {2u}) {
        KinectScene ks;
        ks.AddBox(p.lower, p.lx, p.ly, p.lyaw * kPi / 180.0);
        ks.AddBox(p.upper, p.ux, p.uy, p.uyaw * kPi / 180.0, p.base);
        ASSERT_TRUE(
            ks.Render(p.distance, p.elevation + d_elevation, p.yaw, SensorOptions{}, seed).ok());
        Stages st;
        ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
        Stages off;
        off.segment_options.stacked_quantile = 0.0;
        ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
        const bool on_ok = ks.BestIoU(st.segment, 0) > 0.8 && ks.BestIoU(st.segment, 1) > 0.8;
        const bool off_ok = ks.BestIoU(off.segment, 0) > 0.8 && ks.BestIoU(off.segment, 1) > 0.8;
        EXPECT_TRUE(on_ok) << &p - pairs << " " << d_elevation;
        apart += on_ok;
        apart_off += off_ok;
      }
    }
  }
  // With the extremes (the rule before): one object in 3 of the 4 views.
  EXPECT_EQ(apart, 4);
  EXPECT_LE(apart_off, 2);
  SegmentOptions bad;
  bad.stacked_quantile = 0.5;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(SegmentTest, BoxTurnedOnABoxSplitsAtTheSideSeam) {
  // A box 11.5 x 6.1 x 4 cm lying across a box 4.1 x 5.9 x 9.4 cm standing on end, turned
  // 10 degrees against it (a pair of bench_perception's stacked family that region growing
  // joined): the upper box hides the lower one's top, and where the upper box's sides meet
  // the lower box's sides there is no depth step and no concave valley, only the turn of
  // the normals about the vertical. Region growing cuts there with the side seams.
  int apart = 0, apart_off = 0;
  for (const double elevation : {50.0, 55.0}) {
    for (const double yaw : {160.0, 180.0}) {
      KinectScene ks;
      ks.AddBox(Eigen::Vector3d(0.0206, 0.0293, 0.0469), 0.123, -0.0156, 35.3 * kPi / 180.0);
      ks.AddBox(Eigen::Vector3d(0.0577, 0.0307, 0.0201), 0.1288, -0.0229, 25.6 * kPi / 180.0,
                0.0938);
      ASSERT_TRUE(ks.Render(0.864, elevation, yaw, SensorOptions{}, 7).ok());
      Stages st;
      ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
      const bool split = ks.BestIoU(st.segment, 0) > 0.8 && ks.BestIoU(st.segment, 1) > 0.8;
      Stages off;
      off.segment_options.side_seam_deg = 0.0;
      ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
      const bool split_off = ks.BestIoU(off.segment, 0) > 0.8 && ks.BestIoU(off.segment, 1) > 0.8;
      EXPECT_TRUE(split) << elevation << " " << yaw;
      apart += split;
      apart_off += split_off;
    }
  }
  // Without the side seams: one object in 2 of the 4 views.
  EXPECT_EQ(apart, 4);
  EXPECT_LE(apart_off, 2);
  SegmentOptions bad;
  bad.side_seam_deg = -1.0;
  EXPECT_FALSE(bad.Validate().ok());
}

// A flat table 1 m below a camera looking straight down, with `height(u, v)` above it.
template <typename Height>
OrganizedCloud TableFrame(Height height) {
  OrganizedCloud cloud(640, 480, false);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const double z = 1.0 - height(u, v);
      cloud.at(u, v) =
          Eigen::Vector3f(static_cast<float>((u - 319.5) / 525.0 * z),
                          static_cast<float>((v - 239.5) / 525.0 * z), static_cast<float>(z));
    }
  }
  return cloud;
}

// An object behind a pole standing in front of it, split into two pieces that do not
// touch (step 2c5): a box (flat front) and a cylinder (curved side) are one object each;
// without the occluder join they are two.
TEST(SegmentTest, ObjectSplitByAnOccluderInFrontJoins) {
  for (const bool cylinder : {false, true}) {
    TestScene scene;
    scene.AddTable(0.6, 0.4);
    if (cylinder) {
      scene.AddCylinder(0.0, 0.10, 0.08, 0.14, 1);
    } else {
      scene.AddBox(0.0, 0.06, 0.0, Eigen::Vector3d(0.20, 0.06, 0.12), 1);
    }
    scene.AddCylinder(0.0, -0.10, 0.01, 0.30, 2);  // the pole, nearer the camera
    const Rendered r = Render(scene, 0.9, 30.0);
    Stages joined;
    ASSERT_TRUE(joined.Run(r.cloud).ok()) << joined.segment.status.reason();
    EXPECT_GT(BestIoU(joined.segment, r.labels, 1), 0.9) << cylinder;
    EXPECT_GT(BestIoU(joined.segment, r.labels, 2), 0.8) << cylinder;
    EXPECT_GE(joined.segment.joined_occluded, 1) << cylinder;
    Stages apart;
    apart.segment_options.occluder_join = false;
    ASSERT_TRUE(apart.Run(r.cloud).ok());
    EXPECT_LT(BestIoU(apart.segment, r.labels, 1), 0.8) << cylinder;
  }
}

// Two boxes behind the pole, one to each side of it at different depths: two objects.
TEST(SegmentTest, ObjectsAtDifferentDepthsBehindAnOccluderStayApart) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.065, 0.04, 0.0, Eigen::Vector3d(0.12, 0.06, 0.12), 1);
  scene.AddBox(0.065, 0.12, 0.0, Eigen::Vector3d(0.12, 0.06, 0.12), 2);
  scene.AddCylinder(0.0, -0.10, 0.02, 0.22, 3);
  const Rendered r = Render(scene, 0.9, 35.0);
  Stages st;
  ASSERT_TRUE(st.Run(r.cloud).ok()) << st.segment.status.reason();
  EXPECT_GT(BestIoU(st.segment, r.labels, 1), 0.85);
  EXPECT_GT(BestIoU(st.segment, r.labels, 2), 0.85);
  EXPECT_EQ(st.segment.joined_occluded, 0);
}

TEST(SegmentTest, AdversarialFramesHitTheBoundsAndSaySo) {
  // Hundreds of nested square rings (every one inside the others' footprints) and a
  // checkerboard of about 800 tiles: more parts than the contained-part merge has slots,
  // more touching pairs than the pair table holds. Both still segment, without
  // allocating, and say that a bound was reached (tools/bench_worst times them).
  const OrganizedCloud rings = TableFrame([](int u, int v) {
    const int r = std::max(std::abs(u - 320), std::abs(v - 240));
    return r < 14 || r >= 238 ? 0.0 : (((r - 14) / 2) % 2 ? 0.036 : 0.02);
  });
  const OrganizedCloud board = TableFrame([](int u, int v) {
    if (u <= 60 || u >= 580 || v <= 40 || v >= 440) return 0.0;
    return (u / 16 + v / 16) % 2 ? 0.02 : 0.036;
  });
  Stages stages;
  for (const OrganizedCloud* cloud : {&rings, &board}) {
    ASSERT_TRUE(stages.Run(*cloud).ok());  // warm up: the first frame may size nothing
    testing::AllocationScope scope;
    const Status s = stages.Run(*cloud);
    EXPECT_EQ(scope.count(), 0u);
    ASSERT_TRUE(s.ok()) << s.reason();
    EXPECT_TRUE(stages.segment.merge_overflow);
    EXPECT_GT(stages.segment.regions, 100);
    EXPECT_GE(stages.segment.object_count, 1);
    EXPECT_LE(stages.segment.object_count, 32);
  }
}

TEST(SegmentTest, UnorganizedInputHasAReason) {
  OrganizedCloud flat(1000, 1, false);
  CandidateMask mask(1000);
  NormalsResult normals;
  SegmentWorkspace ws(640, 480, 8);
  SegmentResult result;
  const Status s =
      RunSegment(SegmentOptions{}, SegmentInput{&flat, &mask, &normals, nullptr}, ws, &result);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.reason()).find("organized"), std::string::npos);
}

}  // namespace
}  // namespace sqgrasp
