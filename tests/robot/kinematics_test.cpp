// Kinematics: forward kinematics, the analytic Jacobian, the UR closed form (every branch)
// and damped least squares, round trip against FK over thousands of random poses and at
// the wrist, elbow and shoulder singularities.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "sqgrasp/robot/arm_model.hpp"
#include "sqgrasp/robot/ik.hpp"

namespace sqgrasp::robot {
namespace {

constexpr double kTol = 1e-6;

JointVector RandomJoints(std::mt19937_64& rng, const ArmModel& arm) {
  JointVector q;
  for (int j = 0; j < kArmJoints; ++j) {
    std::uniform_real_distribution<double> u(arm.position_min[j], arm.position_max[j]);
    q[j] = u(rng);
  }
  return q;
}

void PoseDistance(const RigidTransform& A, const RigidTransform& B, double* dp, double* da) {
  *dp = (A.translation() - B.translation()).norm();
  *da = Eigen::AngleAxisd(A.linear() * B.linear().transpose()).angle();
}

TEST(KinematicsFk, DefaultsAreTheUr5eZeroPose) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  ASSERT_TRUE(arm.options.Validate().ok());
  ASSERT_TRUE(arm.options.HasUrGeometry());
  // At q = 0 the UR5e flange is at x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  const RigidTransform X = FlangePose(arm, JointVector::Zero());
  EXPECT_NEAR(X.translation().x(), -0.425 - 0.3922, 1e-12);
  EXPECT_NEAR(X.translation().y(), -(0.1333 + 0.0996), 1e-12);
  EXPECT_NEAR(X.translation().z(), 0.1625 - 0.0997, 1e-12);
  EXPECT_TRUE(IsRotation(X.linear(), 1e-12));
}

TEST(KinematicsFk, JacobianMatchesNumericDifferences) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const JointVector q = RandomJoints(rng, arm);
    Jacobian J;
    GripperJacobian(arm, q, &J);
    const RigidTransform X0 = GripperPose(arm, q);
    const double h = 1e-7;
    for (int k = 0; k < kArmJoints; ++k) {
      JointVector qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      const RigidTransform Xp = GripperPose(arm, qp), Xm = GripperPose(arm, qm);
      const Eigen::Vector3d v = (Xp.translation() - Xm.translation()) / (2 * h);
      const Eigen::AngleAxisd aa(Xp.linear() * Xm.linear().transpose());
      const Eigen::Vector3d w = aa.angle() * aa.axis() / (2 * h);
      EXPECT_LT((v - J.block<3, 1>(0, k)).norm(), 1e-6) << "joint " << k;
      EXPECT_LT((w - J.block<3, 1>(3, k)).norm(), 1e-6) << "joint " << k;
    }
    (void)X0;
  }
}

TEST(KinematicsUrIk, EveryBranchRoundTripsOverRandomPoses) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  std::mt19937_64 rng(11);
  int branches_total = 0;
  int eight = 0;
  const int kPoses = 5000;
  for (int trial = 0; trial < kPoses; ++trial) {
    const JointVector q = RandomJoints(rng, arm);
    const RigidTransform X = GripperPose(arm, q);
    IkBranches b;
    SolveUrBranches(arm, X, q, &b);
    ASSERT_GE(b.count, 1) << "trial " << trial;
    bool found_original = false;
    for (int i = 0; i < b.count; ++i) {
      ASSERT_TRUE(b.q[i].allFinite());
      double dp = 0, da = 0;
      PoseDistance(GripperPose(arm, b.q[i]), X, &dp, &da);
      EXPECT_LT(dp, kTol) << "trial " << trial << " branch " << i;
      EXPECT_LT(da, kTol) << "trial " << trial << " branch " << i;
      double diff = 0;
      for (int j = 0; j < kArmJoints; ++j)
        diff = std::max(diff, std::abs(WrapAngle(b.q[i][j] - q[j])));
      found_original |= diff < 1e-6;
    }
    EXPECT_TRUE(found_original) << "trial " << trial;
    branches_total += b.count;
    eight += b.count == 8;
  }
  // Most random poses have all 8 branches; the others lie where some branches are out of
  // reach (the other shoulder side cannot reach as far).
  EXPECT_GT(eight, kPoses * 7 / 10);
  EXPECT_GT(branches_total, kPoses * 7);
}

TEST(KinematicsUrIk, NearestBranchIsTheStartingJointsWithinLimits) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  std::mt19937_64 rng(13);
  std::normal_distribution<double> small(0.0, 0.02);
  for (int trial = 0; trial < 2000; ++trial) {
    const JointVector q = RandomJoints(rng, arm);
    JointVector current = q;
    for (int j = 0; j < kArmJoints; ++j) current[j] += small(rng);
    current = current.cwiseMax(arm.position_min).cwiseMin(arm.position_max);
    IkResult r;
    ASSERT_TRUE(SolveNearest(arm, GripperPose(arm, q), current, &r).ok());
    EXPECT_TRUE(arm.WithinLimits(r.q));
    EXPECT_LT(r.position_error, kTol);
    EXPECT_LT(r.angle_error, kTol);
    // Never farther than the joints the pose came from (another branch may be nearer).
    EXPECT_LE((r.q - current).squaredNorm(), (q - current).squaredNorm() + 1e-12) << trial;
  }
}

TEST(KinematicsUrIk, OutOfReachAndNonFiniteAreReported) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  RigidTransform X = RigidTransform::Identity();
  X.translation() = Eigen::Vector3d(2.0, 0.0, 0.3);
  IkResult r;
  const Status s = SolveNearest(arm, X, JointVector::Zero(), &r);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(r.q.allFinite());
  X.translation().x() = std::nan("");
  IkBranches b;
  SolveUrBranches(arm, X, JointVector::Zero(), &b);
  EXPECT_EQ(b.count, 0);
}

