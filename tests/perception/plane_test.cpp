// Support-plane RANSAC: known coefficients, the wall that is larger than the table, the
// floor under a table, frames with no plane or no points, unorganized input, determinism,
// no allocation.
#include "sqgrasp/perception/plane.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "alloc_counter.hpp"
#include "perception_fixtures.hpp"

namespace sqgrasp::testing {
namespace {

// The table plane z_W = 0 in the camera frame, oriented towards the camera.
Plane TruePlane(const RigidTransform& X_WC) {
  Plane p;
  p.n = X_WC.linear().transpose() * Eigen::Vector3d::UnitZ();
  p.d = -p.n.dot(X_WC.inverse().translation());
  p.OrientTowardsOrigin();
  return p;
}

Rendered TableScene(double elevation_deg, double noise = 0.0) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(0.0, 0.0, 0.3, Eigen::Vector3d(0.1, 0.06, 0.15), 1);
  return RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 1.0, elevation_deg), noise);
}

TEST(PlaneTest, FindsKnownPlane) {
  for (double elevation : {30.0, 55.0, 89.0}) {
    const Rendered r = TableScene(elevation, 1.4e-3);
    const PlaneOptions options;
    PlaneWorkspace ws(options);
    PlaneResult result;
    ASSERT_TRUE(RunPlane(options, PlaneInput{&r.cloud, nullptr}, ws, &result).ok())
        << result.status.reason();
    const Plane truth = TruePlane(r.X_WC);
    EXPECT_LT(AngleBetween(result.plane.n, truth.n), 0.2 * kPi / 180) << elevation;
    EXPECT_NEAR(result.plane.d, truth.d, 2e-3);
    EXPECT_GT(result.plane.d, 0.0);  // normal towards the camera
    int table_pixels = 0;
    for (int l : r.labels) table_pixels += l == 0;
    EXPECT_NEAR(result.inliers, table_pixels, 0.03 * table_pixels);
    EXPECT_GE(result.footprint_size, 3);
  }
}

TEST(PlaneTest, DeterministicBitForBit) {
  const Rendered r = TableScene(45.0, 2e-3);
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult a, b;
  ASSERT_TRUE(RunPlane(options, PlaneInput{&r.cloud, nullptr}, ws, &a).ok());
  PlaneWorkspace ws2(options);
  ASSERT_TRUE(RunPlane(options, PlaneInput{&r.cloud, nullptr}, ws2, &b).ok());
  EXPECT_EQ(std::memcmp(a.plane.n.data(), b.plane.n.data(), sizeof(double) * 3), 0);
  EXPECT_EQ(a.plane.d, b.plane.d);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.hypotheses, b.hypotheses);
}

