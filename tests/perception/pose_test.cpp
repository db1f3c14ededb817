// Pose: the object frame from points on a plane (z = plane normal, x along the longer
// footprint side, height, both centres). The 2-D hull and calipers: core/geometry2d_test.
#include "sqgrasp/perception/pose.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "alloc_counter.hpp"
#include "perception_fixtures.hpp"

namespace sqgrasp {
namespace {

// RunPose on all of `points` (standing on `plane`) with a workspace sized for them.
::testing::AssertionResult RunPoseOn(const PoseOptions& options, const std::vector<Point3f>& points,
                                     const Plane& plane, PoseResult* result) {
  PoseWorkspace ws(options, static_cast<int>(points.size()));
  const Status s = RunPose(
      options, PoseInput{points.data(), static_cast<int>(points.size()), plane}, ws, result);
  if (s.ok()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << s.reason();
}

// Points on the visible faces of a box (yaw, size) standing on a tilted plane.
struct BoxCloud {
  std::vector<Point3f> points;
  Plane plane;
  RigidTransform X_CB;  // box frame: origin at the footprint centre on the plane, z = normal
};

BoxCloud MakeBox(double yaw, const Eigen::Vector3d& size) {
  BoxCloud b;
  // Plane tilted like a table seen from 50 degrees, 0.8 m from the camera.
  const Eigen::Vector3d n =
      Eigen::Vector3d(0.0, -std::sin(50 * kPi / 180), -std::cos(50 * kPi / 180));
  b.plane.n = n;
  b.plane.d = 0.8;
  const Eigen::Vector3d foot = -b.plane.d * n + Eigen::Vector3d(0.02, 0.0, 0.0);
  Eigen::Matrix3d R = FrameFromZX(n, Eigen::Vector3d::UnitX());
  R = R * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.X_CB = RigidTransform::Identity();
  b.X_CB.linear() = R;
  b.X_CB.translation() = foot;
  // The faces that face the camera (origin): their outward normal has n.(-p) > 0.
  const Eigen::Vector3d h = 0.5 * size;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      if (axis == 2 && sign < 0) continue;  // bottom, on the table
      Eigen::Vector3d normal_B = Eigen::Vector3d::Zero();
      normal_B[axis] = sign;
      const Eigen::Vector3d face_centre_C =
          b.X_CB * (Eigen::Vector3d(0, 0, h.z()) + normal_B.cwiseProduct(h));
      if ((R * normal_B).dot(-face_centre_C) <= 0.0) continue;
      const int u_axis = (axis + 1) % 3, v_axis = (axis + 2) % 3;
      for (int i = 0; i <= 30; ++i) {
        for (int j = 0; j <= 30; ++j) {
          Eigen::Vector3d p_B = normal_B.cwiseProduct(h);
          p_B[u_axis] = h[u_axis] * (2.0 * i / 30 - 1.0);
          p_B[v_axis] = h[v_axis] * (2.0 * j / 30 - 1.0);
          p_B.z() += h.z();
          b.points.push_back((b.X_CB * p_B).cast<float>());
        }
      }
    }
  }
  return b;
}

TEST(PoseTest, BoxOnPlaneGivesYawExtentAndCentres) {
  for (double yaw_deg : {0.0, 25.0, 60.0, 110.0}) {
    const BoxCloud b = MakeBox(yaw_deg * kPi / 180, Eigen::Vector3d(0.12, 0.07, 0.15));
    const PoseOptions options;
    PoseResult r;
    ASSERT_TRUE(RunPoseOn(options, b.points, b.plane, &r));
    EXPECT_TRUE(IsRotation(r.X_CO.linear(), 1e-9));
    EXPECT_LT(AngleBetween(r.X_CO.linear().col(2), b.plane.n), 1e-9);
    const Eigen::Vector3d long_C = b.X_CB.linear().col(0);
    EXPECT_NEAR(std::abs(r.X_CO.linear().col(0).dot(long_C)), 1.0, 1e-4) << yaw_deg;
    EXPECT_GE(r.X_CO.linear().col(0).x(), 0.0);  // sign convention: towards camera +x
    EXPECT_NEAR(r.extent.x(), 0.12, 1e-3);
    EXPECT_NEAR(r.extent.y(), 0.07, 1e-3);
    EXPECT_NEAR(r.extent.z(), 0.15, 1e-6);
    const Eigen::Vector3d true_centre = b.X_CB * Eigen::Vector3d(0, 0, 0.075);
    EXPECT_LT((r.centre_footprint_C - true_centre).norm(), 1e-3) << yaw_deg;
    // The mean of the visible faces lies towards the camera: farther from the centre.
    EXPECT_GT((r.centre_paper_C - true_centre).norm(), 0.01) << yaw_deg;
    EXPECT_LT((r.X_CO.translation() - r.centre_footprint_C).norm(), 1e-12);  // default centre
    // A box is centred by its rectangle, not by the circle through its corners.
    EXPECT_FALSE(r.footprint_round)
        << yaw_deg << " arc " << r.circle_arc << " on " << r.circle_on_fraction;
    EXPECT_LT((r.centre_footprint_C - r.centre_rectangle_C).norm(), 1e-12);
  }
  // A square footprint too (its corners' circle has r / side = 0.71, its edges are chords).
  const BoxCloud cube = MakeBox(0.5, Eigen::Vector3d(0.05, 0.05, 0.05));
  const PoseOptions options;
  PoseWorkspace ws(options, static_cast<int>(cube.points.size()));
  PoseResult r;
  ASSERT_TRUE(
      RunPose(options,
              PoseInput{cube.points.data(), static_cast<int>(cube.points.size()), cube.plane}, ws,
              &r)
          .ok());
  EXPECT_FALSE(r.footprint_round);
  EXPECT_LT((r.centre_footprint_C - cube.X_CB * Eigen::Vector3d(0, 0, 0.025)).norm(), 1e-3);
}

// Points on the camera-facing half of an upright cylinder's side (no top: the worst case),
// standing on the same tilted plane as MakeBox, with optional depth noise along the ray.
struct CylinderCloud {
  std::vector<Point3f> points;
  Plane plane;
  Eigen::Vector3d centre_C;  // the cylinder's centre (half height)
};

CylinderCloud MakeHalfCylinder(double radius, double height, double noise) {
  CylinderCloud c;
  const Eigen::Vector3d n =
      Eigen::Vector3d(0.0, -std::sin(50 * kPi / 180), -std::cos(50 * kPi / 180));
  c.plane.n = n;
  c.plane.d = 0.8;
  // 0.4 m along the plane from the camera's foot: seen 63 degrees above the table.
  const Eigen::Vector3d away(0.0, std::cos(50 * kPi / 180), -std::sin(50 * kPi / 180));
  const Eigen::Vector3d foot = -c.plane.d * n - 0.4 * away + Eigen::Vector3d(0.03, 0.0, 0.0);
  const Eigen::Matrix3d R = FrameFromZX(n, Eigen::Vector3d::UnitX());
  c.centre_C = foot + 0.5 * height * n;
  SplitMix64 rng(12345);
  auto uniform = [&rng]() { return 2.0 * rng.Uniform() - 1.0; };  // [-1, 1)
  for (int i = 0; i < 360; ++i) {
    const double t = i * kPi / 180.0;
    const Eigen::Vector3d radial = R * Eigen::Vector3d(std::cos(t), std::sin(t), 0.0);
    for (int j = 0; j <= 20; ++j) {
      const Eigen::Vector3d p = foot + radius * radial + (height * j / 20.0) * n;
      if (radial.dot(-p) <= 0.0) continue;  // faces away from the camera
      c.points.push_back((p + noise * uniform() * p.normalized()).cast<float>());
    }
  }
  return c;
}

TEST(PoseTest, HalfVisibleCylinderIsCentredByItsCircle) {
  for (double radius : {0.023, 0.0375}) {
    for (double noise : {0.0, 0.001}) {
      const CylinderCloud c = MakeHalfCylinder(radius, 0.15, noise);
      const PoseOptions options;
      PoseWorkspace ws(options, static_cast<int>(c.points.size()));
      PoseResult r;
      ASSERT_TRUE(RunPose(options,
                          PoseInput{c.points.data(), static_cast<int>(c.points.size()), c.plane},
                          ws, &r)
                      .ok());
      EXPECT_TRUE(r.footprint_round)
          << radius << " " << noise << " arc " << r.circle_arc << " on " << r.circle_on_fraction;
      EXPECT_LT((r.centre_footprint_C - c.centre_C).norm(), 1e-3) << radius << " " << noise;
      EXPECT_LT((r.X_CO.translation() - c.centre_C).norm(), 1e-3);
      EXPECT_NEAR(r.circle_radius, radius, 1.5e-3);
      // The rectangle of the seen half-disc is off by about r / 2, towards the camera.
      EXPECT_GT((r.centre_rectangle_C - c.centre_C).norm(), 0.3 * radius);
      EXPECT_LT(r.centre_rectangle_C.norm(), c.centre_C.norm());
    }
  }
}

TEST(PoseTest, PaperCentreIsTheMean) {
  const BoxCloud b = MakeBox(0.3, Eigen::Vector3d(0.1, 0.1, 0.1));
  PoseOptions options;
  options.centre = CentreMethod::kPaper;
  PoseResult r;
  ASSERT_TRUE(RunPoseOn(options, b.points, b.plane, &r));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Point3f& p : b.points) mean += p.cast<double>();
  mean /= static_cast<double>(b.points.size());
  EXPECT_LT((r.X_CO.translation() - mean).norm(), 1e-6);
}

