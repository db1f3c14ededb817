// Grid normals: a plane, a cylinder seen from one side, a box in front of a wall (depth
// edge), the mask, the workspace's radius, unorganized input, no allocation.
#include "sqgrasp/perception/normals.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "perception_fixtures.hpp"

namespace sqgrasp::testing {
namespace {

TEST(NormalsTest, PlaneNormalsPointToCamera) {
  TestScene scene;
  scene.AddTable(1.0, 1.0);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 50.0), 1.4e-3);
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, nullptr}, ws, &result).ok());
  const Eigen::Vector3f up_C =
      (r.X_WC.linear().transpose() * Eigen::Vector3d::UnitZ()).cast<float>();
  int n = 0, good = 0;
  for (int v = 10; v < 470; v += 7) {
    for (int u = 10; u < 630; u += 7) {
      const Point3f& nrm = result.normals[v * 640 + u];
      if (std::isnan(nrm.x())) continue;
      ++n;
      good += std::acos(std::min(1.0f, nrm.dot(up_C))) < 3.0f * kPi / 180;
    }
  }
  EXPECT_GT(n, 5000);
  EXPECT_GT(good, 0.99 * n);  // noise 1.4 mm at 1 m: smoothing keeps them within 3 degrees
}

TEST(NormalsTest, CylinderSeenFromOneSideHasRadialNormals) {
  TestScene scene;
  scene.AddCylinder(0.0, 0.0, 0.05, 0.2, 1);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d(0, 0, 0.1), 0.7, 10.0));
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, nullptr}, ws, &result).ok());
  const RigidTransform X_CW = r.X_WC.inverse();
  int n = 0, good = 0;
  for (int i = 0; i < 640 * 480; ++i) {
    if (r.labels[i] != 1 || std::isnan(result.normals[i].x())) continue;
    const Eigen::Vector3d p_W = r.X_WC * r.cloud[i].cast<double>();
    if (p_W.z() < 0.02 || p_W.z() > 0.18) continue;  // side wall only
    const Eigen::Vector3d radial_W(p_W.x(), p_W.y(), 0.0);
    const Eigen::Vector3d truth_C = X_CW.linear() * radial_W.normalized();
    // Away from the silhouette, where the wall turns away from the camera.
    if (truth_C.dot(-r.cloud[i].cast<double>().normalized()) < 0.5) continue;
    ++n;
    good += AngleBetween(result.normals[i].cast<double>(), truth_C) < 5.0 * kPi / 180;
  }
  EXPECT_GT(n, 1000);
  EXPECT_GT(good, 0.97 * n);
}

TEST(NormalsTest, DepthEdgeDoesNotBendTheFrontFace) {
  // A box face 0.3 m in front of a wall: the face's normals stay its own up to its edge.
  TestScene scene;
  scene.AddWall(Eigen::Vector3d(0, 0.4, 0), Eigen::Vector3d(0, -1, 0), 2.0, 2.0, 2);
  scene.AddBox(0.0, 0.0, 0.0, Eigen::Vector3d(0.2, 0.1, 0.2), 1);
  Rendered r;
  r.X_WC = testing::LookAt(Eigen::Vector3d(0, -0.8, 0.1), Eigen::Vector3d(0, 0, 0.1));
  scene.Render(Intrinsics{}, r.X_WC, &r.cloud, &r.labels);
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, nullptr}, ws, &result).ok());
  const Eigen::Vector3d face_C = r.X_WC.linear().transpose() * Eigen::Vector3d(0, -1, 0);
  int n = 0, good = 0;
  for (int i = 0; i < 640 * 480; ++i) {
    if (r.labels[i] != 1 || std::isnan(result.normals[i].x())) continue;
    ++n;
    good += AngleBetween(result.normals[i].cast<double>(), face_C) < 2.0 * kPi / 180;
  }
  EXPECT_GT(n, 10000);
  EXPECT_GT(good, 0.995 * n);
}

TEST(NormalsTest, MaskLimitsTheOutput) {
  TestScene scene;
  scene.AddTable(1.0, 1.0);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 50.0));
  std::vector<std::uint8_t> mask(640 * 480, 0);
  for (int v = 100; v < 200; ++v)
    for (int u = 100; u < 200; ++u) mask[v * 640 + u] = 1;
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, mask.data()}, ws, &result).ok());
  EXPECT_EQ(result.computed, 100 * 100);
  EXPECT_TRUE(std::isnan(result.normals[50 * 640 + 50].x()));
}

