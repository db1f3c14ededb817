// Minimum-jerk move (see trajectory.hpp).
#include "sqgrasp/hal/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp::hal {

MinimumJerkMove::MinimumJerkMove(const JointTargets& from, const JointTargets& to,
                                 double duration_s, const HalJointLimits& limits)
    : from_(from), to_(to), duration_s_(std::max(duration_s, 1e-6)) {
  for (int j = 0; j < from.count && j < kMaxJoints; ++j) {
    const double d = std::abs(to.position[j] - from.position[j]);
    if (limits.max_velocity[j] > 0.0) {
      duration_s_ = std::max(duration_s_, 1.875 * d / limits.max_velocity[j]);
    }
    if (limits.max_acceleration[j] > 0.0) {
      duration_s_ = std::max(duration_s_, std::sqrt(5.7735 * d / limits.max_acceleration[j]));
    }
  }
}

void MinimumJerkMove::Sample(double t_s, JointTargets* out) const {
  const double s = std::clamp(t_s / duration_s_, 0.0, 1.0);
  const double blend = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
  out->count = from_.count;
  for (int j = 0; j < from_.count; ++j) {
    out->position[j] = from_.position[j] + (to_.position[j] - from_.position[j]) * blend;
  }
}

}  // namespace sqgrasp::hal
