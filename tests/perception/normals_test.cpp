// Grid normals: a plane, a cylinder seen from one side, a box in front of a wall (depth
// edge), the mask, unorganized input, no allocation.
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
