// A minimum-jerk joint move for cyclic synchronous position mode: the caller samples it
// at each SYNC and hands the result to ArmGripperHal::SetJointTargets. Minimum jerk
// (a quintic with zero velocity and acceleration at both ends) keeps every drive's
// reference smooth, and all joints share one duration so they move together.
#pragma once

#include "sqgrasp/hal/hal.hpp"

namespace sqgrasp::hal {

class MinimumJerkMove {
 public:
  // From `from` to `to` in `duration_s`, stretched when needed so that no joint exceeds
  // its velocity or acceleration limit (peak velocity 1.875 d/T, peak acceleration
  // 5.7735 d/T^2 for a distance d over T).
  MinimumJerkMove(const JointTargets& from, const JointTargets& to, double duration_s,
                  const HalJointLimits& limits);

  double duration() const { return duration_s_; }
  // The targets at time `t_s` after the start (clamped to [0, duration]).
  void Sample(double t_s, JointTargets* out) const;

 private:
  JointTargets from_;
  JointTargets to_;
  double duration_s_{0.0};
};

}  // namespace sqgrasp::hal
