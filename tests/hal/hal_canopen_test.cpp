// The CANopen master (CanopenHal) against the drive simulator on the in-process bus, on a
// simulated clock: boot and configuration (NMT, SDO, PDO mapping, heartbeats), every
// CiA 402 transition, CSP timing against SYNC, profile position, the gripper's force
// limit, and each injected fault ending in a safe, reported state within a bounded time.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "hal_test_rig.hpp"
#include "sqgrasp/hal/trajectory.hpp"

namespace sqgrasp::hal {
namespace {

using cia402::State;
using testing::Rig;

TEST(HalCanopenTest, ConfigureBootsAndMapsEveryNode) {
  Rig rig;
  ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() != HalState::kConfiguring; }, 5'000'000));
  ASSERT_EQ(rig.hal_.state(), HalState::kInactive) << rig.FirstFault();
  for (int i = 0; i < rig.hal_.node_count(); ++i) {
    const int id = rig.hal_.node(i).node_id;
    const bool gripper = rig.hal_.node(i).gripper;
    EXPECT_EQ(rig.sim_.nmt_state(id), canopen::kNmtOperational) << id;
    EXPECT_EQ(rig.hal_.node(i).device_type & 0xFFFF, 402u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1017, 0), 100u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1016, 1), (127u << 16) | 400u);
    // Command RPDO1: controlword + target (+ max torque for the gripper), on every SYNC.
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1400, 1), 0x200u + id);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1400, 2), 1u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1600, 0), gripper ? 3u : 2u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1600, 1), 0x60400010u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1600, 2), 0x607A0020u);
    // Feedback TPDO1 and velocity/torque TPDO2, bit 30 set: no remote request.
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1800, 1), 0x40000180u + id);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1A00, 0), 2u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1A00, 1), 0x60410010u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1A00, 2), 0x60640020u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1801, 1), 0x40000280u + id);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1A01, 1), 0x606C0020u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x6061, 0), gripper ? 1u : 8u);
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x60C2, 1), 40u);  // 4 ms in 100 us units
    EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled);
  }
  // Software limits of the elbow (+-pi) in counts.
  EXPECT_EQ(static_cast<std::int32_t>(rig.sim_.ReadObject(3, 0x607D, 2)),
            static_cast<std::int32_t>(std::lround(3.141593 * 166886.05)));
  // The master's heartbeat is on the bus.
  int master_heartbeats = 0;
  for (const auto& tf : rig.frames_) master_heartbeats += tf.frame.id == 0x700 + 127;
  EXPECT_GT(master_heartbeats, 0);
}

TEST(HalCanopenTest, PdoRemapFollowsDisableClearWriteCountEnable) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  // Find the SDO downloads to node 1's RPDO1 objects, in order.
  std::vector<std::pair<std::uint16_t, std::uint32_t>> writes;
  for (const auto& tf : rig.frames_) {
    const CanFrame& f = tf.frame;
    if (f.id != 0x601 || (f.data[0] & 0xE0) != 0x20) continue;
    const std::uint16_t index = GetU16(f.data + 1);
    if (index == 0x1400 || index == 0x1600) {
      writes.push_back({static_cast<std::uint16_t>(index << 4 | f.data[3]), GetU32(f.data + 4)});
    }
  }
  ASSERT_EQ(writes.size(), 7u);
  EXPECT_EQ(writes[0], (std::pair<std::uint16_t, std::uint32_t>{0x4001, 0x80000201u}));  // disable
  EXPECT_EQ(writes[1].first, 0x4002);                                           // transmission type
  EXPECT_EQ(writes[2], (std::pair<std::uint16_t, std::uint32_t>{0x6000, 0u}));  // count 0
  EXPECT_EQ(writes[3], (std::pair<std::uint16_t, std::uint32_t>{0x6001, 0x60400010u}));
  EXPECT_EQ(writes[4], (std::pair<std::uint16_t, std::uint32_t>{0x6002, 0x607A0020u}));
  EXPECT_EQ(writes[5], (std::pair<std::uint16_t, std::uint32_t>{0x6000, 2u}));      // count
  EXPECT_EQ(writes[6], (std::pair<std::uint16_t, std::uint32_t>{0x4001, 0x201u}));  // enable
}

