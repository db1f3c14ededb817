// The ground-truth grasp evaluator: a good grasp succeeds, and each failure reason is
// produced by the situation it names.
#include "sqgrasp/sim/grasp_eval.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "perceived_scene.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::eval {
namespace {

constexpr double kTableZ = 0.75;

SceneObject Upright(const SuperquadricShape& s, double x, double y) {
  SceneObject o;
  o.kind = ObjectKind::kSuperellipsoid;
  o.shape = Shape::Superellipsoid(s);
  o.X_WO = RigidTransform::Identity();
  o.X_WO.translation() = Eigen::Vector3d(x, y, kTableZ + s.a.z());
  return o;
}

Scene OneBox() {
  Scene scene;
  scene.table.height = kTableZ;
  scene.objects.push_back(Upright({{0.04, 0.025, 0.03}, 0.1, 0.1}, 0.0, 0.0));
  return scene;
}

// A top grasp across y at height z above the table (fingertips `tip` below the centre).
Grasp TopGrasp(double y_offset, double z, double width, double tip) {
  Grasp g;
  g.position_F = Eigen::Vector3d(0.0, y_offset, kTableZ + z);
  g.approach_F = -Eigen::Vector3d::UnitZ();
  g.closing_F = Eigen::Vector3d::UnitY();
  g.width = width;
  g.opening = std::min(width + 0.01, 0.085);
  g.tip_offset = tip;
  g.pregrasp_F = g.position_F - 0.1 * g.approach_F;
  return g;
}

TEST(GraspEvalTest, CentredTopGraspOnABoxSucceeds) {
  const Scene scene = OneBox();
  // Fingertips 8 mm below the centre: the palm stays 2 mm above the box top.
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.0, 0.03, 0.05, 0.008));
  ASSERT_TRUE(r.success) << ToString(r.failure);
  EXPECT_NEAR(r.width, 0.05, 2e-3);
  EXPECT_NEAR(r.contacts_W[0].y(), -0.025, 1e-3);
  EXPECT_NEAR(r.contacts_W[1].y(), 0.025, 1e-3);
  EXPECT_LT(r.normal_angle_rad[0], 0.05);
  EXPECT_EQ(r.touched[0], 0);
  EXPECT_EQ(r.touched[1], 0);
}

TEST(GraspEvalTest, FingersIntoTheTableFail) {
  Scene scene;
  scene.table.height = kTableZ;
  scene.objects.push_back(Upright({{0.04, 0.025, 0.01}, 0.1, 0.1}, 0.0, 0.0));
  // Fingertips 15 mm below a centre 10 mm above the table.
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.0, 0.01, 0.05, 0.015));
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.failure, Failure::kApproachTable);
}

TEST(GraspEvalTest, PalmOnTheObjectFails) {
  const Scene scene = OneBox();
  // Fingertips 20 mm below the centre: the palm (40 mm behind them) is inside the box top.
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.0, 0.03, 0.05, 0.02));
  EXPECT_EQ(r.failure, Failure::kApproachObject);
}

TEST(GraspEvalTest, NeighbourInTheFingersPathFails) {
  Scene scene = OneBox();
  scene.objects.push_back(Upright({{0.02, 0.02, 0.03}, 0.1, 1.0}, 0.0, 0.047));
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.0, 0.03, 0.05, 0.008));
  EXPECT_EQ(r.failure, Failure::kApproachObject);
  // Farther away the fingers pass; planned on the wrong object, the pads touch the box.
  Scene apart = OneBox();
  apart.objects.push_back(Upright({{0.02, 0.02, 0.03}, 0.1, 1.0}, 0.0, 0.085));
  const EvalResult ok = EvaluateGrasp(apart, 0, GripperOptions{}, TopGrasp(0.0, 0.03, 0.05, 0.008));
  EXPECT_TRUE(ok.success) << ToString(ok.failure);
  const EvalResult wrong =
      EvaluateGrasp(apart, 1, GripperOptions{}, TopGrasp(0.0, 0.03, 0.05, 0.008));
  EXPECT_EQ(wrong.failure, Failure::kTouchesOther);
}

TEST(GraspEvalTest, FingerThatClosesOnAirFails) {
  const Scene scene = OneBox();
  // Beside the box: the pads close on air.
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.2, 0.03, 0.05, 0.008));
  EXPECT_EQ(r.failure, Failure::kFingerMissed);
}

TEST(GraspEvalTest, SlantedContactsOnABallFailTheFrictionCone) {
  Scene scene;
  scene.table.height = kTableZ;
  scene.objects.push_back(Upright({{0.03, 0.03, 0.03}, 1.0, 1.0}, 0.0, 0.0));
  // Fingertips 20 mm above the equator: the pads touch with their tips, where the
  // sphere's normal is asin(20/30) = 42 degrees from horizontal.
  Grasp g = TopGrasp(0.0, 0.05, 0.045, 0.0);
  g.opening = 0.07;
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, g);
  EXPECT_EQ(r.failure, Failure::kFriction) << ToString(r.failure);
  EXPECT_NEAR(r.normal_angle_rad[0], std::asin(20.0 / 30.0), 0.05);
  // Through the equator it holds.
  Grasp level = TopGrasp(0.0, 0.03, 0.06, 0.008);
  level.opening = 0.075;
  EXPECT_TRUE(EvaluateGrasp(scene, 0, GripperOptions{}, level).success);
}

TEST(GraspEvalTest, TransformGraspMovesEverything) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  const Grasp g = TopGrasp(0.01, 0.03, 0.05, 0.02);
  const Grasp w = TransformGrasp(X, g);
  EXPECT_NEAR((w.position_F - X * g.position_F).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w.approach_F - X.linear() * g.approach_F).norm(), 0.0, 1e-12);
  EXPECT_EQ(w.opening, g.opening);
}

