// `sqgrasp hal selftest` as a user runs it: against the simulator process (exit 0, one
// JSON line per step), with an injected fault (exit 4, the line names the node and why),
// with a SocketCAN configuration on a kernel without CAN (exit 4, the clear message), the
// in-process simulator with a candump frame log, and usage/configuration errors (exit 2).
//
// sqgrasp and its simulator run on the wall clock in two processes, so no simulated
// clock can serve; the configurations below make them immune to a loaded machine
// instead. The selftest waits for events, each with a deadline of its own (from the
// timeouts configured here, or a second or two beyond the motion), and each timeout
// here is far above the time a descheduled process may lose.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sqgrasp/hal/frame_log.hpp"

namespace {

struct RunResult {
  int exit_code{-1};
  std::vector<std::string> lines;  // stdout
  std::string err;
};

RunResult RunSqgrasp(const std::string& args) {
  const std::string err_path =
      ::testing::TempDir() + "/hal_selftest_err_" + std::to_string(getpid());
  const std::string cmd = std::string(SQGRASP_BINARY) + " " + args + " 2>" + err_path;
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), p) != nullptr) {
    std::string line(buf);
    if (!line.empty() && line.back() == '\n') line.pop_back();
    r.lines.push_back(line);
  }
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_path);
  std::stringstream s;
  s << e.rdbuf();
  r.err = s.str();
  std::remove(err_path.c_str());
  return r;
}

std::string WriteConfig(const std::string& name, const std::string& text) {
  const std::string path =
      ::testing::TempDir() + "/" + name + "_" + std::to_string(getpid()) + ".yaml";
  std::ofstream(path) << text;
  return path;
}

// A quick selftest: small moves. The margins against a loaded machine, where either
// process may go unscheduled for tens, at times hundreds, of milliseconds:
// - boot 10 s (the simulator process starts first), SDO replies 2 s (normally < 2 ms),
//   heartbeats 3 s (sent every 100 ms), CiA 402 transitions 5 s (normally ~3 SYNCs):
//   each ten times a 200 ms stall or more.
// - move_time 0.5 s: the selftest wants to see each joint within 2 mrad of its 20 mrad
//   step, where a minimum-jerk move out and back stays for about half of move_time
//   around the turn (0.25 s); the simulator must get to run once in that time, or the
//   peak goes unseen.
constexpr const char* kQuick = R"(hal:
  transport: udp
  start_simulator: true
  simulator_path: ")" SQGRASP_DRIVE_SIM R"("
  boot_timeout_ms: 10000
  sdo_timeout_ms: 2000
  heartbeat_consumer_ms: 3000
  state_timeout_ms: 5000
  selftest:
    joint_step: 0.02
    move_time: 0.5
    gripper_open: 0.06
    gripper_close: 0.04
    max_missed_sync_share: 0.9  # two processes on a loaded machine miss many periods
)";

int Count(const RunResult& r, const std::string& needle) {
  int n = 0;
  for (const std::string& l : r.lines) n += l.find(needle) != std::string::npos;
  return n;
}

TEST(HalSelftestTest, PassesAgainstTheSimulatorProcess) {
  const std::string cfg = WriteConfig("hal_quick", kQuick);
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const std::string& l : r.lines) {
    EXPECT_EQ(l.rfind("{\"schema\": \"sqgrasp/1\", \"step\": ", 0), 0u) << l;
    EXPECT_NE(l.find("\"ok\": true"), std::string::npos) << l;
  }
  EXPECT_EQ(Count(r, "\"step\": \"configure\""), 7);
  EXPECT_EQ(Count(r, "\"step\": \"enable\""), 7);
  EXPECT_EQ(Count(r, "\"step\": \"move\""), 6);
  EXPECT_EQ(Count(r, "\"step\": \"gripper_open\""), 1);
  EXPECT_EQ(Count(r, "\"step\": \"gripper_close\""), 1);
  EXPECT_EQ(Count(r, "\"step\": \"disable\""), 7);
  EXPECT_EQ(Count(r, "\"step\": \"stop\""), 1);
  std::remove(cfg.c_str());
}

TEST(HalSelftestTest, InjectedFaultExitsFourNamingTheNode) {
  const std::string cfg = WriteConfig("hal_fault", kQuick);
  const RunResult r = RunSqgrasp("hal --config " + cfg + " --sim-fault overcurrent:3 selftest");
  EXPECT_EQ(r.exit_code, 4) << r.err;
  bool named = false;
  for (const std::string& l : r.lines) {
    named |= l.find("\"node\": 3") != std::string::npos &&
             l.find("\"ok\": false") != std::string::npos &&
             l.find("EMCY 0x2310 over-current") != std::string::npos;
  }
  EXPECT_TRUE(named);
  std::remove(cfg.c_str());
}

TEST(HalSelftestTest, SocketCanWithoutKernelSupportSaysSo) {
  const std::string cfg =
      WriteConfig("hal_socketcan", "hal:\n  transport: socketcan\n  interface: can0\n");
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  std::remove(cfg.c_str());
  if (r.err.find("no such CAN interface") != std::string::npos) {
    GTEST_SKIP() << "this kernel has CAN support: " << r.err;
  }
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_EQ(r.err,
            "sqgrasp hal: socketcan can0: the kernel has no CAN support (socket(PF_CAN) failed: "
            "EAFNOSUPPORT); load the can and can_raw modules or use transport: udp\n");
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_NE(r.lines[0].find("\"step\": \"bus\""), std::string::npos);
  EXPECT_NE(r.lines[0].find("\"ok\": false"), std::string::npos);
}