TEST(HalCanopenTest, ActivationWalksTheStateMachine) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(rig.sim_.drive_state(id), State::kOperationEnabled);
  // The controlwords sent to node 2, without repeats: shutdown, switch on, enable.
  std::vector<std::uint16_t> cws;
  for (const auto& tf : rig.frames_) {
    if (tf.frame.id != 0x202) continue;
    const std::uint16_t cw = GetU16(tf.frame.data);
    if (cws.empty() || cws.back() != cw) cws.push_back(cw);
  }
  EXPECT_EQ(cws, (std::vector<std::uint16_t>{0x06, 0x07, 0x0F}));
  JointStates js;
  rig.hal_.ReadJointStates(&js);
  for (int j = 0; j < 6; ++j) EXPECT_TRUE(js.enabled[j]);
}

TEST(HalCanopenTest, DeactivateAndShutdown) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  ASSERT_TRUE(rig.hal_.Deactivate(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kInactive; }, 2'000'000));
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(rig.sim_.drive_state(id), State::kReadyToSwitchOn);
  ASSERT_TRUE(rig.hal_.Activate(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kActive; }, 2'000'000));
  ASSERT_TRUE(rig.hal_.Shutdown(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kUnconfigured; }, 2'000'000));
  rig.Step();
  for (int id = 1; id <= 7; ++id) {
    EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled);
    EXPECT_EQ(rig.sim_.nmt_state(id), canopen::kNmtStopped);
  }
}

TEST(HalCanopenTest, QuickStopEndsSwitchOnDisabled) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  ASSERT_TRUE(rig.hal_.QuickStop(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kInactive; }, 2'000'000));
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled);
  bool saw_quick_stop = false;
  for (const auto& tf : rig.frames_)
    saw_quick_stop |= tf.frame.id == 0x203 && GetU16(tf.frame.data) == 0x02;
  EXPECT_TRUE(saw_quick_stop);
}

TEST(HalCanopenTest, CspTargetsFollowSyncWithTwoPeriodLatency) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  JointStates js;
  rig.hal_.ReadJointStates(&js);
  JointTargets from{};
  from.count = 6;
  for (int j = 0; j < 6; ++j) from.position[j] = js.position[j];
  JointTargets to = from;
  for (int j = 0; j < 6; ++j) to.position[j] += 0.1 * (j + 1) * (j % 2 ? -1 : 1);
  const MinimumJerkMove move(from, to, 0.5, rig.config_.joints);
  rig.frames_.clear();
  const std::int64_t start = rig.now_;
  std::uint64_t syncs = rig.hal_.sync_count();
  while (rig.now_ - start < 700'000) {
    // Set the next target right before the Update that sends the SYNC.
    JointTargets t;
    move.Sample((rig.now_ + 1000 - start) * 1e-6, &t);
    if (rig.hal_.sync_count() != syncs || rig.now_ == start) {
      ASSERT_TRUE(rig.hal_.SetJointTargets(t).ok());
    }
    syncs = rig.hal_.sync_count();
    rig.Step();
  }
  // SYNCs come exactly every 4 ms, each followed by one RPDO per node before the next.
  std::vector<std::int64_t> sync_times;
  std::vector<std::int32_t> target_j3;  // node 3 RPDO targets, one per SYNC
  std::vector<std::int32_t> actual_j3;  // node 3 TPDO positions, one per SYNC
  int rpdos_since_sync = -1;
  for (const auto& tf : rig.frames_) {
    const CanFrame& f = tf.frame;
    if (f.id == 0x080) {
      if (rpdos_since_sync >= 0) {
        EXPECT_EQ(rpdos_since_sync, 7);
      }
      rpdos_since_sync = 0;
      sync_times.push_back(tf.time_us);
    } else if (f.id >= 0x201 && f.id <= 0x207) {
      ++rpdos_since_sync;
      if (f.id == 0x203) target_j3.push_back(static_cast<std::int32_t>(GetU32(f.data + 2)));
    } else if (f.id == 0x183) {
      actual_j3.push_back(static_cast<std::int32_t>(GetU32(f.data + 2)));
    }
  }
  ASSERT_GT(sync_times.size(), 150u);
  for (std::size_t i = 1; i < sync_times.size(); ++i) {
    EXPECT_EQ(sync_times[i] - sync_times[i - 1], 4000);
  }
  // The feedback sampled at SYNC k+2 is the target sent after SYNC k.
  ASSERT_GE(actual_j3.size(), target_j3.size() - 2);
  int moving = 0;
  for (std::size_t k = 0; k + 2 < target_j3.size() && k + 2 < actual_j3.size(); ++k) {
    EXPECT_EQ(actual_j3[k + 2], target_j3[k]) << "sync " << k;
    moving += target_j3[k] != target_j3[0];
  }
  EXPECT_GT(moving, 100);
  rig.hal_.ReadJointStates(&js);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(js.position[j], to.position[j], 1e-5);
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

