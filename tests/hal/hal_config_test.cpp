// The `hal` configuration section: the shipped files load with the documented defaults,
// config/sim.yaml asks for the simulator, and bad values are refused with one line.
#include <gtest/gtest.h>

#include <string>

#include "sqgrasp/io/config_file.hpp"

namespace sqgrasp {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    io::LoadConfigText(yaml, "t.yaml");
  } catch (const io::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(HalConfigTest, ShippedFileEqualsDefaults) {
  const Config file = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  const hal::HalConfig d;
  const hal::HalConfig& c = file.hal;
  EXPECT_EQ(c.transport, d.transport);
  EXPECT_EQ(c.interface, d.interface);
  EXPECT_EQ(c.sync_period_us, d.sync_period_us);
  EXPECT_EQ(c.heartbeat_producer_ms, d.heartbeat_producer_ms);
  EXPECT_EQ(c.heartbeat_consumer_ms, d.heartbeat_consumer_ms);
  EXPECT_EQ(c.pdo.velocity_torque_tpdo, d.pdo.velocity_torque_tpdo);
  EXPECT_EQ(c.joints.count, 6);
  for (int j = 0; j < 6; ++j) {
    EXPECT_EQ(c.joints.node_ids[j], d.joints.node_ids[j]);
    EXPECT_EQ(c.joints.counts_per_rad[j], d.joints.counts_per_rad[j]);
    EXPECT_EQ(c.joints.position_min[j], d.joints.position_min[j]);
    EXPECT_EQ(c.joints.position_max[j], d.joints.position_max[j]);
    EXPECT_EQ(c.joints.max_velocity[j], d.joints.max_velocity[j]);
    EXPECT_EQ(c.joints.max_acceleration[j], d.joints.max_acceleration[j]);
  }
  EXPECT_EQ(c.gripper.node_id, d.gripper.node_id);
  EXPECT_EQ(c.gripper.max_opening, d.gripper.max_opening);
  EXPECT_EQ(c.gripper.rated_force, d.gripper.rated_force);
  EXPECT_EQ(c.selftest.joint_step, d.selftest.joint_step);
  EXPECT_EQ(c.selftest.gripper_force, d.selftest.gripper_force);
  EXPECT_FALSE(c.start_simulator);
}

TEST(HalConfigTest, SimFileStartsTheSimulatorOverUdp) {
  const Config c = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sim.yaml");
  EXPECT_EQ(c.hal.transport, "udp");
  EXPECT_TRUE(c.hal.start_simulator);
  EXPECT_EQ(c.hal.udp_port, 0);
}

TEST(HalConfigTest, ReadsNestedValues) {
  const Config c = io::LoadConfigText(R"(hal:
  transport: socketcan
  interface: can1
  joints:
    count: 2
    node_ids: [10, 11]
    position_min: [-1, -2]
    position_max: [1, 2]
  gripper:
    node_id: 0
)",
                                      "t.yaml");
  EXPECT_EQ(c.hal.transport, "socketcan");
  EXPECT_EQ(c.hal.interface, "can1");
  EXPECT_EQ(c.hal.joints.count, 2);
  EXPECT_EQ(c.hal.joints.node_ids[1], 11);
  EXPECT_EQ(c.hal.joints.position_min[1], -2.0);
  EXPECT_EQ(c.hal.gripper.node_id, 0);
}

TEST(HalConfigTest, RefusesBadValues) {
  EXPECT_EQ(ErrorOf("hal:\n  transport: can\n").find("t.yaml:2: hal.transport:"), 0u);
  EXPECT_EQ(ErrorOf("hal:\n  sync_period_us: 10\n"),
            "t.yaml:2: hal.sync_period_us: must be in [500, 100000], got 10");
  EXPECT_NE(ErrorOf("hal:\n  joints:\n    node_ids: [1, 2, 3, 4, 5, 5]\n").find("used twice"),
            std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  joints:\n    node_ids: [1, 2, 3]\n").find("hal.joints.node_ids"),
            std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  master_node_id: 7\n").find("equals the node id"), std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  heartbeat_producer_ms: 500\n").find("longer than"), std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  pdo:\n    velocity_torque_tpdo: 1\n").find("must differ"),
            std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  gripper:\n    max_force: 300\n").find("rated_force"),
            std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  joints:\n    position_min: [0, 0, 0, 0, 0, 9]\n").find("exceed"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("hal:\n  bogus: 1\n"), "t.yaml:2: hal.bogus: unknown key");
}

}  // namespace
}  // namespace sqgrasp
