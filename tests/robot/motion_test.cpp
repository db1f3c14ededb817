// Motion: synchronised joint profiles within limits, Cartesian lines by IK per period,
// collision checks of link and gripper capsules against the plane and superquadrics, and
// the safety box.
#include "sqgrasp/robot/motion.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "sqgrasp/robot/ik.hpp"

namespace sqgrasp::robot {
namespace {

constexpr double kPeriod = 0.004;

JointVector Ready() {
  JointVector q;
  q << 0.0, -1.9, 1.9, -1.571, -1.571, 0.0;  // tool pointing down in front of the base
  return q;
}

MotionPlanner Planner(const MotionOptions& options = MotionOptions{}) {
  return MotionPlanner(ArmModel::FromOptions(ArmOptions{}), GripperOptions{}, options, kPeriod);
}

TEST(MotionJoint, AllJointsFinishTogetherWithinLimits) {
  const MotionPlanner planner = Planner();
  Trajectory t(8192);
  JointVector to = Ready();
  to[0] += 1.2;
  to[1] += 0.3;
  to[3] -= 0.5;
  to[5] += 2.5;
  const CollisionScene empty;
  ASSERT_TRUE(planner.PlanJointMove(Ready(), to, empty, 0.085, &t).ok());
  ASSERT_GT(t.size(), 10);
  EXPECT_LT((t.back() - to).norm(), 1e-12);
  EXPECT_TRUE(planner.CheckLimits(Ready(), t, 1e-9).ok())
      << planner.CheckLimits(Ready(), t, 1e-9).reason();
  // Synchronised: every joint has covered the same fraction of its distance at every period.
  for (int i = 0; i < t.size(); ++i) {
    const double s = (t[i][5] - Ready()[5]) / (to[5] - Ready()[5]);
    for (int j : {0, 1, 3}) {
      EXPECT_NEAR((t[i][j] - Ready()[j]) / (to[j] - Ready()[j]), s, 1e-9);
    }
  }
  // The fastest joint reaches joint_speed_scale of its velocity limit.
  double vmax = 0.0;
  for (int i = 1; i < t.size(); ++i)
    vmax = std::max(vmax, std::abs(t[i][5] - t[i - 1][5]) / kPeriod);
  EXPECT_NEAR(vmax, 0.5 * 3.14, 0.02);
}

TEST(MotionLine, FollowsTheStraightLineWithBoundedSteps) {
  const MotionPlanner planner = Planner();
  Trajectory t(8192);
  const RigidTransform X0 = GripperPose(planner.arm(), Ready());
  RigidTransform X1 = X0;
  X1.translation() += Eigen::Vector3d(0.05, -0.08, -0.15);
  X1.linear() = X0.linear() * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const CollisionScene empty;
  ASSERT_TRUE(planner.PlanLine(Ready(), X1, empty, 0.085, &t).ok());
  ASSERT_TRUE(planner.CheckLimits(Ready(), t, 1e-9).ok());
  JointVector prev = Ready();
  const Eigen::Vector3d dir = (X1.translation() - X0.translation()).normalized();
  for (int i = 0; i < t.size(); ++i) {
    EXPECT_LE((t[i] - prev).cwiseAbs().maxCoeff(), 0.02 + 1e-12);
    const Eigen::Vector3d p = GripperPose(planner.arm(), t[i]).translation() - X0.translation();
    EXPECT_LT((p - p.dot(dir) * dir).norm(), 1e-6) << i;
    prev = t[i];
  }
  const RigidTransform Xe = GripperPose(planner.arm(), t.back());
  EXPECT_LT((Xe.translation() - X1.translation()).norm(), 1e-6);
  EXPECT_LT(Eigen::AngleAxisd(Xe.linear() * X1.linear().transpose()).angle(), 1e-6);
}

TEST(MotionLine, ThroughTheWristSingularityIsRefusedOrSlowedNeverNaN) {
  const MotionPlanner planner = Planner();
  Trajectory t(8192);
  JointVector q = Ready();
  q[4] = 0.05;  // near the wrist singularity (q5 = 0)
  const RigidTransform X0 = GripperPose(planner.arm(), q);
  JointVector q1 = q;
  q1[4] = -0.05;
  RigidTransform X1 = GripperPose(planner.arm(), q1);
  const CollisionScene empty;
  const Status s = planner.PlanLine(q, X1, empty, 0.085, &t);
  for (int i = 0; i < t.size(); ++i) ASSERT_TRUE(t[i].allFinite());
  if (s.ok()) {
    EXPECT_TRUE(planner.CheckLimits(q, t, 1e-9).ok());
  } else {
    EXPECT_NE(std::string(s.reason()).find("line"), std::string::npos);
  }
  (void)X0;
}

TEST(MotionCollision, LinksAndGripperAgainstPlaneAndSuperquadrics) {
  const MotionPlanner planner = Planner();
  CollisionScene scene;
  scene.has_plane = true;
  scene.support_B.n = Eigen::Vector3d::UnitZ();
  scene.support_B.d = 0.0;
  CollisionReport report;
  EXPECT_TRUE(planner.CheckConfiguration(Ready(), scene, 0.085, &report).ok());
  // Table raised to just below the gripper (and above the shoulder).
  const double tcp_z = GripperPose(planner.arm(), Ready()).translation().z();
  scene.support_B.d = -(tcp_z + 0.01);
  const Status s = planner.CheckConfiguration(Ready(), scene, 0.085, &report);
  EXPECT_FALSE(s.ok());
  EXPECT_TRUE(report.collides);
  EXPECT_EQ(report.obstacle, -1);
  EXPECT_GE(report.part, 2) << s.reason();
  // An object where the forearm is.
  scene.support_B.d = 0.0;
  ArmFrames f;
  ForwardKinematics(planner.arm(), Ready(), &f);
  scene.count = 1;
  scene.objects_B[0].shape.a = Eigen::Vector3d(0.03, 0.03, 0.03);
  scene.objects_B[0].X_FS.translation() = 0.5 * (f.X_Bk[2].translation() + f.X_Bk[3].translation());
  EXPECT_FALSE(planner.CheckConfiguration(Ready(), scene, 0.085, &report).ok());
  EXPECT_EQ(report.obstacle, 0);
  EXPECT_EQ(report.part, 3);
  scene.ignore = 0;  // the target is not an obstacle
  EXPECT_TRUE(planner.CheckConfiguration(Ready(), scene, 0.085, &report).ok());
}

TEST(MotionSafety, PlansNeverLeaveTheSafetyBox) {
  ArmOptions arm_options;
  arm_options.safety_box_max[0] = 0.1;  // x beyond 0.1 m is forbidden
  const MotionPlanner planner(ArmModel::FromOptions(arm_options), GripperOptions{}, MotionOptions{},
                              kPeriod);
  Trajectory t(8192);
  JointVector q = Ready();
  q[0] = kPi;  // the tool at negative x... then swing it to positive x
  const CollisionScene empty;
  const Status s = planner.PlanJointMove(q, Ready(), empty, 0.085, &t);
  const double x_ready = GripperPose(planner.arm(), Ready()).translation().x();
  if (x_ready > 0.1) {
    EXPECT_FALSE(s.ok());
    EXPECT_NE(std::string(s.reason()).find("safety box"), std::string::npos) << s.reason();
  } else {
    JointVector q_out = Ready();
    q_out[0] = kPi;
    EXPECT_FALSE(planner.PlanJointMove(Ready(), q_out, empty, 0.085, &t).ok());
  }
}

TEST(MotionJoint, PlanningAllocatesNothing) {
  const MotionPlanner planner = Planner();
  Trajectory t(8192);
  JointVector to = Ready();
  to[0] += 0.5;
  const RigidTransform X1 =
      GripperPose(planner.arm(), Ready()) * Eigen::Translation3d(0.0, 0.0, 0.05);
  CollisionScene scene;
  scene.has_plane = true;
  scene.support_B.n = Eigen::Vector3d::UnitZ();
  scene.count = 1;
  scene.objects_B[0].X_FS.translation() = Eigen::Vector3d(0.5, 0.3, 0.05);
  testing::AllocationScope scope;
  EXPECT_TRUE(planner.PlanJointMove(Ready(), to, scene, 0.085, &t).ok());
  EXPECT_TRUE(planner.PlanLine(Ready(), X1, scene, 0.085, &t).ok());
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace sqgrasp::robot