TEST(HalCanopenTest, TargetsOutsideLimitsOrTooFastAreRefused) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  JointStates js;
  rig.hal_.ReadJointStates(&js);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = js.position[j];
  t.position[2] = 3.5;  // elbow limit is pi
  Status s = rig.hal_.SetJointTargets(t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.reason()).find("joint 3 target 3.5000 rad outside"), std::string::npos);
  t.position[2] = js.position[2] + 0.2;  // 0.2 rad in one 4 ms period is 50 rad/s
  s = rig.hal_.SetJointTargets(t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.reason()).find("exceeds"), std::string::npos) << s.reason();
  t.count = 5;
  EXPECT_FALSE(rig.hal_.SetJointTargets(t).ok());
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

TEST(HalCanopenTest, ProfilePositionMoveReachesGoal) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  ASSERT_TRUE(rig.hal_.SetJointMode(JointMode::kProfilePosition, rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return !rig.hal_.transition_pending(); }, 1'000'000));
  ASSERT_EQ(rig.hal_.joint_mode(), JointMode::kProfilePosition);
  EXPECT_EQ(rig.sim_.ReadObject(1, 0x6061, 0), 1u);
  JointStates js;
  rig.hal_.ReadJointStates(&js);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = js.position[j] + 0.3;
  ASSERT_TRUE(rig.hal_.SetJointTargets(t).ok());
  rig.RunUntil(
      [&] {
        rig.hal_.ReadJointStates(&js);
        for (int j = 0; j < 6; ++j) {
          if (std::abs(js.position[j] - t.position[j]) > 1e-5 || !js.target_reached[j])
            return false;
        }
        return true;
      },
      3'000'000);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(js.position[j], t.position[j], 1e-5);
  // Back to CSP holds the position.
  ASSERT_TRUE(rig.hal_.SetJointMode(JointMode::kCyclicPosition, rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return !rig.hal_.transition_pending(); }, 1'000'000));
  rig.RunUntil([] { return false; }, 100'000);
  rig.hal_.ReadJointStates(&js);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(js.position[j], t.position[j], 1e-5);
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

TEST(HalCanopenTest, GripperGripsWithTheForceLimit) {
  Rig rig(testing::DefaultTestConfig(), 0.050);  // a 50 mm object between the fingers
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  GripperCommand close{0.010, 47.0, true};
  ASSERT_TRUE(rig.hal_.CommandGripper(close).ok());
  GripperState g;
  rig.RunUntil(
      [&] {
        rig.hal_.ReadGripperState(&g);
        return g.contact;
      },
      2'000'000);
  ASSERT_TRUE(g.contact);
  EXPECT_NEAR(g.opening, 0.050, 1e-5);
  EXPECT_NEAR(g.force, 47.0, 0.5);  // 200 per mille of 235 N
  EXPECT_EQ(rig.sim_.ReadObject(7, 0x6072, 0), 200u);
  EXPECT_LE(rig.sim_.peak_torque(7), 200);  // never pushes harder than asked
  // A force above the configured maximum is refused.
  EXPECT_EQ(rig.hal_.CommandGripper({0.0, 300.0, true}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(rig.hal_.CommandGripper({0.09, 40.0, false}).code(), StatusCode::kInvalidArgument);
  // Open again.
  ASSERT_TRUE(rig.hal_.CommandGripper({0.080, 40.0, false}).ok());
  rig.RunUntil(
      [&] {
        rig.hal_.ReadGripperState(&g);
        return g.reached;
      },
      2'000'000);
  EXPECT_TRUE(g.reached);
  EXPECT_NEAR(g.opening, 0.080, 1e-5);
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

TEST(HalCanopenTest, GripperClosingOnNothingIsReported) {
  Rig rig(testing::DefaultTestConfig(), 0.050);
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  rig.sim_.SetGripperObject(7, 0.0);  // the object is gone
  ASSERT_TRUE(rig.hal_.CommandGripper({0.0, 60.0, true}).ok());
  Fault f[4];
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.ReadFaults(f, 4) > 0; }, 2'000'000));
  EXPECT_EQ(f[0].kind, FaultKind::kNoObject);
  EXPECT_EQ(f[0].node, 7);
  EXPECT_NE(std::string(f[0].text).find("without touching anything"), std::string::npos);
  GripperState g;
  rig.hal_.ReadGripperState(&g);
  EXPECT_TRUE(g.reached);
  EXPECT_FALSE(g.contact);
  // A missed grasp is not a hardware fault: the arm stays under control.
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

TEST(HalCanopenTest, OverCurrentWhileEnabledStopsEverythingAndResets) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  rig.sim_.InjectOverCurrent(4, State::kOperationEnabled);
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 500'000));
  EXPECT_NE(rig.FirstFault().find("node 4 (joint 4): EMCY 0x2310 over-current"), std::string::npos)
      << rig.FirstFault();
  // Safe: the faulted drive in fault, every other one quick-stopped to switch on disabled.
  rig.RunUntil([] { return false; }, 500'000);
  EXPECT_EQ(rig.sim_.drive_state(4), State::kFault);
  for (int id : {1, 2, 3, 5, 6, 7}) EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled);
  EXPECT_FALSE(rig.hal_.SetJointTargets(JointTargets{}).ok());
  // Reset and enable again.
  ASSERT_TRUE(rig.hal_.ResetFaults(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kInactive; }, 2'000'000))
      << ToString(rig.hal_.state()) << " " << rig.FirstFault();
  EXPECT_EQ(rig.sim_.drive_state(4), State::kSwitchOnDisabled);
  EXPECT_EQ(rig.sim_.ReadObject(4, 0x1001, 0), 0u);
  ASSERT_TRUE(rig.hal_.Activate(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kActive; }, 2'000'000));
}

