// OrganizedCloud capacity rules, pinhole projection, geometry helpers.
#include "sqgrasp/core/cloud.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"

namespace sqgrasp {
namespace {

TEST(CloudTest, ResetWithinCapacityDoesNotAllocate) {
  OrganizedCloud cloud(640, 480, true);
  EXPECT_EQ(cloud.size(), 640u * 480u);
  EXPECT_EQ(cloud.CountFinite(), 0u);
  cloud.at(3, 2) = Point3f(1, 2, 3);
  EXPECT_EQ(cloud.CountFinite(), 1u);
  testing::AllocationScope scope;
  ASSERT_TRUE(cloud.Reset(320, 240));
  cloud.Clear();
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(cloud.width(), 320);
  EXPECT_TRUE(cloud.organized());
  EXPECT_EQ(cloud.CountFinite(), 0u);
  EXPECT_FALSE(cloud.Reset(641, 480));
  EXPECT_EQ(cloud.width(), 320);
}

TEST(CloudTest, UnorganizedHasHeightOne) {
  OrganizedCloud cloud(100, 1, false);
  EXPECT_FALSE(cloud.organized());
  EXPECT_FALSE(cloud.has_rgb());
}

TEST(CloudTest, ProjectInvertsUnproject) {
  const Intrinsics k = Intrinsics::KinectV1Depth();
  const Eigen::Vector3d p = k.Unproject(100.25, 400.5, 1.3);
  const Eigen::Vector2d uv = k.Project(p);
  EXPECT_NEAR(uv.x(), 100.25, 1e-9);
  EXPECT_NEAR(uv.y(), 400.5, 1e-9);
  EXPECT_NEAR(p.z(), 1.3, 1e-12);
}

TEST(GeometryTest, FrameFromZX) {
  const Eigen::Vector3d z = Eigen::Vector3d(0.1, -0.8, -0.5).normalized();
  const Eigen::Matrix3d R = FrameFromZX(z, Eigen::Vector3d::UnitX());
  EXPECT_TRUE(IsRotation(R));
  EXPECT_NEAR((R.col(2) - z).norm(), 0.0, 1e-12);
  const Eigen::Matrix3d R2 = FrameFromZX(Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX());
  EXPECT_TRUE(IsRotation(R2));
}

TEST(GeometryTest, AngleAndPlane) {
  EXPECT_NEAR(AngleBetween(Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()), kPi / 2, 1e-12);
  Plane p{Eigen::Vector3d(0, 0, 1), 2.0};
  EXPECT_NEAR(p.SignedDistance(Eigen::Vector3d(0, 0, 1)), 3.0, 1e-12);
  Plane q{Eigen::Vector3d(0, 0, 1), -2.0};
  q.OrientTowardsOrigin();
  EXPECT_EQ(q.n.z(), -1.0);
  EXPECT_EQ(q.d, 2.0);
}

}  // namespace
}  // namespace sqgrasp
