// The fault matrix of issue 18 (tools/bench/fault_matrix.hpp), one test per row: each
// fault ends in its expected safe outcome, within its bound of simulated (or, for the
// simulator process, bus) time, with no hang, and nothing commanded outside the limits.
#include "fault_matrix.hpp"

#include <gtest/gtest.h>

#include <string>

namespace sqgrasp::faults {
namespace {

void ExpectRow(const char* name) {
  const Row* row = FindRow(name);
  ASSERT_NE(row, nullptr) << name;
  RunContext context;
  context.drive_sim_path = SQGRASP_DRIVE_SIM;
  const RowResult r = row->run(context);
  SCOPED_TRACE(std::string(row->fault) + ": " + r.note);
  EXPECT_TRUE(r.failed.empty()) << r.failed;
  EXPECT_EQ(r.outcome, row->expected);
  EXPECT_TRUE(r.reached_safe) << "no safe state within the row's limit";
  if (r.bound_ms > 0) {
    EXPECT_GE(r.safe_ms, 0.0);
    EXPECT_LE(r.safe_ms, r.bound_ms);
  }
  EXPECT_EQ(r.outside_limits, 0);
  if (row->commands) {
    EXPECT_GT(r.targets_checked, 0);
  }
}

TEST(FaultMatrix, BusWriteFails) { ExpectRow("bus-write-fails"); }
TEST(FaultMatrix, DriveFaultInSwitchOnDisabled) { ExpectRow("drive-fault-switch-on-disabled"); }
TEST(FaultMatrix, DriveFaultInReadyToSwitchOn) { ExpectRow("drive-fault-ready-to-switch-on"); }
TEST(FaultMatrix, DriveFaultInSwitchedOn) { ExpectRow("drive-fault-switched-on"); }
TEST(FaultMatrix, DriveFaultInOperationEnabled) { ExpectRow("drive-fault-operation-enabled"); }
TEST(FaultMatrix, DriveFaultInQuickStopActive) { ExpectRow("drive-fault-quick-stop-active"); }
TEST(FaultMatrix, HeartbeatStops) { ExpectRow("heartbeat-stops"); }
TEST(FaultMatrix, SdoNeverAnsweredWhileConfiguring) { ExpectRow("sdo-never-answered-configuring"); }
TEST(FaultMatrix, SdoNeverAnsweredWhileEnabled) { ExpectRow("sdo-never-answered-enabled"); }
TEST(FaultMatrix, BusOff) { ExpectRow("bus-off"); }
TEST(FaultMatrix, ErrorPassive) { ExpectRow("error-passive"); }
TEST(FaultMatrix, FollowingError) { ExpectRow("following-error"); }
TEST(FaultMatrix, GripperReportsNoObject) { ExpectRow("gripper-no-object"); }
TEST(FaultMatrix, CameraStallsAndComesBack) { ExpectRow("camera-stalls"); }
TEST(FaultMatrix, SimulatorKilledMidMove) { ExpectRow("simulator-killed"); }
TEST(FaultMatrix, FixQuickStopByControlword) { ExpectRow("fix-quick-stop-by-controlword"); }
TEST(FaultMatrix, FixStopFromFreshFeedback) { ExpectRow("fix-stop-from-fresh-feedback"); }
TEST(FaultMatrix, FixAbortConnectionWritten) { ExpectRow("fix-0x6007-written"); }
TEST(FaultMatrix, FixSimulatorAbortReaction) { ExpectRow("fix-sim-abort-reaction"); }
TEST(FaultMatrix, FixNormalStopEndsSwitchOnDisabled) { ExpectRow("fix-normal-stop"); }
TEST(FaultMatrix, FixSimulatorEnablesFromReady) { ExpectRow("fix-sim-enable-from-ready"); }
TEST(FaultMatrix, FixTpdosWithoutRtr) { ExpectRow("fix-tpdo-no-rtr"); }

// Every row of the table has its test above.
TEST(FaultMatrix, EveryRowIsTested) { EXPECT_EQ(Rows().size(), 22u); }

}  // namespace
}  // namespace sqgrasp::faults