TEST(HalCanopenTest, OverCurrentDuringSwitchOnFailsActivation) {
  Rig rig;
  ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kInactive; }, 5'000'000));
  rig.sim_.InjectOverCurrent(2, State::kSwitchedOn);
  ASSERT_TRUE(rig.hal_.Activate(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 2'000'000));
  EXPECT_NE(rig.FirstFault().find("node 2 (joint 2): EMCY 0x2310"), std::string::npos)
      << rig.FirstFault();
  rig.RunUntil([] { return false; }, 500'000);
  for (int id : {1, 3, 4, 5, 6, 7}) {
    EXPECT_NE(rig.sim_.drive_state(id), State::kOperationEnabled);
  }
}

TEST(HalCanopenTest, SilentNodeIsAHeartbeatFault) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  const std::int64_t t0 = rig.now_;
  rig.sim_.SetHeartbeatSilent(5, true);
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 1'000'000));
  EXPECT_LE(rig.now_ - t0, 400'000 + 100'000 + 2'000);  // consumer time + one heartbeat period
  Fault f[4];
  ASSERT_GE(rig.hal_.ReadFaults(f, 4), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kHeartbeatLost);
  EXPECT_EQ(f[0].node, 5);
  EXPECT_NE(std::string(f[0].text).find("heartbeat lost"), std::string::npos);
  rig.RunUntil([] { return false; }, 500'000);
  for (int id : {1, 2, 3, 4, 6, 7}) EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled);
  // A lost node needs a new configuration.
  ASSERT_TRUE(rig.hal_.ResetFaults(rig.now_).ok());
  EXPECT_EQ(rig.hal_.state(), HalState::kUnconfigured);
}