// The whole way: a rendered Kinect frame (ideal sensor) through the Pipeline, whose best
// grasp is then executed on the true shape.
TEST(GraspEvalTest, PipelineBestGraspOnARenderedBoxSucceeds) {
  Scene scene;
  SceneObject box;
  box.kind = ObjectKind::kBox;
  box.shape = Shape::Superellipsoid({{0.045, 0.03, 0.025}, 0.1, 0.1});
  box.X_WO.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  box.X_WO.translation() = scene.table.TopCenter() + Eigen::Vector3d(0.02, 0.03, 0.025);
  scene.objects.push_back(box);
  scene.X_WC = CameraLookingAt(scene.table.TopCenter(), CameraPose{0.9, 55.0, 10.0});
  SceneRenderer renderer(4);
  SensorFrame frame(scene.intrinsics, 4);
  ASSERT_TRUE(renderer.Render(scene, SensorOptions::Ideal(), 1, &frame).ok());

  FrameResult result;
  const auto pipeline = testing::PerceiveFromCamera(frame.cloud, scene.X_WC, &result);
  ASSERT_EQ(result.object_count, 1);
  ASSERT_EQ(result.best_object, 0) << result.best_status.reason();
  const GraspSet& set = result.objects[0].grasps;
  ASSERT_GT(set.count, 0);
  const Grasp& g = set.grasps[result.best_grasp];
  EXPECT_LE(g.approach_F.z(), 0.0);  // world frame: never from below
  const EvalResult r = EvaluateGrasp(scene, 0, pipeline->options().gripper, g);
  EXPECT_TRUE(r.success) << ToString(r.failure);
  EXPECT_NEAR(r.width, 0.06, 0.003);  // across the 60 mm side
}

// A box on a box, as Placement::kStacked makes them: the lower box is an obstacle.
Scene StackedBoxes() {
  Scene scene;
  scene.table.height = kTableZ;
  scene.objects.push_back(Upright({{0.04, 0.03, 0.03}, 0.1, 0.1}, 0.0, 0.0));
  SceneObject upper = Upright({{0.035, 0.02, 0.012}, 0.1, 0.1}, 0.0, 0.0);
  upper.X_WO.translation().z() = kTableZ + 0.06 + 0.012;  // on the lower's top
  scene.objects.push_back(upper);
  return scene;
}

TEST(GraspEvalTest, StackedBoxIsGraspedAboveTheBoxBelow) {
  const Scene scene = StackedBoxes();
  // Across the upper box's 40 mm, fingertips 6 mm below its centre: 6 mm above the lower.
  Grasp g = TopGrasp(0.0, 0.072, 0.04, 0.006);
  g.opening = 0.06;
  const EvalResult ok = EvaluateGrasp(scene, 1, GripperOptions{}, g);
  ASSERT_TRUE(ok.success) << ToString(ok.failure);
  EXPECT_EQ(ok.touched[0], 1);
  EXPECT_NEAR(ok.width, 0.04, 2e-3);
}

TEST(GraspEvalTest, StackedBoxGraspReachingIntoTheBoxBelowFails) {
  const Scene scene = StackedBoxes();
  // Fingertips 20 mm below the upper's centre: 8 mm into the lower box's height (the palm
  // stays above the upper). Opened to 50 mm, the fingers come down onto the lower's top
  // (60 mm wide in y).
  Grasp g = TopGrasp(0.0, 0.072, 0.04, 0.02);
  g.opening = 0.05;
  const EvalResult into = EvaluateGrasp(scene, 1, GripperOptions{}, g);
  EXPECT_EQ(into.failure, Failure::kApproachObject);
  EXPECT_EQ(into.hit_object, 0);
  // Opened wide enough to pass beside the lower box, the fingers close on it first.
  g.opening = 0.085;
  const EvalResult wide = EvaluateGrasp(scene, 1, GripperOptions{}, g);
  EXPECT_EQ(wide.failure, Failure::kTouchesOther);
  EXPECT_TRUE(wide.touched[0] == 0 || wide.touched[1] == 0);
}

TEST(GraspEvalTest, LyingCylinderIsJudgedOnItsRotatedShape) {
  // A cylinder of radius 20 mm and length 120 mm on its side, its axis along world y.
  Scene scene;
  scene.table.height = kTableZ;
  SceneObject o = Upright({{0.02, 0.02, 0.06}, 0.1, 1.0}, 0.0, 0.0);
  o.X_WO.linear() = Eigen::AngleAxisd(kPi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  o.X_WO.translation().z() = kTableZ + 0.02;
  scene.objects.push_back(o);
  // From the top across the diameter (closing along x): succeeds at 40 mm.
  Grasp across = TopGrasp(0.0, 0.02, 0.04, 0.008);
  across.closing_F = Eigen::Vector3d::UnitX();
  across.opening = 0.06;
  const EvalResult r = EvaluateGrasp(scene, 0, GripperOptions{}, across);
  ASSERT_TRUE(r.success) << ToString(r.failure);
  EXPECT_NEAR(r.width, 0.04, 2e-3);
  EXPECT_LT(std::abs(r.normals_W[0].z()), 0.3);
  // Along the axis (closing along y): 120 mm is beyond the gripper's opening; the open
  // fingers come down on the cylinder.
  const EvalResult along =
      EvaluateGrasp(scene, 0, GripperOptions{}, TopGrasp(0.0, 0.02, 0.12, 0.008));
  EXPECT_FALSE(along.success);
  EXPECT_EQ(along.failure, Failure::kApproachObject);
}

}  // namespace
}  // namespace sqgrasp::eval
