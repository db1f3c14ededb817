// The CANopen master behind ArmGripperHal: the arm's joints and the gripper are CiA 402
// nodes on one CAN transport.
//
// Configure: per node, NMT reset communication and wait for the boot-up; check the device
// type (0x1000 must say CiA 402); set the heartbeats (0x1017, 0x1016 watching sqgrasp);
// remap the command RPDO and the feedback TPDOs the CiA 301 way (disable the PDO, clear
// the mapping count, write the entries, set the count, enable); set the mode of
// operation, the interpolation period, software position limits, profile velocity and
// accelerations; NMT start and wait for the operational heartbeat. Nodes are configured
// in parallel, one SDO transfer at a time each.
//
// Every Update: take the received frames (feedback PDOs, heartbeats, EMCY, SDO replies),
// run timeouts, and when a SYNC period has passed send SYNC followed by each node's
// command RPDO (controlword + target; the gripper also max torque). Drives apply an RPDO
// at the SYNC after it arrives and sample feedback at each SYNC, so a target set before
// SYNC k is reported as actual position in the feedback of SYNC k+2 (two periods).
//
// Fault reaction: any fault (EMCY, a drive in fault, a silent node, a bus error, a
// transition that timed out) is recorded with a readable text and every drive is sent
// quick stop by controlword, a node whose heartbeat was lost included (it may only have
// lost its heartbeat); the HAL state is kFault until ResetFaults, and transition_pending()
// holds until feedback sampled after the quick stop command shows every reachable drive
// stopped (or the state timeout passes); a node cut off (heartbeat lost, or a transfer
// failed after its drive had run) is judged too while its feedback still comes. A node that
// failed its configuration before its drive ever reported is sent nothing more until
// Configure; one that fails a later transfer (a mode change) gets the quick stop like the
// rest. Every fault path goes through Trip, and every end of
// communication through DropCommunication. Each node's 0x6007 (abort connection option
// code) is set to quick stop, so that a drive losing the master's heartbeat or told NMT
// stop stops itself too. Shutdown ends with every drive in Switch on disabled (0x0000
// sent and confirmed by feedback after it) before NMT stop.
#pragma once

#include <cstdarg>
#include <cstdint>

#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/canopen.hpp"
#include "sqgrasp/hal/cia402.hpp"
#include "sqgrasp/hal/hal.hpp"
#include "sqgrasp/hal/hal_config.hpp"

namespace sqgrasp::hal {

class CanopenHal final : public ArmGripperHal {
 public:
  static constexpr int kMaxNodes = kMaxJoints + 1;
  static constexpr int kMaxSteps = 48;

  enum class NodePhase { kOff, kBooting, kScript, kStarting, kReady, kLost, kFailed };
  static const char* ToString(NodePhase p);

  // What the selftest and diagnostics show of one node.
  struct NodeView {
    int node_id{0};
    bool gripper{false};
    NodePhase phase{NodePhase::kOff};
    std::uint8_t nmt_state{0xFF};
    cia402::State drive_state{cia402::State::kNotReadyToSwitchOn};
    std::uint16_t statusword{0};
    std::uint32_t device_type{0};
    std::int8_t mode_display{0};
    int steps_done{0};
  };

  // `config` must be valid (as io::LoadConfig checks); `bus` must outlive this object.
  CanopenHal(const HalConfig& config, CanTransport* bus);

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
  JointMode joint_mode() const override { return joint_mode_; }
  bool transition_pending() const override;
  void ReadJointStates(JointStates* out) const override;
  void ReadGripperState(GripperState* out) const override;
  int ReadFaults(Fault* out, int capacity) const override;
  int joint_count() const override { return joint_count_; }

  int node_count() const { return node_count_; }
  NodeView node(int i) const;
  std::uint64_t sync_count() const { return sync_count_; }
  std::int64_t last_sync_us() const { return last_sync_us_; }
  std::uint64_t late_syncs() const { return late_syncs_; }

 private:
  struct Step {
    std::uint16_t index{0};
    std::uint8_t sub{0};
    std::uint8_t size{0};  // bytes to write; 0 = an upload
    std::uint32_t value{0};
    std::uint32_t expect_mask{0};  // uploads: (read & mask) must equal value & mask
  };

  enum class SetPoint { kIdle, kHigh, kLow };

  struct Node {
    int id{0};
    int joint{-1};  // index into the joint arrays; -1 for the gripper
    bool gripper{false};
    double counts_per_unit{1.0};
    canopen::SdoClient sdo;
    NodePhase phase{NodePhase::kOff};
    std::int64_t phase_deadline_us{0};
    std::int64_t retry_us{0};
    Step steps[kMaxSteps]{};
    int step_count{0};
    int step_pos{0};
    bool step_started{false};
    std::uint8_t nmt_state{0xFF};
    std::int64_t last_heartbeat_us{0};
    std::uint32_t device_type{0};
    std::int8_t mode_display{0};
    // CiA 402 control and feedback.
    cia402::Goal goal{cia402::Goal::kDisabled};
    // The first SYNC whose commands carry `goal`, and the SYNC after which the newest
    // feedback arrived: feedback shows a command two SYNC periods after it was sent, so a
    // state is judged only from feedback_sync >= goal_sync + 2 (Fresh).
    std::uint64_t goal_sync{0};
    std::uint64_t feedback_sync{0};
    int fault_reset{0};  // cycles of the reset edge still to send
    std::int64_t reset_grace_until_us{0};
    std::uint16_t statusword{0};
    bool feedback_seen{false};
    std::int32_t position{0};
    std::int32_t velocity{0};
    std::int16_t torque{0};
    std::int64_t feedback_us{0};
    std::int32_t target{0};
    std::int32_t sent_target{0};
    std::int64_t sent_us{0};
    std::uint16_t max_torque{1000};
    SetPoint set_point{SetPoint::kIdle};
    bool set_point_pending{false};
    bool expect_contact{false};
    bool command_acked{false};
    bool no_object_reported{false};
    bool faulted{false};  // a fault is recorded for this node since the last reset
  };