TEST(HalCanopenTest, NoSdoReplyFailsConfigurationInBoundedTime) {
  Rig rig;
  rig.sim_.SetSdoSilent(6, true);
  ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() != HalState::kConfiguring; }, 5'000'000));
  EXPECT_EQ(rig.hal_.state(), HalState::kFault);
  Fault f[4];
  ASSERT_GE(rig.hal_.ReadFaults(f, 4), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kSdo);
  EXPECT_EQ(f[0].node, 6);
  EXPECT_NE(std::string(f[0].text).find("SDO upload 0x1000:00 timed out"), std::string::npos)
      << f[0].text;
  EXPECT_LT(rig.now_, 1'000'000);
  // The client aborted the transfer it gave up on.
  bool abort_sent = false;
  for (const auto& tf : rig.frames_) {
    abort_sent |= tf.frame.id == 0x606 && tf.frame.data[0] == 0x80 &&
                  GetU32(tf.frame.data + 4) == canopen::kAbortTimeout;
  }
  EXPECT_TRUE(abort_sent);
  for (int id = 1; id <= 7; ++id) EXPECT_NE(rig.sim_.drive_state(id), State::kOperationEnabled);
}

TEST(HalCanopenTest, MissingNodeIsABootFault) {
  HalConfig c = testing::DefaultTestConfig();
  c.boot_timeout_ms = 1000;
  Rig rig(c);
  rig.bus_.DropFrames(0x703, 0x7FF, -1);  // node 3's boot-up never arrives
  ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() != HalState::kConfiguring; }, 3'000'000));
  EXPECT_EQ(rig.hal_.state(), HalState::kFault);
  EXPECT_NE(rig.FirstFault().find("node 3 (joint 3): no boot-up message within 1000 ms"),
            std::string::npos)
      << rig.FirstFault();
}

TEST(HalCanopenTest, LostFramesAreRetriedAtBoot) {
  Rig rig;
  rig.bus_.DropFrames(0x000, 0x7FF, 3);  // the first NMT resets are lost
  ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() != HalState::kConfiguring; }, 5'000'000));
  EXPECT_EQ(rig.hal_.state(), HalState::kInactive) << rig.FirstFault();
}

TEST(HalCanopenTest, DrivesStopWhenTheMasterDies) {
  // The master stops (no Update): no heartbeat, no SYNC. Each drive's heartbeat consumer
  // (400 ms) finds it gone and reacts as 0x6007 says, which the master set to quick stop.
  {
    Rig rig;
    ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
    for (int i = 0; i < 600; ++i) rig.Step(1000, false);
    for (int id = 1; id <= 7; ++id) {
      EXPECT_EQ(rig.sim_.ReadObject(id, 0x6007, 0), 3u) << id;
      EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled) << id;
    }
  }
  // A drive fixed to react with a fault (as 0x6007 = 1) raises EMCY 0x8130.
  Rig rig;
  rig.sim_.SetAbortReaction(0, cia402::kAbortFault);
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  for (int i = 0; i < 600; ++i) rig.Step(1000, false);
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(rig.sim_.drive_state(id), State::kFault) << id;
  int heartbeat_emcy = 0;
  for (const auto& tf : rig.frames_) {
    heartbeat_emcy +=
        (tf.frame.id & 0x780) == 0x080 && tf.frame.id != 0x080 && GetU16(tf.frame.data) == 0x8130;
  }
  EXPECT_EQ(heartbeat_emcy, 7);
}

TEST(HalCanopenTest, ConfigurationSetsAbortConnectionAndTpdosWithoutRtr) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  for (int id = 1; id <= 7; ++id) {
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x6007, 0), 3u) << id;  // quick stop
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1800, 1), 0x40000180u + id) << id;
    EXPECT_EQ(rig.sim_.ReadObject(id, 0x1801, 1), 0x40000280u + id) << id;
  }
}

// The first frame index at or after `from` that is node `id`'s RPDO1 with controlword `cw`.
std::size_t FindControlword(const Rig& rig, std::size_t from, int id, std::uint16_t cw) {
  for (std::size_t k = from; k < rig.frames_.size(); ++k) {
    const CanFrame& f = rig.frames_[k].frame;
    if (f.id == 0x200u + static_cast<std::uint32_t>(id) && GetU16(f.data) == cw) return k;
  }
  return rig.frames_.size();
}

