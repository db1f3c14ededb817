// The mock HAL: the lifecycle and limits of the real one, a record of every command,
// instant or rate-limited motion, and faults on demand.
#include <gtest/gtest.h>

#include <string>

#include "alloc_counter.hpp"
#include "mock/mock_hal.hpp"

namespace sqgrasp::hal {
namespace {

using Kind = MockHal::CommandKind;

void BringUp(MockHal& hal, std::int64_t& now) {
  ASSERT_TRUE(hal.Configure(now).ok());
  ASSERT_TRUE(hal.Update(now += 1000).ok());
  ASSERT_EQ(hal.state(), HalState::kInactive);
  ASSERT_TRUE(hal.Activate(now).ok());
  ASSERT_TRUE(hal.Update(now += 1000).ok());
  ASSERT_EQ(hal.state(), HalState::kActive);
}

TEST(HalMockTest, RecordsEveryCommandAndMovesInstantly) {
  HalConfig c;
  MockHal hal(c, true);
  std::int64_t now = 0;
  BringUp(hal, now);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = 0.1 * j;
  ASSERT_TRUE(hal.SetJointTargets(t).ok());
  (void)hal.Update(now += 1000);
  JointStates js;
  hal.ReadJointStates(&js);
  for (int j = 0; j < 6; ++j) {
    EXPECT_DOUBLE_EQ(js.position[j], 0.1 * j);
    EXPECT_TRUE(js.enabled[j]);
  }
  t.position[2] = 4.0;  // beyond the elbow's pi
  const Status s = hal.SetJointTargets(t);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.reason()).find("joint 3 target 4.0000 rad outside"), std::string::npos);
  EXPECT_EQ(hal.CountOf(Kind::kJointTargets), 2);
  const auto& r = hal.records();
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].kind, Kind::kConfigure);
  EXPECT_EQ(r[1].kind, Kind::kActivate);
  EXPECT_TRUE(r[2].accepted);
  EXPECT_FALSE(r[3].accepted);
  EXPECT_EQ(r[3].joints.position[2], 4.0);
  EXPECT_DOUBLE_EQ(hal.last_targets().position[2], 0.2);
}

TEST(HalMockTest, RateLimitedMotion) {
  HalConfig c;
  MockHal hal(c, false);
  std::int64_t now = 0;
  BringUp(hal, now);
  JointStates js;
  hal.ReadJointStates(&js);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = js.position[j];
  t.position[0] += 1.0;
  ASSERT_TRUE(hal.SetJointTargets(t).ok());
  (void)hal.Update(now += 100000);  // 0.1 s at 3.14 rad/s
  JointStates after;
  hal.ReadJointStates(&after);
  EXPECT_NEAR(after.position[0] - js.position[0], 0.314, 1e-9);
  EXPECT_FALSE(after.target_reached[0]);
  for (int i = 0; i < 10; ++i) (void)hal.Update(now += 100000);
  hal.ReadJointStates(&after);
  EXPECT_NEAR(after.position[0], t.position[0], 1e-12);
}

TEST(HalMockTest, GripperContactAndClosingOnNothing) {
  HalConfig c;
  MockHal hal(c, false);
  std::int64_t now = 0;
  BringUp(hal, now);
  hal.SetGripperObject(0.04);
  ASSERT_TRUE(hal.CommandGripper({0.0, 80.0, true}).ok());
  for (int i = 0; i < 100; ++i) (void)hal.Update(now += 10000);
  GripperState g;
  hal.ReadGripperState(&g);
  EXPECT_TRUE(g.contact);
  EXPECT_NEAR(g.opening, 0.04, 1e-12);
  EXPECT_DOUBLE_EQ(g.force, 80.0);
  EXPECT_EQ(hal.CommandGripper({0.0, 500.0, true}).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(hal.CommandGripper({0.085, 80.0, false}).ok());
  for (int i = 0; i < 100; ++i) (void)hal.Update(now += 10000);
  hal.SetGripperObject(0.0);
  ASSERT_TRUE(hal.CommandGripper({0.0, 80.0, true}).ok());
  for (int i = 0; i < 100; ++i) (void)hal.Update(now += 10000);
  Fault f[2];
  ASSERT_EQ(hal.ReadFaults(f, 2), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kNoObject);
  EXPECT_EQ(hal.state(), HalState::kActive);
}

TEST(HalMockTest, InjectedFaultStopsAndResets) {
  HalConfig c;
  MockHal hal(c, false, 64, 5000);
  std::int64_t now = 0;
  ASSERT_TRUE(hal.Configure(now).ok());
  (void)hal.Update(now += 1000);
  EXPECT_EQ(hal.state(), HalState::kConfiguring);  // transitions take 5 ms here
  (void)hal.Update(now += 5000);
  ASSERT_EQ(hal.state(), HalState::kInactive);
  ASSERT_TRUE(hal.Activate(now).ok());
  (void)hal.Update(now += 6000);
  ASSERT_EQ(hal.state(), HalState::kActive);
  JointStates js;
  hal.ReadJointStates(&js);
  JointTargets t{};
  t.count = 6;
  for (int j = 0; j < 6; ++j) t.position[j] = js.position[j] + 0.5;
  ASSERT_TRUE(hal.SetJointTargets(t).ok());
  (void)hal.Update(now += 10000);
  hal.InjectFault(3, FaultKind::kEmergency, "node 3: EMCY 0x2310 over-current");
  const Status s = hal.Update(now += 10000);
  EXPECT_EQ(s.code(), StatusCode::kFault);
  EXPECT_STREQ(s.reason(), "node 3: EMCY 0x2310 over-current");
  JointStates stopped;
  hal.ReadJointStates(&stopped);
  (void)hal.Update(now += 100000);
  JointStates later;
  hal.ReadJointStates(&later);
  for (int j = 0; j < 6; ++j) {
    EXPECT_FALSE(later.enabled[j]);
    EXPECT_DOUBLE_EQ(later.position[j], stopped.position[j]);  // it does not move on
  }
  EXPECT_FALSE(hal.SetJointTargets(t).ok());
  ASSERT_TRUE(hal.ResetFaults(now).ok());
  (void)hal.Update(now += 6000);
  EXPECT_EQ(hal.state(), HalState::kInactive);
  hal.FailNextJointTargets(1);
  ASSERT_TRUE(hal.Activate(now).ok());
  (void)hal.Update(now += 6000);
  EXPECT_EQ(hal.SetJointTargets(t).code(), StatusCode::kFault);
  EXPECT_TRUE(hal.SetJointTargets(t).ok());
}

TEST(HalMockTest, RecordRingKeepsTheNewestAndAllocatesNothing) {
  HalConfig c;
  MockHal hal(c, true, 8);
  std::int64_t now = 0;
  BringUp(hal, now);
  JointTargets t{};
  t.count = 6;
  sqgrasp::testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    t.position[0] = 1e-3 * i;
    (void)hal.SetJointTargets(t);
    (void)hal.Update(now += 1000);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(hal.records().size(), 8u);
  EXPECT_DOUBLE_EQ(hal.records()[7].joints.position[0], 0.099);
}

}  // namespace
}  // namespace sqgrasp::hal
