// A mock ArmGripperHal for in-process tests of the layers above (sequencing, inverse
// kinematics): no bus, but the same lifecycle, limits and fault reporting as CanopenHal.
//
// It records every command it is given (with the time of the last Update, and whether it
// was accepted), moves the joints and the gripper either instantly or at their velocity
// limits, and injects faults on demand: a fault on a node (the HAL goes to kFault and the
// joints stop where they are), a failure of the next N SetJointTargets calls (the
// ros2_control "fail on the Nth call" double), an object between the gripper's fingers.
#pragma once

#include <cstdint>

#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/hal.hpp"

namespace sqgrasp::hal {

class MockHal final : public ArmGripperHal {
 public:
  enum class CommandKind {
    kConfigure,
    kActivate,
    kDeactivate,
    kQuickStop,
    kResetFaults,
    kShutdown,
    kSetJointMode,
    kJointTargets,
    kGripper,
  };
  struct Record {
    CommandKind kind{CommandKind::kConfigure};
    std::int64_t time_us{0};
    bool accepted{false};
    JointTargets joints;
    GripperCommand gripper;
    JointMode mode{JointMode::kCyclicPosition};
  };

  // `instant`: targets are reached at the next Update; otherwise joints move at most
  // max_velocity and the gripper at its speed. Lifecycle transitions complete at the
  // first Update at least `transition_us` after they were asked for.
  MockHal(const HalConfig& config, bool instant, std::size_t record_capacity = 4096,
          std::int64_t transition_us = 0);

  Status Configure(std::int64_t now_us) override;
  Status Activate(std::int64_t now_us) override;
  Status Deactivate(std::int64_t now_us) override;
  Status QuickStop(std::int64_t now_us) override;
  Status ResetFaults(std::int64_t now_us) override;
  Status Shutdown(std::int64_t now_us) override;
  Status Update(std::int64_t now_us) override;
  Status SetJointMode(JointMode mode, std::int64_t now_us) override;
  Status SetJointTargets(const JointTargets& targets) override;
  Status CommandGripper(const GripperCommand& command) override;

  HalState state() const override { return state_; }
  JointMode joint_mode() const override { return mode_; }
  bool transition_pending() const override { return pending_ != state_; }
  void ReadJointStates(JointStates* out) const override { *out = joints_; }
  void ReadGripperState(GripperState* out) const override { *out = gripper_; }
  int ReadFaults(Fault* out, int capacity) const override;
  int joint_count() const override { return config_.joints.count; }

  // Fault injection.
  void InjectFault(int node, FaultKind kind, const char* text);
  void FailNextJointTargets(int count) { fail_joint_targets_ = count; }
  void SetGripperObject(double width_m) { object_width_ = width_m; }

  // Inspection.
  const Ring<Record>& records() const { return records_; }
  int CountOf(CommandKind kind) const;
  // The last accepted joint targets (what the drives were told).
  const JointTargets& last_targets() const { return targets_; }

 private:
  void Log(CommandKind kind, bool accepted, const JointTargets* j, const GripperCommand* g);
  // "cannot <what> while <state>".
  Status Busy(const char* what) const;
  // Starts a transition: in `via` now, in `to` at the first Update transition_us later.
  void Begin(HalState via, HalState to, std::int64_t now_us);
  // A lifecycle call allowed only in `from_ok`; logged as `kind` either way.
  Status Transition(CommandKind kind, HalState from_ok, HalState via, HalState to,
                    std::int64_t now_us, const char* what);
  void AddFault(int node, FaultKind kind, const char* text);

  HalConfig config_;
  bool instant_;
  std::int64_t transition_us_;
  Ring<Record> records_;
  HalState state_{HalState::kUnconfigured};
  HalState pending_{HalState::kUnconfigured};
  std::int64_t pending_at_us_{0};
  JointMode mode_{JointMode::kCyclicPosition};
  JointStates joints_;
  JointTargets targets_;
  GripperState gripper_;
  GripperCommand gripper_command_;
  bool gripper_commanded_{false};
  double object_width_{0.0};
  int fail_joint_targets_{0};
  std::int64_t now_us_{0};
  Fault faults_[kMaxFaults];
  int fault_count_{0};
};

}  // namespace sqgrasp::hal