  void Dispatch(const CanFrame& f);
  Node* NodeById(int id);
  void BuildConfigScript(Node& n);
  void AddStep(Node& n, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
               std::uint32_t value);
  void AddCheck(Node& n, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                std::uint32_t mask);
  void AddPdoMapping(Node& n, std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                     const std::uint32_t* entries, int count);
  void RunNode(Node& n);
  void RunScript(Node& n);
  void CheckDrive(Node& n);
  void SendCommands();
  void UpdateLifecycle();
  // True when every configured drive's fresh feedback satisfies `pred`.
  bool AllDrives(bool (*pred)(cia402::State)) const;
  bool Fresh(const Node& n) const { return n.feedback_sync >= n.goal_sync + 2; }
  // Out of the cyclic exchange but perhaps still listening: its heartbeat was lost, or it
  // failed a transfer after its drive had reported feedback (not one that never finished
  // its configuration, which is sent nothing).
  static bool CutOffButMayHear(const Node& n) {
    return n.phase == NodePhase::kLost || (n.phase == NodePhase::kFailed && n.feedback_seen);
  }
  void SetGoal(Node& n, cia402::Goal goal);
  void SetGoalAll(cia402::Goal goal);
  void HoldPosition(Node& n) { n.target = n.position; }

  // What a fault means for the node it names: it still takes part (kNone), it fell silent
  // or left operational (kLost), or its boot or configuration failed (kFailed). A lost or
  // failed node is sent no commands, and ResetFaults then leaves the HAL unconfigured.
  enum class NodeLoss { kNone, kLost, kFailed };

  // Adds a fault to the list (an EMCY replaces the drive fault it explains); false when
  // the list is full. Recording alone changes no state: a missed grasp is only reported.
  bool RecordFaultV(int node, FaultKind kind, std::uint16_t code, const char* format, va_list args)
      __attribute__((format(printf, 5, 0)));
  void RecordFault(int node, FaultKind kind, std::uint16_t code, const char* format, ...)
      __attribute__((format(printf, 5, 6)));
  // The fault reaction, the one way into kFault: records the fault of `node` (nullptr: the
  // bus or the master), marks the node by `loss` and enters the safe state.
  void Trip(Node* node, NodeLoss loss, FaultKind kind, std::uint16_t code, const char* format, ...)
      __attribute__((format(printf, 6, 7)));
  void TripV(Node* node, NodeLoss loss, FaultKind kind, std::uint16_t code, const char* format,
             va_list args) __attribute__((format(printf, 6, 0)));
  // The safe state, which the HAL state kFault holds: every drive sent toward quick stop,
  // a pending mode change or shutdown dropped, commands refused until ResetFaults. Only
  // Trip and TransportFailed call it.
  void EnterSafeState(Node* node, NodeLoss loss);
  // A send or receive the transport refused: a kBus fault, recorded once until the next
  // Configure or ResetFaults (a broken transport fails every call); trips every time.
  void TransportFailed(const char* format, ...) __attribute__((format(printf, 2, 3)));
  // Ends the cyclic traffic (SYNC, the master's heartbeat, RPDOs) and any shutdown under
  // way; with `stop_nodes` the nodes are first sent NMT stop, else they find the master
  // silent by their heartbeat consumers. The only place communication stops.
  void DropCommunication(bool stop_nodes);
  // After DropCommunication: every node off (with `abandon_transfers`, its SDO transfer
  // aborted) and the HAL unconfigured until Configure.
  void ReleaseNodes(bool abandon_transfers);
  void Send(const CanFrame& f);
  Status Busy(const char* what) const;

  HalConfig config_;
  CanTransport* bus_;
  Node nodes_[kMaxNodes];
  int node_count_{0};
  int joint_count_{0};
  Node* gripper_{nullptr};
  HalState state_{HalState::kUnconfigured};
  JointMode joint_mode_{JointMode::kCyclicPosition};
  JointMode pending_mode_{JointMode::kCyclicPosition};
  bool mode_change_{false};
  bool shutting_down_{false};
  std::int64_t now_us_{0};
  std::int64_t transition_deadline_us_{0};
  bool communicating_{false};  // SYNC and heartbeat running
  std::int64_t next_sync_us_{0};
  std::int64_t next_heartbeat_us_{0};
  std::int64_t last_sync_us_{0};
  std::uint64_t sync_count_{0};
  std::uint64_t late_syncs_{0};
  Fault faults_[kMaxFaults];
  int fault_count_{0};
  bool bus_fault_reported_{false};
  // In kFault: every reachable drive's fresh feedback shows it stopped (not enabled, not
  // in quick stop active), or the state timeout has passed; until then a transition is
  // pending.
  bool stop_confirmed_{true};
  std::int64_t stop_deadline_us_{0};
};

}  // namespace sqgrasp::hal
