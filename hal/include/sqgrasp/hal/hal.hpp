// The arm + gripper hardware interface: everything the layers above need to move joints
// along a planned path and close the gripper to a width with a force, and nothing of how
// (CAN, CANopen, a simulator or a mock).
//
// Shaped after ros2_control's hardware components: a lifecycle with one job per call
// (Configure = open communication and set the nodes up, Activate = power the drives,
// Deactivate, QuickStop, Shutdown) and a cyclic Update(now) that does the real-time
// read/write. Every call returns at once: lifecycle calls start a transition and Update
// carries it out, each with its own timeout, so that no wait is unbounded and tests run
// on a simulated clock. Nothing here throws or allocates after construction.
#pragma once

#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/hal_config.hpp"

namespace sqgrasp::hal {

enum class HalState {
  kUnconfigured,  // no communication
  kConfiguring,   // booting and configuring the nodes
  kInactive,      // nodes configured and operational, drives not powered
  kActivating,    // drives going to operation enabled
  kActive,        // drives enabled and following targets
  kDeactivating,  // drives going to a powered-down state (normal or quick stop)
  kFault,         // something failed; faults() says what; the drives are being stopped
};
const char* ToString(HalState s);

enum class JointMode {
  kCyclicPosition,   // CiA 402 mode 8: a target every SYNC (trajectories)
  kProfilePosition,  // CiA 402 mode 1: the drive plans a point-to-point move
};

struct JointTargets {
  int count{0};
  double position[kMaxJoints]{};  // radians
};

struct JointStates {
  int count{0};
  double position[kMaxJoints]{};  // radians
  double velocity[kMaxJoints]{};  // radians per second
  double torque[kMaxJoints]{};    // per mille of rated torque
  bool enabled[kMaxJoints]{};     // in operation enabled
  bool target_reached[kMaxJoints]{};
  std::int64_t stamp_us{0};  // time of the newest feedback
};

struct GripperCommand {
  double opening{0.0};  // metres between the fingers
  double force{0.0};    // newtons, the most the fingers push with (0x6072 max torque)
  // True for a grasp: arriving at `opening` without touching anything is reported as a
  // fault (FaultKind::kNoObject), since the object was missed or slipped out.
  bool expect_contact{false};
};

struct GripperState {
  bool present{false};
  bool enabled{false};
  double opening{0.0};  // metres
  double force{0.0};    // newtons, from torque actual
  bool moving{false};
  bool reached{false};  // at the commanded opening
  bool contact{false};  // stopped by an object at the force limit
  std::int64_t stamp_us{0};
};

enum class FaultKind {
  kBus,            // transport error, bus-off, error passive
  kBoot,           // no boot-up or NMT start not confirmed
  kSdo,            // SDO abort or timeout during configuration
  kHeartbeatLost,  // a node fell silent
  kEmergency,      // EMCY from a node
  kDriveFault,     // the CiA 402 state machine is in fault
  kStateTimeout,   // a transition did not complete in time
  kLimit,          // a target outside the limits was refused
  kNoObject,       // the gripper closed on nothing
  kInjected,       // injected by a test double
};
const char* ToString(FaultKind k);

struct Fault {
  int node{0};  // CANopen node id (0 = the bus or the master)
  FaultKind kind{FaultKind::kBus};
  std::uint16_t emcy_code{0};
  std::int64_t time_us{0};
  char text[160]{};
};

class ArmGripperHal {
 public:
  static constexpr int kMaxFaults = 16;

  virtual ~ArmGripperHal() = default;

  // Lifecycle: each starts a transition that Update completes (or fails, with a fault).
  virtual Status Configure(std::int64_t now_us) = 0;
  virtual Status Activate(std::int64_t now_us) = 0;
  virtual Status Deactivate(std::int64_t now_us) = 0;
  // Stops the joints on the quick-stop ramp; ends in kInactive.
  virtual Status QuickStop(std::int64_t now_us) = 0;
  // Clears recorded faults and resets faulted drives; from kFault to kInactive, or to
  // kUnconfigured when a node was lost (Configure again).
  virtual Status ResetFaults(std::int64_t now_us) = 0;
  // Stops the nodes' communication (NMT stop) and the SYNC; ends in kUnconfigured.
  virtual Status Shutdown(std::int64_t now_us) = 0;

  // The cyclic step: reads feedback, runs timeouts and transitions, sends commands.
  virtual Status Update(std::int64_t now_us) = 0;

  // Selects the joints' mode (takes effect through Update; mode() reports it).
  virtual Status SetJointMode(JointMode mode, std::int64_t now_us) = 0;
  // CSP: the targets for the next SYNC. PP: a new point-to-point goal.
  virtual Status SetJointTargets(const JointTargets& targets) = 0;
  virtual Status CommandGripper(const GripperCommand& command) = 0;

  virtual HalState state() const = 0;
  virtual JointMode joint_mode() const = 0;
  virtual bool transition_pending() const = 0;  // a lifecycle or mode change is under way
  virtual void ReadJointStates(JointStates* out) const = 0;
  virtual void ReadGripperState(GripperState* out) const = 0;
  // Copies up to `capacity` faults (oldest first); returns how many there are.
  virtual int ReadFaults(Fault* out, int capacity) const = 0;
  virtual int joint_count() const = 0;
};

// A HAL in front of another: forwards every call to `inner` unchanged. Decorators (a limit
// checker, a simulated world that decides what the gripper closes on) derive from it and
// override only the calls they look at or change.
class ForwardingHal : public ArmGripperHal {
 public:
  explicit ForwardingHal(ArmGripperHal* inner) : inner_(inner) {}

  Status Configure(std::int64_t now_us) override { return inner_->Configure(now_us); }
  Status Activate(std::int64_t now_us) override { return inner_->Activate(now_us); }
  Status Deactivate(std::int64_t now_us) override { return inner_->Deactivate(now_us); }
  Status QuickStop(std::int64_t now_us) override { return inner_->QuickStop(now_us); }
  Status ResetFaults(std::int64_t now_us) override { return inner_->ResetFaults(now_us); }
  Status Shutdown(std::int64_t now_us) override { return inner_->Shutdown(now_us); }
  Status Update(std::int64_t now_us) override { return inner_->Update(now_us); }
  Status SetJointMode(JointMode mode, std::int64_t now_us) override {
    return inner_->SetJointMode(mode, now_us);
  }
  Status SetJointTargets(const JointTargets& targets) override {
    return inner_->SetJointTargets(targets);
  }
  Status CommandGripper(const GripperCommand& command) override {
    return inner_->CommandGripper(command);
  }
  HalState state() const override { return inner_->state(); }
  JointMode joint_mode() const override { return inner_->joint_mode(); }
  bool transition_pending() const override { return inner_->transition_pending(); }
  void ReadJointStates(JointStates* out) const override { inner_->ReadJointStates(out); }
  void ReadGripperState(GripperState* out) const override { inner_->ReadGripperState(out); }
  int ReadFaults(Fault* out, int capacity) const override {
    return inner_->ReadFaults(out, capacity);
  }
  int joint_count() const override { return inner_->joint_count(); }

 protected:
  ArmGripperHal* inner() const { return inner_; }

 private:
  ArmGripperHal* inner_;
};

}  // namespace sqgrasp::hal
