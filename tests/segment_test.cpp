// Segmentation: touching boxes split at their concave seam, a cylinder seen from one side
// stays whole, the wall beside a table is not an object, the candidate band, determinism,
// unorganized input, no allocation.
#include "sqgrasp/segment.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "alloc_counter.hpp"
#include "perception_fixtures.hpp"
#include "sqgrasp/normals.hpp"
#include "sqgrasp/plane.hpp"

namespace sqgrasp {
namespace {

using testing::Orbit;
using testing::TestScene;

// Plane -> candidates -> normals -> segment, each workspace built once.
struct Stages {
  PlaneOptions plane_options;
  WorkspaceOptions workspace_options;
  NormalsOptions normals_options;
  SegmentOptions segment_options;
  PlaneWorkspace plane_ws{plane_options};
  CandidateMask mask{640 * 480};
  NormalsWorkspace normals_ws{normals_options, 640, 480};
  SegmentWorkspace segment_ws{640, 480, 32};
  PlaneResult plane;
  NormalsResult normals;
  SegmentResult segment;

  Status Run(const OrganizedCloud& cloud) {
    Status s = RunPlane(plane_options, PlaneInput{&cloud, nullptr}, plane_ws, &plane);
    if (!s.ok()) return s;
    s = MarkCandidates(workspace_options, cloud, plane, &mask);
    if (!s.ok()) return s;
    s = RunNormals(normals_options, NormalsInput{&cloud, mask.data()}, normals_ws, &normals);
    if (!s.ok()) return s;
    return RunSegment(
        segment_options,
        SegmentInput{&cloud, &mask, &normals, &plane.plane, workspace_options.max_height, &plane},
        segment_ws, &segment);
  }
};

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
