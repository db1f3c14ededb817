// Motion planning for the arm (arm_model.hpp): joint-space moves with synchronised
// trapezoidal profiles, Cartesian straight lines of the gripper frame solved by IK at every
// SYNC period, and the checks every planned move passes before a drive sees it: joint
// limits, velocity and acceleration limits between consecutive periods, a bounded joint
// step, the safety box for the TCP, and collisions of the arm's links (capsules built from
// the DH model) and the gripper (capsules around its palm and fingers) with the support
// plane and the scene's superquadrics. Config section `motion`.
//
// A trajectory is the joint targets for consecutive SYNC periods (CiA 402 mode 8), from the
// first period after the start to the goal, sampled once when planned into storage sized at
// construction: streaming it is copying one sample per period. Nothing here allocates after
// construction.
#pragma once

#include <array>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/fit/superquadric.hpp"
#include "sqgrasp/grasp/gripper.hpp"
#include "sqgrasp/robot/arm_model.hpp"

namespace sqgrasp::robot {

inline constexpr int kMaxCollisionObjects = 32;

struct MotionOptions {
  double joint_speed_scale{0.5};    // fraction of each joint's velocity and acceleration limit
  double linear_speed{0.10};        // m/s, along Cartesian lines
  double linear_acceleration{0.5};  // m/s^2
  double angular_speed{0.8};        // rad/s of the gripper's rotation along a line
  double max_joint_step{0.02};      // rad, largest joint change between periods on a line
  double collision_margin{0.01};    // m, least distance of links and gripper to obstacles
  double check_step{0.01};          // m (TCP) or rad (joints) between collision checks
  int max_points{8192};             // capacity of one trajectory, periods
  Status Validate() const;
};

// The obstacles, in the base frame B. `ignore` (an object index, -1 none) is excluded:
// the target while it is approached, grasped and carried.
struct CollisionScene {
  bool has_plane{false};
  Plane support_B;
  int count{0};
  std::array<Superquadric, kMaxCollisionObjects> objects_B{};
  int ignore{-1};
};

class Trajectory {
 public:
  explicit Trajectory(int capacity);
  void Clear() { count_ = 0; }
  bool Push(const JointVector& q);
  int size() const { return count_; }
  int capacity() const { return static_cast<int>(points_.size()); }
  const JointVector& operator[](int i) const { return points_[i]; }
  const JointVector& back() const { return points_[count_ - 1]; }

 private:
  std::vector<JointVector> points_;
  int count_{0};
};

// Where and why a configuration collides: the part (1..6 an arm link, 7 the gripper) and
// the obstacle (-1 the support plane, k object k).
struct CollisionReport {
  bool collides{false};
  int part{0};
  int obstacle{0};
  double clearance{0.0};  // m, the smallest found (negative: penetration)
};

class MotionPlanner {
 public:
  // `period_s`: the SYNC period the trajectories are sampled at.
  MotionPlanner(const ArmModel& arm, const GripperOptions& gripper, const MotionOptions& options,
                double period_s);

  // A straight joint-space move from `from` to `to`, every joint on one trapezoidal profile
  // so that all start and finish together, none beyond joint_speed_scale of its limits.
  Status PlanJointMove(const JointVector& from, const JointVector& to, const CollisionScene& scene,
                       double opening, Trajectory* out) const;
  // A straight line of the gripper frame from FK(from) to X_BG_goal (position linear,
  // rotation by slerp) on a trapezoidal profile, IK nearest to the previous period's joints
  // at every period; slowed down until every joint keeps its limits, refused when a joint
  // would jump more than max_joint_step (a branch change near a singularity).
  Status PlanLine(const JointVector& from, const RigidTransform& X_BG_goal,
                  const CollisionScene& scene, double opening, Trajectory* out) const;

  // Joint limits, the safety box and collisions of one configuration (gripper open at
  // `opening`).
  Status CheckConfiguration(const JointVector& q, const CollisionScene& scene, double opening,
                            CollisionReport* report) const;
  // Every sample of a trajectory, starting from `from`, against every limit of the arm:
  // positions, velocity and acceleration by finite differences at `period_s` (with a
  // relative tolerance), the safety box. For tests and as a last check before streaming.
  Status CheckLimits(const JointVector& from, const Trajectory& t, double tolerance) const;

  const ArmModel& arm() const { return arm_; }
  const MotionOptions& options() const { return options_; }
  double period() const { return period_s_; }

 private:
  Status CheckPath(const JointVector& from, const Trajectory& t, const CollisionScene& scene,
                   double opening, const char* what) const;
  ArmModel arm_;
  GripperOptions gripper_;
  MotionOptions options_;
  double period_s_;
};

// The trapezoidal profile of a path parameter s from 0 to 1 with speed at most v and
// acceleration at most a (both per second): its duration, and s at time t.
double TrapezoidDuration(double v, double a);
double TrapezoidAt(double t, double v, double a);

}  // namespace sqgrasp::robot
