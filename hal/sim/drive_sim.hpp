// A simulator of CiA 402 drives and a CiA 402 gripper on a CAN transport: the other end
// of what CanopenHal speaks, so that the master is tested against behaviour written from
// CiA 301/402 rather than against itself.
//
// Each node has an object dictionary with the entries the master uses (0x1000, 0x1016,
// 0x1017, PDO communication and mapping 0x1400-0x1A03, the CiA 402 objects), an SDO
// server (expedited and segmented, aborts for unknown objects, read-only entries, length
// mismatches and remapping an enabled PDO), NMT, heartbeat producer and consumer, PDOs
// with SYNC-driven or event-driven transmission, the CiA 402 power state machine, profile
// position (a trapezoid within velocity and acceleration limits), cyclic synchronous
// position (velocity-limited, with the following-error window 0x6065), quick-stop and
// fault-reaction ramps, the reaction to losing the master (0x6007, or fixed), and EMCY. The gripper
// is a drive whose position is the opening; an object between the fingers stops it, and the torque
// then rises to 0x6072 max torque (the grip force).
//
// Faults a test injects: over-current when a drive is in a given state, a node whose
// heartbeat stops, a node that ignores SDO requests, a gripper that closes on nothing, a
// motor that no longer moves (a blocked joint: the following error grows).
// Driven by Update(now) like the master; the sqgrasp-drive-sim program runs it over UDP.
#pragma once

#include <cstdint>

#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/cia402.hpp"
#include "sqgrasp/hal/hal_config.hpp"

namespace sqgrasp::hal {

class DriveSim {
 public:
  static constexpr int kMaxNodes = 16;

  struct NodeParams {
    int node_id{1};
    bool gripper{false};
    // All in counts (and counts per second, per second squared).
    double max_velocity{500000.0};
    double max_acceleration{2000000.0};
    double min_position{-2.0e9};  // the mechanical range; software limits come by SDO
    double max_position{2.0e9};
    double initial_position{0.0};
    double object_width{0.0};  // gripper: an object this wide between the fingers; 0 = none
    // What losing the master (NMT stop, its heartbeat gone) does: -1 = what 0x6007 says
    // (default 1, fault; the master writes it), or a fixed cia402::kAbort* reaction that
    // 0x6007 does not change (a drive that does not implement it; kAbortNone = keeps going).
    int abort_reaction{-1};
  };

  explicit DriveSim(CanTransport* bus);
  ~DriveSim();
  DriveSim(const DriveSim&) = delete;
  DriveSim& operator=(const DriveSim&) = delete;

  // Returns false when full or the id is taken.
  bool AddNode(const NodeParams& params);
  // The joints and the gripper of `config`, starting at mid-range (the gripper open).
  void AddNodesFromConfig(const HalConfig& config, double gripper_object_width_m);

  void Update(std::int64_t now_us);

  // Fault injection (node ids).
  void InjectOverCurrent(int node, cia402::State when_in);
  void SetHeartbeatSilent(int node, bool silent);
  void SetSdoSilent(int node, bool silent);
  void SetGripperObject(int node, double width_counts);
  // The node's motor stops moving whatever it is commanded (blocked, or its power stage
  // lost): its position stays where it is, so a following error grows in CSP.
  void SetStalled(int node, bool stalled);
  // Fixes the reaction to losing the master (NodeParams::abort_reaction) of one node, or of
  // every node for node 0.
  void SetAbortReaction(int node, int reaction);
  // Powers a node off and on again: it boots (boot-up message) with its defaults.
  void PowerCycle(int node);

  // Inspection for tests.
  cia402::State drive_state(int node) const;
  std::uint8_t nmt_state(int node) const;
  double position(int node) const;  // counts
  std::uint32_t ReadObject(int node, std::uint16_t index, std::uint8_t sub) const;
  // The largest torque actual (per mille) the node ever reported.
  int peak_torque(int node) const;
  std::uint64_t syncs_seen() const { return syncs_; }
  std::uint64_t emcy_sent() const { return emcy_sent_; }

 private:
  class Node;
  Node* Find(int node);
  const Node* Find(int node) const;

  CanTransport* bus_;
  Node* nodes_[kMaxNodes]{};
  int node_count_{0};
  std::uint64_t syncs_{0};
  std::uint64_t emcy_sent_{0};
  friend class Node;
};

}  // namespace sqgrasp::hal