TEST(PlaneTest, RefineOnEveryOtherBlockMatchesTheFullRefine) {
  // The default refine (every 2nd block of 256 points) against the one over every point:
  // the same plane within noise, the inlier and finite counts estimated within 2 %.
  for (double elevation : {35.0, 70.0}) {
    const Rendered r = TableScene(elevation, 1.4e-3);
    PlaneOptions full;
    full.refine_stride = 1;
    const PlaneOptions strided;
    ASSERT_EQ(strided.refine_stride, 2);
    PlaneWorkspace ws(full);
    PlaneResult a, b, c;
    ASSERT_TRUE(RunPlane(full, PlaneInput{&r.cloud, nullptr}, ws, &a).ok());
    ASSERT_TRUE(RunPlane(strided, PlaneInput{&r.cloud, nullptr}, ws, &b).ok());
    ASSERT_TRUE(RunPlane(strided, PlaneInput{&r.cloud, nullptr}, ws, &c).ok());
    EXPECT_LT(AngleBetween(a.plane.n, b.plane.n), 0.05 * kPi / 180) << elevation;
    EXPECT_NEAR(a.plane.d, b.plane.d, 5e-4);
    EXPECT_NEAR(b.inliers, a.inliers, 0.02 * a.inliers);
    EXPECT_NEAR(b.finite_points, a.finite_points, 0.02 * a.finite_points);
    // Deterministic.
    EXPECT_EQ(std::memcmp(b.plane.n.data(), c.plane.n.data(), sizeof(double) * 3), 0);
    EXPECT_EQ(b.plane.d, c.plane.d);
    EXPECT_EQ(b.inliers, c.inliers);
  }
  PlaneOptions bad;
  bad.refine_stride = 0;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(PlaneTest, StridedRefineTakesEveryColumnWhateverTheWidth) {
  // A frame 512 pixels wide (a multiple of the stride's 2 x 256) whose left half has no
  // depth: a stride over the whole frame would take only the left half's columns in every
  // row and find no point to refine on. The default stride takes each column in every other
  // row: the counts estimated within 2 % of the full refine's, the plane the same.
  constexpr int kWidth = 512, kHeight = 300;
  OrganizedCloud cloud(kWidth, kHeight, false);
  const Eigen::Vector3d n = Eigen::Vector3d(0.0, -0.5, -0.8660254037844386).normalized();
  const double d = -n.dot(Eigen::Vector3d(0.0, 0.0, 1.0));  // through 1 m ahead
  for (int v = 0; v < kHeight; ++v) {
    for (int u = kWidth / 2; u < kWidth; ++u) {
      const Eigen::Vector3d ray((u - 256.0) / 525.0, (v - 150.0) / 525.0, 1.0);
      cloud.at(u, v) = (ray * (-d / n.dot(ray))).cast<float>();
    }
  }
  PlaneOptions full;
  full.refine_stride = 1;
  const PlaneOptions strided;
  PlaneWorkspace ws(full);
  PlaneResult a, b;
  ASSERT_TRUE(RunPlane(full, PlaneInput{&cloud, nullptr}, ws, &a).ok());
  ASSERT_TRUE(RunPlane(strided, PlaneInput{&cloud, nullptr}, ws, &b).ok());
  EXPECT_NEAR(b.finite_points, a.finite_points, 0.02 * a.finite_points);
  EXPECT_NEAR(b.inliers, a.inliers, 0.02 * a.inliers);
  EXPECT_LT(AngleBetween(a.plane.n, b.plane.n), 0.05 * kPi / 180);
}

TEST(PlaneTest, AllNanFrameIsDegenerate) {
  OrganizedCloud cloud(640, 480, false);
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult result;
  const Status s = RunPlane(options, PlaneInput{&cloud, nullptr}, ws, &result);
  EXPECT_EQ(s.code(), StatusCode::kDegenerate);
  EXPECT_FALSE(result.found);
  EXPECT_NE(std::string(s.reason()).find("0 finite points"), std::string::npos) << s.reason();
}

TEST(PlaneTest, FrameWithoutPlaneIsNotFound) {
  // Scattered points at random depths from 0.5 to 3 m on every other pixel: many points,
  // no plane (any 2 cm band holds under 1 % of them, fewer than min_inliers).
  const Intrinsics k;
  OrganizedCloud cloud(k.width, k.height, false);
  std::uint64_t state = 3;
  for (int v = 0; v < k.height; ++v) {
    for (int u = (v & 1); u < k.width; u += 2) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const double z = 0.5 + 2.5 * static_cast<double>(state >> 11) / 9007199254740992.0;
      cloud.at(u, v) = k.Unproject(u, v, z).cast<float>();
    }
  }
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult result;
  const Status s = RunPlane(options, PlaneInput{&cloud, nullptr}, ws, &result);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.reason();
  EXPECT_FALSE(result.found);
  EXPECT_NE(std::string(s.reason()).find("no support plane"), std::string::npos) << s.reason();
}

