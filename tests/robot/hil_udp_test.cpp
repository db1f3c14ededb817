// Hardware in the loop across processes: `sqgrasp pick --config config/sim.yaml` drives the
// sqgrasp-drive-sim process (which sqgrasp starts) over the loopback UDP bus in real time.
// The simulator's gripper is told through its control pipe what the ground-truth evaluator
// finds at the FK of the drives' actual joints when the gripper closes. Injected faults (the
// simulator's --fault specs, through `sqgrasp pick --sim-fault`): a drive that faults
// mid-move, a node whose heartbeat stops, an SDO never answered, a gripper that closes on
// nothing, the simulator killed mid-move; and SIGTERM/SIGINT during `sqgrasp pick` and
// `sqgrasp hal selftest`. Each ends in the safe state within a bounded time, with the
// reason in the last line.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"

extern char** environ;

namespace {

using sqgrasp::testing::CountOf;
using sqgrasp::testing::LastLine;

struct LiveRun {
  int exit_code{-1};
  bool signalled{false};
  std::string out;
  std::string err;
  double seconds{0.0};
};

// Runs sqgrasp with `args` (split at spaces), reading its stdout line by line; `on_line`
// (may be empty) sees each line with the child's pid. The child is killed after
// `limit_s` (a hang fails the test rather than the suite).
LiveRun RunLive(const std::string& args, double limit_s,
                const std::function<void(const std::string&, pid_t)>& on_line = nullptr) {
  LiveRun r;
  std::vector<std::string> words = {SQGRASP_BINARY};
  std::istringstream in(args);
  for (std::string w; in >> w;) words.push_back(w);
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  int out[2];
  if (::pipe(out) != 0) return r;
  const std::string err_path = sqgrasp::testing::TempDir() + "/hil_stderr.txt";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  posix_spawn_file_actions_addclose(&fa, out[0]);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const auto t0 = std::chrono::steady_clock::now();
  const int spawned = ::posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(out[1]);
  if (spawned != 0) {
    ::close(out[0]);
    return r;
  }
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::string pending;
  bool killed = false;
  for (;;) {
    pollfd p{out[0], POLLIN, 0};
    ::poll(&p, 1, 100);
    if (!killed && elapsed() > limit_s) {
      ::kill(pid, SIGKILL);
      killed = true;
    }
    if (!(p.revents & (POLLIN | POLLHUP))) continue;
    char buf[4096];
    const ssize_t n = ::read(out[0], buf, sizeof(buf));
    if (n <= 0) break;
    pending.append(buf, static_cast<std::size_t>(n));
    for (std::size_t eol = pending.find('\n'); eol != std::string::npos; eol = pending.find('\n')) {
      const std::string line = pending.substr(0, eol);
      pending.erase(0, eol + 1);
      r.out += line + "\n";
      if (on_line) on_line(line, pid);
    }
  }
  ::close(out[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.seconds = elapsed();
  r.signalled = WIFSIGNALED(status);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = sqgrasp::testing::Slurp(err_path);
  return r;
}

bool Has(const std::string& text, const std::string& what) {
  return text.find(what) != std::string::npos;
}

const std::string kSimConfig = std::string(SQGRASP_SOURCE_DIR) + "/config/sim.yaml";

std::string Pick(const std::string& extra) {
  return "pick --seed 3 --objects 4 --config " + kSimConfig + " " + extra;
}

// A hang is killed at this; every case below must end well within it.
constexpr double kLimitS = 150.0;

TEST(HilUdp, SyntheticSceneToPlacedObjectAcrossProcesses) {
  const LiveRun r = RunLive(Pick(""), kLimitS);
  ASSERT_EQ(r.exit_code, 0) << r.err << LastLine(r.out);
  for (const char* state : {"startup", "perceive", "choose", "to_pregrasp", "approach", "close",
                            "check", "lift", "to_place", "open", "home", "placed"}) {
    EXPECT_GE(CountOf(r.out, std::string("\"state\": \"") + state + "\""), 1) << state;
  }
  const std::string last = LastLine(r.out);
  EXPECT_TRUE(Has(last, "\"hal\": \"drive simulator\"")) << last;
  EXPECT_TRUE(Has(last, "\"simulated_gripper\": \"ground truth\"")) << last;
  EXPECT_TRUE(Has(last, "\"missed\": 0")) << last;
}

// The safe end of a fault: exit 4, the result line says safe_stopped with the reason.
void ExpectSafeStop(const LiveRun& r, const std::string& reason, double max_s) {
  EXPECT_EQ(r.exit_code, 4) << r.err << LastLine(r.out);
  EXPECT_FALSE(r.signalled);
  const std::string last = LastLine(r.out);
  EXPECT_TRUE(Has(last, "\"state\": \"result\"")) << last;
  EXPECT_TRUE(Has(last, "safe_stopped")) << last;
  EXPECT_TRUE(Has(last, "quick stop")) << last;
  EXPECT_TRUE(Has(last, reason)) << reason << " not in " << last;
  EXPECT_LT(r.seconds, max_s);
}

TEST(HilUdp, DriveFaultMidMoveEndsInTheSafeState) {
  // Node 3 (joint 3) over-current 5 s after it became operational: the arm is moving then.
  const LiveRun r = RunLive(Pick("--sim-fault overcurrent-after:3:5000"), kLimitS);
  ExpectSafeStop(r, "node 3", 60.0);
  EXPECT_TRUE(Has(LastLine(r.out), "HAL fault")) << LastLine(r.out);
}

TEST(HilUdp, HeartbeatLossEndsInTheSafeState) {
  const LiveRun r = RunLive(Pick("--sim-fault silent-heartbeat:2:5000"), kLimitS);
  ExpectSafeStop(r, "heartbeat", 60.0);
  EXPECT_TRUE(Has(LastLine(r.out), "node 2")) << LastLine(r.out);
}

TEST(HilUdp, UnansweredSdoEndsInTheSafeState) {
  const LiveRun r = RunLive(Pick("--sim-fault no-sdo:4"), kLimitS);
  ExpectSafeStop(r, "node 4", 60.0);
}

TEST(HilUdp, GripperClosingOnNothingRetriesThenExitsThree) {
  const LiveRun r = RunLive(Pick("--sim-fault gripper-empty"), kLimitS);
  ASSERT_EQ(r.exit_code, 3) << r.err << LastLine(r.out);
  const std::string last = LastLine(r.out);
  EXPECT_TRUE(Has(last, "\"missed\": 3")) << last;
  EXPECT_TRUE(Has(last, "nothing placed")) << last;
  EXPECT_EQ(CountOf(r.out, "\"state\": \"retreat\""), 3);
}

TEST(HilUdp, SimulatorKilledMidMoveEndsInTheSafeState) {
  const LiveRun r = RunLive(Pick("--sim-fault die:5000"), kLimitS);
  ExpectSafeStop(r, "simulator was killed by signal 9", 60.0);
}

TEST(HilSignal, SigtermDuringPickQuickStopsThenExits143) {
  bool sent = false;
  const LiveRun r = RunLive(Pick(""), kLimitS, [&](const std::string& line, pid_t pid) {
    if (!sent && Has(line, "\"state\": \"to_pregrasp\"")) {
      ::kill(pid, SIGTERM);
      sent = true;
    }
  });
  ASSERT_TRUE(sent) << r.out;
  EXPECT_EQ(r.exit_code, 128 + SIGTERM) << r.err << LastLine(r.out);
  const std::string last = LastLine(r.out);
  EXPECT_TRUE(Has(last, "safe_stopped")) << last;
  EXPECT_TRUE(Has(last, "signal 15; quick stop")) << last;
  EXPECT_EQ(CountOf(r.out, "\"state\": \"placed\""), 0);
}

TEST(HilSignal, SigintDuringPickQuickStopsThenExits130) {
  bool sent = false;
  const LiveRun r = RunLive(Pick(""), kLimitS, [&](const std::string& line, pid_t pid) {
    if (!sent && Has(line, "\"state\": \"approach\"")) {
      ::kill(pid, SIGINT);
      sent = true;
    }
  });
  ASSERT_TRUE(sent) << r.out;
  EXPECT_EQ(r.exit_code, 128 + SIGINT) << r.err << LastLine(r.out);
  EXPECT_TRUE(Has(LastLine(r.out), "signal 2; quick stop")) << LastLine(r.out);
}

TEST(HilSignal, SigtermDuringSelftestQuickStopsThenExits143) {
  bool sent = false;
  const LiveRun r = RunLive("hal --config " + kSimConfig + " selftest", kLimitS,
                            [&](const std::string& line, pid_t pid) {
                              if (!sent && Has(line, "\"step\": \"enable\"")) {
                                ::kill(pid, SIGTERM);
                                sent = true;
                              }
                            });
  ASSERT_TRUE(sent) << r.out;
  EXPECT_EQ(r.exit_code, 128 + SIGTERM) << r.err << LastLine(r.out);
  const std::string last = LastLine(r.out);
  EXPECT_TRUE(Has(last, "signal 15: quick stop")) << last;
  EXPECT_LT(r.seconds, 60.0);
}

}  // namespace