TEST(HalSelftestTest, InprocSimulatorWithFrameLog) {
  const std::string log =
      ::testing::TempDir() + "/hal_selftest_" + std::to_string(getpid()) + ".log";
  // One process steps both ends on one clock, so a stall delays both alike; but the
  // simulator checks the master's heartbeat before the master gets to send the next one,
  // so that timeout (and the SDO one) carries the same margin as above.
  const std::string cfg = WriteConfig("hal_inproc", std::string(R"(hal:
  transport: inproc
  start_simulator: true
  sdo_timeout_ms: 2000
  heartbeat_consumer_ms: 3000
  frame_log: ")") + log + R"("
  selftest:
    joint_step: 0.02
    move_time: 0.1
    max_missed_sync_share: 0.9
)");
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(log);
  std::string line;
  int lines = 0;
  int syncs = 0;
  while (std::getline(in, line)) {
    sqgrasp::hal::CanFrame f;
    std::int64_t t = 0;
    ASSERT_TRUE(sqgrasp::hal::ParseCandumpLine(line.c_str(), &f, &t)) << line;
    EXPECT_NE(line.find(") inproc "), std::string::npos);
    ++lines;
    syncs += f.id == 0x080;
  }
  EXPECT_GT(lines, 1000);
  EXPECT_GT(syncs, 200);
  std::remove(cfg.c_str());
  std::remove(log.c_str());
}

// A frame log that cannot be written (/dev/full) is not lost silently: the master sees
// its transport fail, stops the arm and the selftest fails naming the log.
TEST(HalSelftestTest, FrameLogThatCannotBeWrittenStopsAndSaysSo) {
  const std::string cfg = WriteConfig("hal_full_log", R"(hal:
  transport: inproc
  start_simulator: true
  frame_log: /dev/full
)");
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  std::remove(cfg.c_str());
  EXPECT_EQ(r.exit_code, 4) << r.err;
  std::string all = r.err;
  for (const std::string& line : r.lines) all += line + "\n";
  EXPECT_NE(all.find("frame log /dev/full: write failed (No space left on device)"),
            std::string::npos)
      << all;
}

// A SYNC period this machine cannot keep is reported as a failure, not passed: 500 us
// with a selftest loop that sleeps 500 us a cycle misses periods on any machine.
TEST(HalSelftestTest, SyncPeriodTheMachineCannotKeepIsReported) {
  const std::string cfg = WriteConfig("hal_fast_sync", R"(hal:
  transport: inproc
  start_simulator: true
  sync_period_us: 500
  min_sync_period_us: 500
  sdo_timeout_ms: 2000
  heartbeat_consumer_ms: 3000
  selftest:
    joint_step: 0.02
    move_time: 0.1
    max_missed_sync_share: 0.0
)");
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  std::remove(cfg.c_str());
  EXPECT_EQ(r.exit_code, 4) << r.err;
  ASSERT_FALSE(r.lines.empty());
  const std::string& last = r.lines.back();
  EXPECT_NE(last.find("\"step\": \"stop\""), std::string::npos) << last;
  EXPECT_NE(last.find("\"ok\": false"), std::string::npos) << last;
  EXPECT_NE(last.find("cannot keep hal.sync_period_us 500 us"), std::string::npos) << last;
}

// Joint limits narrower than the selftest's step are the configuration's fault: exit 2,
// one line naming the joint, before anything is commanded.
TEST(HalSelftestTest, JointLimitsNarrowerThanTheStepAreAConfigurationError) {
  const std::string cfg = WriteConfig("hal_narrow", R"(hal:
  transport: inproc
  start_simulator: true
  joints:
    position_min: [-0.01, -6.283185, -3.141593, -6.283185, -6.283185, -6.283185]
    position_max: [0.01, 6.283185, 3.141593, 6.283185, 6.283185, 6.283185]
arm:
  position_min: [-0.01, -6.283185, -3.141593, -6.283185, -6.283185, -6.283185]
  position_max: [0.01, 6.283185, 3.141593, 6.283185, 6.283185, 6.283185]
pick:
  home_joints: [0.0, -1.9, 1.9, -1.571, -1.571, 0.0]
  place_joints: [0.0, -1.9, 1.9, -1.571, -1.571, 0.0]
)");
  const RunResult r = RunSqgrasp("hal --config " + cfg + " selftest");
  std::remove(cfg.c_str());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(r.lines.empty());
  EXPECT_NE(r.err.find("joint 1's limits [-0.0100, 0.0100] rad are narrower than "
                       "hal.selftest.joint_step 0.0500 rad"),
            std::string::npos)
      << r.err;
}

TEST(HalSelftestTest, UsageAndConfigErrorsExitTwo) {
  RunResult r = RunSqgrasp("hal selftset");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown action 'selftset'"), std::string::npos) << r.err;
  const std::string cfg = WriteConfig("hal_bad", "hal:\n  sync_period_us: 5\n");
  r = RunSqgrasp("hal --config " + cfg + " selftest");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("hal.sync_period_us: must be in [500, 100000], got 5"), std::string::npos)
      << r.err;
  std::remove(cfg.c_str());
  // A period below the configured minimum is refused before anything starts.
  const std::string fast = WriteConfig("hal_fast", "hal:\n  sync_period_us: 800\n");
  r = RunSqgrasp("hal --config " + fast + " selftest");
  std::remove(fast.c_str());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.lines.empty());
  EXPECT_NE(r.err.find("hal.sync_period_us: 800 us is below hal.min_sync_period_us (1000 us)"),
            std::string::npos)
      << r.err;
  r = RunSqgrasp("hal --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_FALSE(r.lines.empty());
}

}  // namespace
