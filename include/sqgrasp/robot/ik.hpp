// Inverse kinematics of the 6-axis arm (arm_model.hpp): the closed form for the UR
// geometry (up to 8 branches: shoulder left/right x wrist up/down x elbow up/down, after
// Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10 arms", 2013)
// and damped least squares for any 6-axis DH arm. Both solve for the gripper frame G in
// the base frame B, never return a non-finite joint value, and allocate nothing.
//
// Singularities are reported, not hidden: the closed form flags the wrist (sin q5 ~ 0:
// q6 is then taken from the seed, since only q4 + q6 is determined), the elbow (the arm
// stretched or folded: the two elbow branches coincide) and the shoulder (the wrist
// centre's horizontal distance to the joint-1 axis equals d4: the shoulder branches
// coincide). Damped least squares reports the smallest singular value at its answer
// (and kSingularWrist below 0.01, whichever joints cause it).
#pragma once

#include <array>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/robot/arm_model.hpp"

namespace sqgrasp::robot {

inline constexpr int kMaxIkBranches = 8;

enum IkSingularity : unsigned {
  kSingularNone = 0,
  kSingularWrist = 1u << 0,
  kSingularElbow = 1u << 1,
  kSingularShoulder = 1u << 2,
};

struct IkBranches {
  int count{0};
  std::array<JointVector, kMaxIkBranches> q{};  // each wrapped to (-pi, pi]
  unsigned singular{kSingularNone};             // IkSingularity bits
};

// Every closed-form solution for X_BG (UR geometry only: ArmOptions::HasUrGeometry).
// `seed` supplies q6 at a wrist singularity. count = 0 when the pose is out of reach.
void SolveUrBranches(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& seed,
                     IkBranches* out);

struct DlsOptions {
  int max_iterations{200};
  double position_tolerance{1e-9};  // m
  double angle_tolerance{1e-9};     // rad
  double damping{1e-4};             // the bias of the damping lambda = |e|^2 + damping^2
  double max_step{0.2};             // rad per iteration, per joint
};

struct IkResult {
  JointVector q{JointVector::Zero()};
  double position_error{0.0};  // m, |p_BG(q) - p_BG target|
  double angle_error{0.0};     // rad
  int iterations{0};
  int branch{-1};  // closed form: which branch was taken
  unsigned singular{kSingularNone};
  double min_singular_value{0.0};  // of the Jacobian at q
};

// Damped least squares from `seed`, joints kept within limits. kNotConverged when it ends
// farther than the tolerances (result still finite, the best it found).
Status SolveDls(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& seed,
                const DlsOptions& options, IkResult* result);

// The solution nearest to `current` (sum of squared joint differences), within limits:
// with the UR closed form each branch is shifted by multiples of 2 pi to the equivalent
// nearest `current` inside the limits; with DLS, a solve seeded at `current`. kNotFound
// when no solution reaches the pose within limits; the reason says why.
Status SolveNearest(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& current,
                    IkResult* result);

// Every solution within limits, nearest to `current` first (as SolveNearest, each branch at
// its equivalent nearest `current`): the UR closed form gives up to 8, DLS one. Returns how
// many were written to out (capacity kMaxIkBranches).
int SolveAllWithinLimits(const ArmModel& arm, const RigidTransform& X_BG,
                         const JointVector& current, std::array<JointVector, kMaxIkBranches>* out);

// Wraps an angle to (-pi, pi].
double WrapAngle(double angle);

}  // namespace sqgrasp::robot