TEST(PoseTest, TooFewPointsAndCapacity) {
  const BoxCloud b = MakeBox(0.0, Eigen::Vector3d(0.1, 0.1, 0.1));
  const PoseOptions options;
  PoseWorkspace ws(options, 100);
  PoseResult r;
  EXPECT_EQ(RunPose(options, PoseInput{b.points.data(), 5, b.plane}, ws, &r).code(),
            StatusCode::kDegenerate);
  EXPECT_EQ(RunPose(options, PoseInput{b.points.data(), 101, b.plane}, ws, &r).code(),
            StatusCode::kCapacityExceeded);
}

TEST(PoseTest, CrescentIsNotRound) {
  // A banana-like band between two 140-degree arcs (r 0.10 and 0.07 m) on the plane: its
  // outer curve is a circle and its hull closes with a chord, but it is a thin crescent.
  const CylinderCloud ref = MakeHalfCylinder(0.03, 0.03, 0.0);  // for the plane and place
  const Eigen::Matrix3d R = FrameFromZX(ref.plane.n, Eigen::Vector3d::UnitX());
  const Eigen::Vector3d foot = ref.centre_C - 0.015 * ref.plane.n;
  std::vector<Point3f> points;
  for (int i = 0; i <= 140; ++i) {
    const double t = (-160.0 + i) * kPi / 180.0;  // the bulge towards the camera
    for (int j = 0; j <= 10; ++j) {
      const double rad = 0.07 + 0.003 * j;
      for (int k = 0; k <= 4; ++k) {
        const Eigen::Vector3d p = foot +
                                  R * Eigen::Vector3d(rad * std::cos(t), rad * std::sin(t), 0.0) +
                                  0.008 * k * ref.plane.n;
        points.push_back(p.cast<float>());
      }
    }
  }
  const PoseOptions options;
  PoseWorkspace ws(options, static_cast<int>(points.size()));
  PoseResult r;
  ASSERT_TRUE(
      RunPose(options, PoseInput{points.data(), static_cast<int>(points.size()), ref.plane}, ws, &r)
          .ok());
  EXPECT_FALSE(r.footprint_round) << r.circle_radius << " arc " << r.circle_arc;
  EXPECT_LT((r.centre_footprint_C - r.centre_rectangle_C).norm(), 1e-12);
}

