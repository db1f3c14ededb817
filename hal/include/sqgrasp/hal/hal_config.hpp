// HalConfig: the `hal:` section of the configuration, plain data with in-class defaults.
//
// Header-only and free of anything but the standard library, so that sqgrasp_io can
// read it without linking the HAL. The defaults describe a UR5e-class 6-axis arm (joint
// limits +-2 pi, elbow +-pi) with a Robotiq 2F-85-class gripper (85 mm stroke, 20-235 N),
// on drives with 20-bit joint-side encoders. config/sqgrasp.yaml documents every key.
#pragma once

#include <array>
#include <string>

namespace sqgrasp::hal {

inline constexpr int kMaxJoints = 8;

struct HalPdoLayout {
  int command_rpdo{1};          // RPDO number (1-4) carrying controlword + target position
  int feedback_tpdo{1};         // TPDO number (1-4) carrying statusword + position actual
  int velocity_torque_tpdo{2};  // TPDO number carrying velocity + torque actual; 0 = none
  int transmission_type{1};     // 1-240: act/transmit on every n-th SYNC
};

struct HalJointLimits {
  int count{6};
  std::array<int, kMaxJoints> node_ids{1, 2, 3, 4, 5, 6, 0, 0};
  // 2^20 counts per revolution of the joint: 2^20 / (2 pi).
  std::array<double, kMaxJoints> counts_per_rad{166886.05, 166886.05, 166886.05, 166886.05,
                                                166886.05, 166886.05, 166886.05, 166886.05};
  std::array<double, kMaxJoints> position_min{-6.283185, -6.283185, -3.141593, -6.283185,
                                              -6.283185, -6.283185, -6.283185, -6.283185};
  std::array<double, kMaxJoints> position_max{6.283185, 6.283185, 3.141593, 6.283185,
                                              6.283185, 6.283185, 6.283185, 6.283185};
  std::array<double, kMaxJoints> max_velocity{3.14, 3.14, 3.14, 3.14, 3.14, 3.14, 3.14, 3.14};
  std::array<double, kMaxJoints> max_acceleration{10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0};
};

struct HalGripperLimits {
  int node_id{7};              // 0 = no gripper
  double counts_per_m{1.0e6};  // one count per micrometre of opening
  double max_opening{0.085};   // metres, fully open
  double rated_force{235.0};   // newtons at 1000 per mille of 0x6072 max torque
  double min_force{20.0};      // newtons, the smallest grip force accepted
  double max_force{235.0};     // newtons, the largest grip force accepted
  double speed{0.15};          // metres per second (profile velocity)
  double acceleration{1.0};    // metres per second squared
};

struct HalSelftest {
  double joint_step{0.05};           // radians each joint moves out and back
  double move_time{0.6};             // seconds for each half of the out-and-back move
  double gripper_open{0.085};        // metres
  double gripper_close{0.010};       // metres
  double gripper_force{40.0};        // newtons
  double position_tolerance{0.002};  // radians (joints) allowed at the end of a move
  // The share of SYNC periods the selftest may miss (called too late to send them) before
  // it reports that the machine cannot keep hal.sync_period_us.
  double max_missed_sync_share{0.05};
};

struct HalConfig {
  std::string transport{"udp"};      // socketcan | udp | inproc
  std::string interface { "can0" };  // SocketCAN interface name
  int udp_port{0};                   // local UDP port of the loopback bus; 0 = ephemeral
  int udp_peer_port{0};              // where the other end listens; 0 = learn from its frames
  int master_node_id{127};           // node id of sqgrasp's own heartbeat
  int sync_period_us{4000};
  // The shortest SYNC period this machine is taken to keep: a shorter sync_period_us is
  // refused at start. What it really keeps is measured by `sqgrasp hal selftest`, which
  // fails when more than selftest.max_missed_sync_share of the periods are missed.
  int min_sync_period_us{1000};
  int heartbeat_producer_ms{100};  // sqgrasp's heartbeat, and each node's (0x1017)
  int heartbeat_consumer_ms{400};  // a node silent this long is a fault (both ways, 0x1016)
  int sdo_timeout_ms{200};
  int boot_timeout_ms{3000};         // boot-up after NMT reset, and NMT start
  int state_timeout_ms{1500};        // CiA 402 transitions (enable, disable, quick stop)
  double following_tolerance{0.05};  // radians between commanded and actual in CSP
  std::string frame_log;             // candump log file; empty = off
  bool start_simulator{false};       // sqgrasp starts sqgrasp-drive-sim itself
  std::string simulator_path;        // empty = next to the sqgrasp binary
  HalPdoLayout pdo;
  HalJointLimits joints;
  HalGripperLimits gripper;
  HalSelftest selftest;
};

}  // namespace sqgrasp::hal