// The work covers the mask's bounding box only: the normals inside equal those of a run
// that looks at the whole frame (same mask applied after), and a second run with another
// mask leaves none of the first run's normals behind.
TEST(NormalsTest, MaskBoxMatchesTheWholeFrameAndLeavesNothingStale) {
  TestScene scene;
  scene.AddTable(1.0, 1.0);
  scene.AddBox(0.0, 0.0, 0.05, Eigen::Vector3d(0.1, 0.1, 0.1), 1);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 50.0), 1.4e-3);
  auto box_mask = [](int u0, int v0, int u1, int v1) {
    std::vector<std::uint8_t> mask(640 * 480, 0);
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) mask[v * 640 + u] = 1;
    return mask;
  };
  const std::vector<std::uint8_t> first = box_mask(100, 80, 260, 200);
  const std::vector<std::uint8_t> second = box_mask(300, 250, 420, 400);
  // The reference: the same masked smoothing, computed over the whole frame (a mask that
  // also has its two corner pixels set, where the cloud is NaN-free table or not: only
  // its bounding box changes) -- compared only inside `second`.
  std::vector<std::uint8_t> wide = second;
  wide[0] = 1;
  wide[640 * 480 - 1] = 1;
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480), ws_wide(options, 640, 480);
  NormalsResult a, b, ref;
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, first.data()}, ws, &a).ok());
  EXPECT_GT(a.computed, 10000);
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, second.data()}, ws, &b).ok());
  ASSERT_TRUE(RunNormals(options, NormalsInput{&r.cloud, wide.data()}, ws_wide, &ref).ok());
  int compared = 0;
  for (int i = 0; i < 640 * 480; ++i) {
    if (!second[i]) {
      EXPECT_TRUE(std::isnan(b.normals[i].x())) << "stale normal at pixel " << i;
      continue;
    }
    if (std::isnan(ref.normals[i].x())) {
      EXPECT_TRUE(std::isnan(b.normals[i].x()));
      continue;
    }
    ++compared;
    EXPECT_NEAR(b.normals[i].dot(ref.normals[i]), 1.0f, 1e-5f) << "pixel " << i;
  }
  EXPECT_GT(compared, 10000);
}

// The summed-area rows live in a ring sized for the workspace's smoothing radius: a larger
// radius is refused, the radius it was made for (and a smaller one) runs.
TEST(NormalsTest, WorkspaceSizedForASmallerRadiusRefusesALargerOne) {
  TestScene scene;
  scene.AddTable(1.0, 1.0);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 50.0), 1.4e-3);
  NormalsOptions small;
  small.smoothing_radius = 2;
  NormalsOptions large;
  large.smoothing_radius = 6;
  NormalsOptions smaller;
  smaller.smoothing_radius = 1;
  NormalsWorkspace ws(small, 640, 480);
  NormalsResult result;
  EXPECT_EQ(RunNormals(large, NormalsInput{&r.cloud, nullptr}, ws, &result).code(),
            StatusCode::kInvalidArgument);
  ASSERT_TRUE(RunNormals(small, NormalsInput{&r.cloud, nullptr}, ws, &result).ok());
  EXPECT_GT(result.computed, 100000);
  ASSERT_TRUE(RunNormals(smaller, NormalsInput{&r.cloud, nullptr}, ws, &result).ok());
  EXPECT_GT(result.computed, 100000);
}

TEST(NormalsTest, UnorganizedAndAllNan) {
  OrganizedCloud flat(1000, 1, false);
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  EXPECT_EQ(RunNormals(options, NormalsInput{&flat, nullptr}, ws, &result).code(),
            StatusCode::kInvalidArgument);
  OrganizedCloud nan(640, 480, false);
  ASSERT_TRUE(RunNormals(options, NormalsInput{&nan, nullptr}, ws, &result).ok());
  EXPECT_EQ(result.computed, 0);
}

TEST(NormalsTest, RunDoesNotAllocate) {
  TestScene scene;
  scene.AddTable(1.0, 1.0);
  scene.AddBox(0.0, 0.0, 0.3, Eigen::Vector3d(0.1, 0.1, 0.1), 1);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 50.0), 1.4e-3);
  const NormalsOptions options;
  NormalsWorkspace ws(options, 640, 480);
  NormalsResult result;
  testing::AllocationScope scope;
  const Status s = RunNormals(options, NormalsInput{&r.cloud, nullptr}, ws, &result);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

}  // namespace
}  // namespace sqgrasp::testing