// Drives that do nothing on losing the master (0x6007 = 0, or no 0x6007 at all): the fault
// reaction itself must stop them, by controlword, and count them stopped only from
// feedback sampled after that controlword.
TEST(HalCanopenTest, FaultQuickStopsEveryDriveByControlwordEvenWithoutAbortReaction) {
  Rig rig;
  rig.sim_.SetAbortReaction(0, cia402::kAbortNone);
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  rig.sim_.InjectOverCurrent(2, State::kOperationEnabled);
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 1'000'000));
  const std::size_t fault_frame = rig.frames_.size();
  const std::int64_t fault_us = rig.now_;
  EXPECT_TRUE(rig.hal_.transition_pending());  // the stop is not confirmed yet
  ASSERT_TRUE(rig.RunUntil([&] { return !rig.hal_.transition_pending(); }, 2'000'000));
  const std::int64_t confirmed_us = rig.now_;
  for (int id : {1, 3, 4, 5, 6, 7}) {
    const std::size_t k = FindControlword(rig, fault_frame, id, 0x02);
    ASSERT_LT(k, rig.frames_.size()) << "no quick stop to node " << id;
    // Confirmed no earlier than two SYNC periods after the quick stop went out.
    EXPECT_GE(confirmed_us, rig.frames_[k].time_us + 2 * rig.config_.sync_period_us) << id;
    EXPECT_NE(rig.sim_.drive_state(id), State::kOperationEnabled) << id;
    EXPECT_NE(rig.sim_.drive_state(id), State::kQuickStopActive) << id;
  }
  EXPECT_LT(confirmed_us - fault_us, rig.config_.state_timeout_ms * 1000LL);
  // The safe end the selftest and the pick take: shutdown after the confirmed stop. With
  // no abort reaction the drives must be in Switch on disabled before NMT stop.
  ASSERT_TRUE(rig.hal_.Shutdown(rig.now_).ok());
  rig.RunUntil([&] { return rig.hal_.state() == HalState::kUnconfigured; }, 2'000'000);
  for (int id : {1, 3, 4, 5, 6, 7}) {
    EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled) << id;
  }
}

TEST(HalCanopenTest, LostHeartbeatNodeStillGetsAQuickStop) {
  Rig rig;
  rig.sim_.SetAbortReaction(0, cia402::kAbortNone);
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  rig.sim_.SetHeartbeatSilent(5, true);  // silent, but still listening
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 1'000'000));
  const std::size_t fault_frame = rig.frames_.size();
  rig.RunUntil([] { return false; }, 500'000);
  EXPECT_LT(FindControlword(rig, fault_frame, 5, 0x02), rig.frames_.size());
  EXPECT_EQ(rig.sim_.drive_state(5), State::kSwitchOnDisabled);
}

TEST(HalCanopenTest, NormalStopEndsInSwitchOnDisabledConfirmedBeforeNmtStop) {
  Rig rig;
  rig.sim_.SetAbortReaction(0, cia402::kAbortNone);  // NMT stop alone would change nothing
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  ASSERT_TRUE(rig.hal_.Deactivate(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kInactive; }, 2'000'000));
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(rig.sim_.drive_state(id), State::kReadyToSwitchOn);
  const std::size_t from = rig.frames_.size();
  ASSERT_TRUE(rig.hal_.Shutdown(rig.now_).ok());
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kUnconfigured; }, 2'000'000));
  std::size_t nmt_stop = rig.frames_.size();
  for (std::size_t k = from; k < rig.frames_.size(); ++k) {
    const CanFrame& f = rig.frames_[k].frame;
    if (f.id == 0 && f.data[0] == canopen::kNmtStop) {
      nmt_stop = k;
      break;
    }
  }
  ASSERT_LT(nmt_stop, rig.frames_.size());
  for (int id = 1; id <= 7; ++id) {
    const std::size_t k = FindControlword(rig, from, id, 0x00);
    ASSERT_LT(k, nmt_stop) << "no disable voltage to node " << id << " before NMT stop";
    EXPECT_GE(rig.frames_[nmt_stop].time_us,
              rig.frames_[k].time_us + 2 * rig.config_.sync_period_us);
    EXPECT_EQ(rig.sim_.drive_state(id), State::kSwitchOnDisabled) << id;
  }
}