struct SingularCase {
  const char* name;
  JointVector q;
  unsigned flag;
};

TEST(KinematicsUrIk, SingularitiesAreReportedNeverNaN) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  JointVector wrist, elbow, shoulder;
  wrist << 0.3, -1.2, 1.4, -0.5, 0.0, 0.7;  // q5 = 0: axes 4 and 6 aligned
  elbow << 0.3, -1.0, 0.0, -0.5, 1.1, 0.7;  // q3 = 0: arm stretched
  // Shoulder: the wrist centre's horizontal distance to the joint-1 axis equals d4.
  // With q2 = -pi/2, q3 = 0 the upper arm is vertical; q4 = -pi/2, q5 = pi/2 put the
  // wrist centre straight above the shoulder offset.
  shoulder << 0.2, -kPi / 2, 0.0, -kPi / 2, kPi / 2, 0.3;
  const SingularCase cases[] = {{"wrist", wrist, kSingularWrist},
                                {"elbow", elbow, kSingularElbow},
                                {"shoulder", shoulder, kSingularShoulder}};
  for (const SingularCase& c : cases) {
    const RigidTransform X = GripperPose(arm, c.q);
    IkBranches b;
    SolveUrBranches(arm, X, c.q, &b);
    EXPECT_NE(b.singular & c.flag, 0u) << c.name;
    ASSERT_GE(b.count, 1) << c.name;
    for (int i = 0; i < b.count; ++i) {
      ASSERT_TRUE(b.q[i].allFinite()) << c.name;
      double dp = 0, da = 0;
      PoseDistance(GripperPose(arm, b.q[i]), X, &dp, &da);
      EXPECT_LT(dp, kTol) << c.name << " branch " << i;
      EXPECT_LT(da, kTol) << c.name << " branch " << i;
    }
    Jacobian J;
    GripperJacobian(arm, c.q, &J);
    EXPECT_LT(Manipulability(J), 1e-6) << c.name;
    // Damped least squares from nearby: finite, reports the small singular value.
    IkResult r;
    JointVector seed = c.q;
    seed.array() += 0.05;
    const Status s = SolveDls(arm, X, seed, DlsOptions{}, &r);
    EXPECT_TRUE(r.q.allFinite()) << c.name;
    EXPECT_NE(r.singular, 0u) << c.name;
    EXPECT_LT(r.min_singular_value, 1e-2) << c.name;
    if (s.ok()) {
      EXPECT_LT(r.position_error, kTol) << c.name;
    } else {
      EXPECT_EQ(s.code(), StatusCode::kNotConverged) << c.name;
    }
  }
}

TEST(KinematicsDls, RoundTripsOverRandomPosesFromNearbySeeds) {
  ArmOptions options;
  options.solver = ArmOptions::Solver::kDls;
  const ArmModel arm = ArmModel::FromOptions(options);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> offset(-0.3, 0.3);
  int converged = 0;
  const int kPoses = 2000;
  for (int trial = 0; trial < kPoses; ++trial) {
    const JointVector q = RandomJoints(rng, arm);
    JointVector seed = q;
    for (int j = 0; j < kArmJoints; ++j) seed[j] += offset(rng);
    const RigidTransform X = GripperPose(arm, q);
    IkResult r;
    const Status s = SolveDls(arm, X, seed, DlsOptions{}, &r);
    ASSERT_TRUE(r.q.allFinite());
    EXPECT_TRUE(arm.WithinLimits(r.q));
    if (s.ok()) {
      ++converged;
      EXPECT_LT(r.position_error, kTol);
      EXPECT_LT(r.angle_error, kTol);
    }
  }
  // A local method: from seeds 0.3 rad away nearly every pose converges.
  EXPECT_GE(converged, kPoses * 99 / 100);
}

TEST(KinematicsDls, WorksForANonUrArm) {
  // A 6-axis arm with an offset wrist (a5 != 0) that the closed form does not cover.
  ArmOptions options;
  options.a[4] = 0.03;
  options.d[1] = 0.02;
  options.solver = ArmOptions::Solver::kDls;
  EXPECT_FALSE(options.HasUrGeometry());
  ASSERT_TRUE(options.Validate().ok());
  options.solver = ArmOptions::Solver::kUr;
  EXPECT_FALSE(options.Validate().ok());
  options.solver = ArmOptions::Solver::kDls;
  const ArmModel arm = ArmModel::FromOptions(options);
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> offset(-0.2, 0.2);
  int converged = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const JointVector q = RandomJoints(rng, arm);
    JointVector seed = q;
    for (int j = 0; j < kArmJoints; ++j) seed[j] += offset(rng);
    IkResult r;
    const RigidTransform X = GripperPose(arm, q);
    if (SolveNearest(arm, X, seed, &r).ok()) {
      ++converged;
      EXPECT_LT(r.position_error, kTol);
      EXPECT_LT(r.angle_error, kTol);
    }
  }
  EXPECT_GE(converged, 990);
}

TEST(KinematicsIk, SolvingAllocatesNothing) {
  const ArmModel arm = ArmModel::FromOptions(ArmOptions{});
  JointVector q;
  q << 0.1, -1.0, 1.2, -0.4, 1.0, 0.3;
  const RigidTransform X = GripperPose(arm, q);
  IkResult r;
  testing::AllocationScope scope;
  for (int i = 0; i < 10; ++i) {
    (void)SolveNearest(arm, X, q, &r);
    (void)SolveDls(arm, X, q, DlsOptions{}, &r);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace sqgrasp::robot