TEST(PoseTest, HullPointsShapeTheHullButNotTheMean) {
  // A box's points split: every 4th in the cloud, the rest as hull points only (what the
  // outlier stage keeps aside of a large object): the extent, yaw, height and footprint
  // centre are those of all the points; the paper centre is the mean of the cloud's alone.
  const BoxCloud b = MakeBox(0.4, Eigen::Vector3d(0.1, 0.05, 0.2));
  std::vector<Point3f> cloud, hull;
  for (std::size_t i = 0; i < b.points.size(); ++i)
    (i % 4 == 0 ? cloud : hull).push_back(b.points[i]);
  const PoseOptions options;
  PoseResult all, split;
  ASSERT_TRUE(RunPoseOn(options, b.points, b.plane, &all));
  PoseWorkspace ws(options, static_cast<int>(b.points.size()));
  ASSERT_TRUE(RunPose(options,
                      PoseInput{cloud.data(), static_cast<int>(cloud.size()), b.plane, hull.data(),
                                static_cast<int>(hull.size())},
                      ws, &split)
                  .ok());
  EXPECT_LT((split.extent - all.extent).norm(), 1e-9);
  EXPECT_LT((split.X_CO.linear() - all.X_CO.linear()).norm(), 1e-9);
  EXPECT_NEAR(split.height, all.height, 1e-9);
  EXPECT_LT((split.centre_footprint_C - all.centre_footprint_C).norm(), 1e-9);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Point3f& p : cloud) mean += p.cast<double>();
  mean /= static_cast<double>(cloud.size());
  EXPECT_LT((split.centre_paper_C - mean).norm(), 1e-12);
  // Hull points beyond the workspace's room are left out, not written past it.
  PoseWorkspace small(options, static_cast<int>(cloud.size()) + 10);
  PoseResult clipped;
  EXPECT_TRUE(RunPose(options,
                      PoseInput{cloud.data(), static_cast<int>(cloud.size()), b.plane, hull.data(),
                                static_cast<int>(hull.size())},
                      small, &clipped)
                  .ok());
}

TEST(PoseTest, RunDoesNotAllocate) {
  const BoxCloud b = MakeBox(0.4, Eigen::Vector3d(0.1, 0.05, 0.2));
  const CylinderCloud c = MakeHalfCylinder(0.03, 0.1, 0.001);  // the circle path too
  const PoseOptions options;
  PoseWorkspace ws(options, static_cast<int>(std::max(b.points.size(), c.points.size())));
  PoseResult r;
  PoseResult rc;
  testing::AllocationScope scope;
  const Status s = RunPose(
      options, PoseInput{b.points.data(), static_cast<int>(b.points.size()), b.plane}, ws, &r);
  const Status sc = RunPose(
      options, PoseInput{c.points.data(), static_cast<int>(c.points.size()), c.plane}, ws, &rc);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
  EXPECT_TRUE(sc.ok());
  EXPECT_TRUE(rc.footprint_round);
}

}  // namespace
}  // namespace sqgrasp
