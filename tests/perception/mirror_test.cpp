// Mirroring: the paper's point reflection m = 2c - p, the half turn about the vertical
// axis, the shared fixed buffer and its capacity limit.
#include "sqgrasp/perception/mirror.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"

namespace sqgrasp {
namespace {

RigidTransform Pose() {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = FrameFromZX(Eigen::Vector3d(0.0, -0.6, -0.8), Eigen::Vector3d::UnitX());
  X.translation() = Eigen::Vector3d(0.1, 0.05, 0.9);
  return X;
}

ObjectCloud Visible(int n, int capacity) {
  ObjectCloud o(capacity);
  for (int i = 0; i < n; ++i) {
    o.points[i] = Point3f(0.1f + 0.001f * i, 0.05f - 0.0005f * i, 0.85f + 0.0002f * i);
  }
  o.visible = o.total = n;
  return o;
}

TEST(MirrorTest, PointReflectionThroughCentre) {
  ObjectCloud o = Visible(100, 400);
  const RigidTransform X = Pose();
  MirrorResult r;
  ASSERT_TRUE(
      RunMirror(MirrorOptions{MirrorMethod::kPointReflection}, MirrorInput{X}, &o, &r).ok());
  EXPECT_EQ(r.mirrored, 100);
  EXPECT_EQ(o.total, 200);
  const Eigen::Vector3f c = X.translation().cast<float>();
  for (int i = 0; i < 100; ++i) {
    EXPECT_LT((o.points[100 + i] - (2.0f * c - o.points[i])).norm(), 1e-6f);
  }
}

TEST(MirrorTest, HalfTurnKeepsHeightsAndAxisDistance) {
  ObjectCloud o = Visible(50, 100);
  const RigidTransform X = Pose();
  MirrorResult r;
  ASSERT_TRUE(RunMirror(MirrorOptions{MirrorMethod::kHalfTurn}, MirrorInput{X}, &o, &r).ok());
  ASSERT_EQ(o.total, 100);
  const Eigen::Vector3d z = X.linear().col(2), c = X.translation();
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p = o.points[i].cast<double>(), m = o.points[50 + i].cast<double>();
    EXPECT_NEAR(z.dot(m - c), z.dot(p - c), 1e-5);  // same height
    const Eigen::Vector3d pr = (p - c) - z.dot(p - c) * z, mr = (m - c) - z.dot(m - c) * z;
    EXPECT_LT((pr + mr).norm(), 1e-5);  // opposite side of the axis
  }
}

TEST(MirrorTest, FullBufferMirrorsAnEvenSubset) {
  ObjectCloud o = Visible(300, 400);
  MirrorResult r;
  ASSERT_TRUE(RunMirror(MirrorOptions{}, MirrorInput{Pose()}, &o, &r).ok());
  EXPECT_EQ(r.mirrored, 100);
  EXPECT_EQ(r.skipped, 200);
  EXPECT_EQ(o.total, 400);
  EXPECT_LE(o.total, o.capacity());
}

TEST(MirrorTest, NoneLeavesVisibleOnly) {
  ObjectCloud o = Visible(10, 40);
  MirrorResult r;
  ASSERT_TRUE(RunMirror(MirrorOptions{MirrorMethod::kNone}, MirrorInput{Pose()}, &o, &r).ok());
  EXPECT_EQ(o.total, 10);
  EXPECT_STREQ(ToString(MirrorMethod::kHalfTurn), "half_turn");
}

TEST(MirrorTest, DoesNotAllocate) {
  ObjectCloud o = Visible(1000, 2000);
  MirrorResult r;
  testing::AllocationScope scope;
  const Status s = RunMirror(MirrorOptions{}, MirrorInput{Pose()}, &o, &r);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

}  // namespace
}  // namespace sqgrasp