TEST(PlaneTest, PrefersTableOverLargerWall) {
  // A low camera sees a small table and, behind it, a wall with many more points.
  TestScene scene;
  scene.AddTable(0.3, 0.2);
  scene.AddBox(0.0, 0.0, 0.0, Eigen::Vector3d(0.08, 0.08, 0.12), 1);
  scene.AddWall(Eigen::Vector3d(0.0, 0.5, 0.2), Eigen::Vector3d(0, -1, 0), 2.0, 1.5, 2);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 30.0));
  int wall = 0, table = 0;
  for (int l : r.labels) {
    wall += l == 2;
    table += l == 0;
  }
  ASSERT_GT(wall, 2 * table);  // the wall really is the largest plane
  const Plane truth = TruePlane(r.X_WC);
  const PlaneOptions options;
  for (bool extrinsics : {false, true}) {
    PlaneWorkspace ws(options);
    PlaneResult result;
    ASSERT_TRUE(
        RunPlane(options, PlaneInput{&r.cloud, extrinsics ? &r.X_WC : nullptr}, ws, &result).ok())
        << result.status.reason();
    EXPECT_LT(AngleBetween(result.plane.n, truth.n), 0.01) << extrinsics;
    // The table, plus the strip of wall within the band where it meets the table's plane.
    EXPECT_GE(result.inliers, 0.97 * table);
    EXPECT_LE(result.inliers, 1.15 * table);
  }
}

TEST(PlaneTest, PrefersTableOverTheLargerFloorUnderIt) {
  // A camera far away sees a small table and the floor 0.75 m below it, with many more
  // points: parallel planes, both facing up, the floor outscores the table. Objects stand
  // on the upper one.
  TestScene scene;
  scene.AddTable(0.3, 0.2);
  scene.AddBox(-0.1, 0.0, 0.0, Eigen::Vector3d(0.08, 0.08, 0.12), 1);
  scene.AddBox(0.12, 0.05, 0.5, Eigen::Vector3d(0.06, 0.1, 0.08), 1);
  scene.AddWall(Eigen::Vector3d(0.0, 0.0, -0.75), Eigen::Vector3d(0, 0, 1), 2.5, 2.5, 2);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 1.5, 45.0), 2e-3);
  int floor = 0, table = 0;
  for (int l : r.labels) {
    floor += l == 2;
    table += l == 0;
  }
  ASSERT_GT(floor, 3 * table);  // the floor really is the largest plane
  const Plane truth = TruePlane(r.X_WC);
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult result;
  ASSERT_TRUE(RunPlane(options, PlaneInput{&r.cloud, nullptr}, ws, &result).ok())
      << result.status.reason();
  EXPECT_GE(result.candidates, 2);
  EXPECT_LT(AngleBetween(result.plane.n, truth.n), 0.01);
  EXPECT_NEAR(result.plane.d, truth.d, 0.01);  // the table's offset, not the floor's
}

TEST(PlaneTest, WallOnlyIsRejectedWithReason) {
  TestScene scene;
  scene.AddWall(Eigen::Vector3d(0.0, 0.5, 0.2), Eigen::Vector3d(0, -1, 0), 2.0, 1.5, 2);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 30.0));
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult result;
  const Status s = RunPlane(options, PlaneInput{&r.cloud, &r.X_WC}, ws, &result);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.reason()).find("none within 40 deg of up"), std::string::npos)
      << s.reason();
}

TEST(PlaneTest, UnorganizedInputGivesTheSamePlane) {
  const Rendered r = TableScene(45.0);
  OrganizedCloud flat(static_cast<int>(r.cloud.size()), 1, false);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) flat[i] = r.cloud[i];
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult a, b;
  ASSERT_TRUE(RunPlane(options, PlaneInput{&r.cloud, nullptr}, ws, &a).ok());
  ASSERT_TRUE(RunPlane(options, PlaneInput{&flat, nullptr}, ws, &b).ok());
  EXPECT_LT(AngleBetween(a.plane.n, b.plane.n), 1e-9);
  EXPECT_EQ(a.inliers, b.inliers);
}

TEST(PlaneTest, RunDoesNotAllocate) {
  const Rendered r = TableScene(45.0, 1.4e-3);
  const PlaneOptions options;
  PlaneWorkspace ws(options);
  PlaneResult result;
  testing::AllocationScope scope;
  const Status s = RunPlane(options, PlaneInput{&r.cloud, &r.X_WC}, ws, &result);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

TEST(PlaneTest, OptionsValidate) {
  PlaneOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.distance_threshold = 0.0;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sqgrasp::testing