TEST(HalCanopenTest, SendFailureIsABusFault) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  InprocBus::FailSends(rig.master_ep_, 1);
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 100'000));
  EXPECT_NE(rig.FirstFault().find("CAN send on inproc failed"), std::string::npos);
}

TEST(HalCanopenTest, BusOffErrorFrameIsAFault) {
  Rig rig;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  CanFrame err;
  err.flags = CanFrame::kError;
  err.id = kCanErrorBusOff;
  err.dlc = 8;
  ASSERT_EQ(rig.sim_ep_->Send(err), CanResult::kOk);  // as SocketCAN reports it
  ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 10'000));
  Fault f[2];
  ASSERT_GE(rig.hal_.ReadFaults(f, 2), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kBus);
  EXPECT_STREQ(f[0].text, "inproc: CAN controller is bus-off");
}

TEST(HalCanopenTest, CyclicStepAllocatesNothing) {
  Rig rig;
  rig.record_ = false;
  ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
  JointStates js;
  rig.hal_.ReadJointStates(&js);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = js.position[j];
  GripperState g;
  Fault faults[4];
  sqgrasp::testing::AllocationScope scope;
  for (int i = 0; i < 200; ++i) {
    t.position[0] += 1e-4;
    (void)rig.hal_.SetJointTargets(t);
    rig.now_ += 1000;
    rig.sim_.Update(rig.now_);
    (void)rig.hal_.Update(rig.now_);
    rig.hal_.ReadJointStates(&js);
    rig.hal_.ReadGripperState(&g);
    (void)rig.hal_.ReadFaults(faults, 4);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(rig.hal_.state(), HalState::kActive);
}

// Every way into kFault ends in the same safe state: the fault recorded with its kind,
// Update reporting it, every command refused, nothing pending, from then on only quick
// stop or disable voltage sent to the drives and nothing at all to a node marked lost or
// failed, and (where the drives still hear the master) no drive it still commands left in
// operation enabled.
struct FaultPath {
  const char* name;
  FaultKind kind;
  void (*tweak)(HalConfig*);
  void (*inject)(Rig&);
  bool drives_reachable;   // the simulator still hears the master after the fault
  bool while_configuring;  // injected before Configure, else once the drives are enabled
};

void NoTweak(HalConfig*) {}

const FaultPath kFaultPaths[] = {
    {"over-current EMCY", FaultKind::kEmergency, NoTweak,
     [](Rig& r) { r.sim_.InjectOverCurrent(4, State::kOperationEnabled); }, true, false},
    {"silent node", FaultKind::kHeartbeatLost, NoTweak,
     [](Rig& r) { r.sim_.SetHeartbeatSilent(5, true); }, true, false},
    {"node leaves operational", FaultKind::kBoot, NoTweak,
     [](Rig& r) { (void)r.sniffer_->Send(canopen::MakeNmt(canopen::kNmtPreOperational, 3)); }, true,
     false},
    {"node reboots", FaultKind::kBoot, NoTweak, [](Rig& r) { r.sim_.PowerCycle(2); }, true, false},
    {"send failure", FaultKind::kBus, NoTweak,
     [](Rig& r) { InprocBus::FailSends(r.master_ep_, 1); }, true, false},
    {"bus-off", FaultKind::kBus, NoTweak,
     [](Rig& r) {
       CanFrame err;
       err.flags = CanFrame::kError;
       err.id = kCanErrorBusOff;
       (void)r.sim_ep_->Send(err);
     },
     true, false},
    {"error passive", FaultKind::kBus, NoTweak,
     [](Rig& r) {
       CanFrame err;
       err.flags = CanFrame::kError;
       err.id = kCanErrorPassive;
       (void)r.sim_ep_->Send(err);
     },
     true, false},
    {"transition timeout", FaultKind::kStateTimeout,
     [](HalConfig* c) {
       c->state_timeout_ms = 200;
       c->heartbeat_consumer_ms = 5000;  // the silent drives must not be a heartbeat fault first
     },
     [](Rig& r) {
       InprocBus::Detach(r.sim_ep_, true);
       (void)r.hal_.Deactivate(r.now_);
     },
     false, false},
    {"SDO timeout", FaultKind::kSdo, NoTweak, [](Rig& r) { r.sim_.SetSdoSilent(6, true); }, true,
     true},
    {"no boot-up", FaultKind::kBoot, [](HalConfig* c) { c->boot_timeout_ms = 500; },
     [](Rig& r) { r.bus_.DropFrames(0x703, 0x7FF, -1); }, true, true},
};

TEST(HalCanopenTest, EveryFaultPathEndsInTheSameSafeState) {
  for (const FaultPath& path : kFaultPaths) {
    SCOPED_TRACE(path.name);
    HalConfig config = testing::DefaultTestConfig();
    path.tweak(&config);
    Rig rig(config);
    if (path.while_configuring) {
      path.inject(rig);
      ASSERT_TRUE(rig.hal_.Configure(rig.now_).ok());
    } else {
      ASSERT_TRUE(rig.ConfigureAndActivate()) << rig.FirstFault();
      path.inject(rig);
    }
    ASSERT_TRUE(rig.RunUntil([&] { return rig.hal_.state() == HalState::kFault; }, 1'000'000));
    const std::size_t fault_frame = rig.frames_.size();
    // The stop is confirmed by fresh feedback, or given up at the state timeout.
    EXPECT_TRUE(rig.RunUntil([&] { return !rig.hal_.transition_pending(); },
                             config.state_timeout_ms * 1000LL + 10'000));
    rig.RunUntil([] { return false; }, 500'000);

    Fault f[ArmGripperHal::kMaxFaults];
    ASSERT_GE(rig.hal_.ReadFaults(f, ArmGripperHal::kMaxFaults), 1);
    EXPECT_EQ(f[0].kind, path.kind) << f[0].text;
    const Status update = rig.hal_.Update(rig.now_);
    EXPECT_EQ(update.code(), StatusCode::kFault);
    EXPECT_STREQ(update.reason(), f[0].text);
    EXPECT_EQ(rig.hal_.state(), HalState::kFault);
    EXPECT_FALSE(rig.hal_.transition_pending());

    JointTargets hold{};
    hold.count = rig.hal_.joint_count();
    EXPECT_EQ(rig.hal_.SetJointTargets(hold).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(rig.hal_.CommandGripper({0.05, 40.0, false}).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(rig.hal_.Activate(rig.now_).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(rig.hal_.Deactivate(rig.now_).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(rig.hal_.SetJointMode(JointMode::kProfilePosition, rig.now_).code(),
              StatusCode::kInvalidArgument);

    bool off_bus[128] = {};
    for (int i = 0; i < rig.hal_.node_count(); ++i) {
      const CanopenHal::NodeView v = rig.hal_.node(i);
      off_bus[v.node_id] =
          v.phase == CanopenHal::NodePhase::kLost || v.phase == CanopenHal::NodePhase::kFailed;
    }
    int commands = 0;
    for (std::size_t k = fault_frame; k < rig.frames_.size(); ++k) {
      const CanFrame& c = rig.frames_[k].frame;
      if (c.id < 0x201 || c.id > 0x27F) continue;  // RPDO1: controlword + target
      ++commands;
      // A node that failed its configuration is sent nothing; a lost one only the stop.
      bool failed = false;
      for (int i = 0; i < rig.hal_.node_count(); ++i) {
        const CanopenHal::NodeView v = rig.hal_.node(i);
        failed |= v.node_id == static_cast<int>(c.id - 0x200) &&
                  v.phase == CanopenHal::NodePhase::kFailed;
      }
      EXPECT_FALSE(failed) << "command to failed node " << c.id - 0x200;
      const std::uint16_t cw = GetU16(c.data);
      EXPECT_TRUE(cw == 0x02 || cw == 0x00) << std::hex << "node " << c.id - 0x200 << " cw " << cw;
    }
    if (!path.while_configuring) {
      EXPECT_GT(commands, 0);
    }
    if (path.drives_reachable) {
      for (int id = 1; id <= 7; ++id) {
        if (off_bus[id]) continue;  // the master sends a lost node nothing more
        EXPECT_NE(rig.sim_.drive_state(id), State::kOperationEnabled) << "node " << id;
      }
    }
  }
}

}  // namespace
}  // namespace sqgrasp::hal
