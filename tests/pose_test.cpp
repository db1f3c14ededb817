// Pose: convex hull, rotating calipers, and the object frame from points on a plane
// (z = plane normal, x along the longer footprint side, height, both centres).
#include "sqgrasp/pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include "perception_fixtures.hpp"

namespace sqgrasp {
namespace {

using testing::kPi;

TEST(PoseTest, HullOfSquareWithInteriorAndCollinearPoints) {
  std::vector<Eigen::Vector2d> pts = {{0, 0},   {1, 0},     {1, 1},   {0, 1}, {0.5, 0.5},
                                      {0.5, 0}, {0.2, 0.7}, {1, 0.5}, {0, 0}};
  std::vector<Eigen::Vector2d> hull(pts.size() + 1);
  const int h = ConvexHull2d(pts.data(), static_cast<int>(pts.size()), hull.data());
  ASSERT_EQ(h, 4);  // duplicates, interior and collinear points removed
  double area = 0.0;
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % h];
    area += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_NEAR(0.5 * area, 1.0, 1e-12);  // positive: counter-clockwise
}

TEST(PoseTest, CalipersFindRotatedRectangle) {
  for (double angle_deg : {0.0, 17.0, 30.0, 45.0, 80.0, 135.0}) {
    const double a = angle_deg * kPi / 180.0;
    const Eigen::Rotation2Dd rot(a);
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i <= 20; ++i) {
      for (int j = 0; j <= 10; ++j) {
        pts.push_back(Eigen::Vector2d(0.3, -0.2) +
                      rot * Eigen::Vector2d(0.1 * i / 20.0 - 0.05, 0.04 * j / 10.0 - 0.02));
      }
    }
    std::vector<Eigen::Vector2d> hull(pts.size() + 1);
    const int h = ConvexHull2d(pts.data(), static_cast<int>(pts.size()), hull.data());
    const Rectangle2d r = MinAreaRectangle(hull.data(), h);
    EXPECT_NEAR(r.length, 0.1, 1e-9) << angle_deg;
    EXPECT_NEAR(r.width, 0.04, 1e-9) << angle_deg;
    EXPECT_NEAR((r.centre - Eigen::Vector2d(0.3, -0.2)).norm(), 0.0, 1e-9);
    // The axis is the long side, as a line (either sign).
    EXPECT_NEAR(std::abs(r.axis.dot(rot * Eigen::Vector2d::UnitX())), 1.0, 1e-9) << angle_deg;
  }
}

TEST(PoseTest, CalipersDegenerateInputs) {
  Eigen::Vector2d one[1] = {{1, 2}};
  EXPECT_EQ(MinAreaRectangle(one, 1).length, 0.0);
  Eigen::Vector2d two[2] = {{0, 0}, {0, 0.3}};
  const Rectangle2d r = MinAreaRectangle(two, 2);
  EXPECT_NEAR(r.length, 0.3, 1e-12);
  EXPECT_NEAR(std::abs(r.axis.y()), 1.0, 1e-12);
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
    PoseWorkspace ws(options, static_cast<int>(b.points.size()));
    PoseResult r;
    ASSERT_TRUE(RunPose(options,
                        PoseInput{b.points.data(), static_cast<int>(b.points.size()), b.plane}, ws,
                        &r)
                    .ok());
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
  }
}

TEST(PoseTest, PaperCentreIsTheMean) {
  const BoxCloud b = MakeBox(0.3, Eigen::Vector3d(0.1, 0.1, 0.1));
  PoseOptions options;
  options.centre = CentreMethod::kPaper;
  PoseWorkspace ws(options, static_cast<int>(b.points.size()));
  PoseResult r;
  ASSERT_TRUE(RunPose(options,
                      PoseInput{b.points.data(), static_cast<int>(b.points.size()), b.plane}, ws,
                      &r)
                  .ok());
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

TEST(PoseTest, RunDoesNotAllocate) {
  const BoxCloud b = MakeBox(0.4, Eigen::Vector3d(0.1, 0.05, 0.2));
  const PoseOptions options;
  PoseWorkspace ws(options, static_cast<int>(b.points.size()));
  PoseResult r;
  testing::AllocationScope scope;
  const Status s = RunPose(
      options, PoseInput{b.points.data(), static_cast<int>(b.points.size()), b.plane}, ws, &r);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

}  // namespace
}  // namespace sqgrasp
