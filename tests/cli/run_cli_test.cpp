// `sqgrasp run` and `sqgrasp latency` as a user and as systemd run them: the per-frame JSON
// lines and the summary, the arm picking on config/sim.yaml, a trace analysed by `latency`,
// bad configuration, and a test that plays the service manager (NOTIFY_SOCKET: READY,
// regular WATCHDOG pings also while the arm moves, STOPPING; SIGTERM -> exit 0 within 5 s).
#include <dirent.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_runner.hpp"

extern char** environ;

namespace sqgrasp::testing {
namespace {

const std::string kSource = SQGRASP_SOURCE_DIR;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

TEST(RunCliTest, PerceptionServicePrintsOneLinePerFrameAndASummary) {
  const CommandResult r =
      RunSqgrasp("run --config " + kSource + "/config/sim-perception.yaml --frames 12 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 13u) << r.out;
  for (int i = 0; i < 12; ++i) {
    const std::string& l = lines[i];
    for (const char* field :
         {"\"schema\": \"sqgrasp/1\"",
          "\"frame_index\": ", "\"timestamp\": ", "\"object_count\": ", "\"best\": ",
          "\"reason\": ", "\"timing_ms\": {\"capture\": ", "\"total\": ", "\"deadline_miss\": "}) {
      EXPECT_NE(l.find(field), std::string::npos) << field << " in " << l;
    }
  }
  // Five objects per synthetic scene: the service finds a best grasp in most frames.
  EXPECT_NE(lines[0].find("\"best\": {\"object\": "), std::string::npos) << lines[0];
  EXPECT_NE(lines[12].find("\"type\": \"summary\", \"frames\": 12"), std::string::npos)
      << lines[12];
  EXPECT_NE(lines[12].find("\"stopped_by\": \"frames\""), std::string::npos);
}

TEST(RunCliTest, SimConfigurationPicksWhenTheArmIsIdle) {
  const CommandResult r =
      RunSqgrasp("run --config " + kSource + "/config/sim.yaml --frames 300 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 301u);
  const std::string& summary = lines.back();
  EXPECT_EQ(summary.find("\"picks_started\": 0"), std::string::npos) << summary;
  EXPECT_NE(r.out.find("\"handed_over\": true"), std::string::npos);
  // While the arm moves, perception pauses (loop.while_moving: pause).
  EXPECT_NE(r.out.find("\"paused\": true"), std::string::npos);
}

TEST(RunCliTest, TraceIsAnalysedByLatency) {
  const std::string trace = TempDir() + "/trace.csv";
  const std::string plot = TempDir() + "/latency.png";
  const CommandResult r = RunSqgrasp("run --config " + kSource +
                                     "/config/sim-perception.yaml --frames 10 --trace " + trace);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = Slurp(trace);
  ASSERT_EQ(text.rfind("frame,stage,object,start_us,end_us,capture_us\n", 0), 0u);
  EXPECT_NE(text.find(",fit,"), std::string::npos);
  const CommandResult a = RunSqgrasp("latency --trace " + trace + " --json --plot " + plot);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  // The warm-up frames are in the trace too (loop.warmup_frames 3).
  EXPECT_NE(a.out.find("{\"schema\": \"sqgrasp/1\", \"frames\": 13, \"deadline_ms\": 33.3,"),
            std::string::npos)
      << a.out;
  for (const char* key : {"\"stages\": {\"capture\": {\"min\": ", "\"fit\": {",
                          "\"median\": ", "\"p90\": ", "\"p99\": ", "\"max\": ", "\"total\": {"}) {
    EXPECT_NE(a.out.find(key), std::string::npos) << key;
  }
  EXPECT_EQ(Lines(a.out).size(), 1u);
  EXPECT_EQ(Slurp(plot).substr(1, 3), "PNG");
  Spit(TempDir() + "/bad.csv", "frame,stage,object,start_us,end_us,capture_us\n1,fit,0,x\n");
  const CommandResult bad = RunSqgrasp("latency --trace " + TempDir() + "/bad.csv");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bad.csv:2: malformed trace line"), std::string::npos) << bad.err;
}

TEST(RunCliTest, LatencyRunsTheLoopAndPrintsOneObject) {
  const std::string csv = TempDir() + "/latency.csv";
  const CommandResult r = RunSqgrasp("latency --config " + kSource +
                                     "/config/sim-perception.yaml --frames 8 --json --csv " + csv);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"frames\": 8,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"deadline_misses\": "), std::string::npos);
  const std::vector<std::string> rows = Lines(Slurp(csv));
  ASSERT_EQ(rows.size(), 9u);
  EXPECT_EQ(rows[0],
            "frame,capture,plane,normals,segment,outliers,pose,mirror,fit,grasp,decision,total");
}

TEST(RunCliTest, BadLoopConfigurationIsOneLineAndExitTwo) {
  const std::string config = TempDir() + "/bad-loop.yaml";
  Spit(config, "loop:\n  while_moving: sometimes\n");
  const CommandResult r = RunSqgrasp("run --config " + config + " --frames 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("while_moving"), std::string::npos) << r.err;
  EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
  const CommandResult none = RunSqgrasp("run --frames 1");
  EXPECT_EQ(none.exit_code, 2);
}

TEST(RunCliTest, RefusedRealtimeSettingIsOneLineAndFatalOnlyWhenRequired) {
  // CPU 1000 does not exist here: sched_setaffinity refuses it, as it would refuse an
  // unprivileged SCHED_FIFO or mlockall.
  const std::string required = TempDir() + "/rt-required.yaml";
  Spit(required, "loop:\n  cpu: 1000\n  realtime_required: true\n");
  const CommandResult r = RunSqgrasp("run --config " + required + " --frames 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("loop.cpu 1000: sched_setaffinity refused"), std::string::npos) << r.err;
  const std::string optional = TempDir() + "/rt-optional.yaml";
  Spit(optional, "loop:\n  cpu: 1000\n");
  const CommandResult o = RunSqgrasp("run --config " + optional + " --frames 1 --json");
  EXPECT_EQ(o.exit_code, 0) << o.err;
  EXPECT_NE(o.err.find("loop.cpu 1000: sched_setaffinity refused"), std::string::npos) << o.err;
  EXPECT_EQ(Lines(o.out).size(), 2u);
}

// `sqgrasp run ARGS` as a separate process, stdout and stderr into files.
struct Spawned {
  pid_t pid{0};
  std::string out_path;
  std::string err_path;
};

Spawned SpawnRun(const std::vector<std::string>& args, const std::string& name) {
  Spawned s;
  s.out_path = TempDir() + "/" + name + "-out.txt";
  s.err_path = TempDir() + "/" + name + "-err.txt";
  std::vector<std::string> argv_s = {SQGRASP_BINARY, "run"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, s.out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, s.err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (posix_spawn(&s.pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) s.pid = 0;
  posix_spawn_file_actions_destroy(&actions);
  return s;
}

// Waits until `path` contains `text` (polling), at most timeout_s; false on time out or
// when the process ended.
bool WaitFor(const Spawned& s, const std::string& path, const std::string& text, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (Slurp(path).find(text) != std::string::npos) return true;
    int status = 0;
    if (waitpid(s.pid, &status, WNOHANG) == s.pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Waits at most timeout_s for the exit; its code, or -1 (then killed).
int WaitExit(const Spawned& s, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < until) {
    if (waitpid(s.pid, &status, WNOHANG) == s.pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(s.pid, SIGKILL);
  waitpid(s.pid, &status, 0);
  return -1;
}

TEST(RunCliTest, SigtermWhileTheArmMovesQuickStopsKeepsTheGripperAndExitsZeroWithinFiveSeconds) {
  const std::string config = TempDir() + "/sim-debug.yaml";
  Spit(config, Slurp(kSource + "/config/sim.yaml") + "\nlog:\n  level: debug\n");
  const std::string trace = TempDir() + "/sigterm-trace.csv";
  const Spawned s = SpawnRun({"--config", config, "--json", "--trace", trace}, "sigterm");
  ASSERT_GT(s.pid, 0);
  // The arm on its way to a pregrasp: moving (the first pick whose candidate was planned).
  ASSERT_TRUE(WaitFor(s, s.err_path, ": to_pregrasp candidate", 120.0)) << Slurp(s.err_path);
  const auto term = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(s.pid, SIGTERM), 0);
  const int code = WaitExit(s, 5.0);
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - term).count();
  EXPECT_EQ(code, 0) << Slurp(s.err_path);
  EXPECT_LT(took, 5.0);
  const std::string err = Slurp(s.err_path);
  // "sqgrasp: pick N: to_pregrasp candidate ...": the pick that was moving.
  const std::size_t moving_at = err.find(": to_pregrasp candidate");
  ASSERT_NE(moving_at, std::string::npos);
  const std::size_t pick_at = err.rfind("pick ", moving_at);
  ASSERT_NE(pick_at, std::string::npos);
  const std::string pick = err.substr(pick_at, moving_at - pick_at);  // "pick N"
  const std::size_t signal_at = err.find("signal 15: stopping");
  ASSERT_NE(signal_at, std::string::npos) << err;
  // After the signal: the sequence's safe stop (a quick stop), no further state of the pick
  // (the gripper is not opened, nothing moves on).
  const std::string after = err.substr(signal_at);
  EXPECT_NE(after.find(pick + ": safe_stopped (stop: signal; quick stop"), std::string::npos)
      << pick << ": " << after;
  for (const char* state : {": open", ": approach", ": home", ": lift"}) {
    EXPECT_EQ(after.find(pick + state), std::string::npos)
        << state << " after the signal: " << after;
  }
  const std::vector<std::string> out = Lines(Slurp(s.out_path));
  ASSERT_GE(out.size(), 2u);
  const std::string& summary = out.back();
  EXPECT_NE(summary.find("\"arm_settled\": true"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"stopped_by\": \"signal\""), std::string::npos) << summary;
  // The trace holds the last reported frame (flushed at the stop).
  const std::string& last = out[out.size() - 2];
  const std::size_t at = last.find("\"frame_index\": ");
  ASSERT_NE(at, std::string::npos) << last;
  const std::string index = last.substr(at + 15, last.find(',', at) - at - 15);
  EXPECT_NE(Slurp(trace).find("\n" + index + ",frame,"), std::string::npos) << index;
}

TEST(RunCliTest, SigusrOneWritesOneSnapshot) {
  const std::string dir = TempDir() + "/usr1-snapshots";
  mkdir(dir.c_str(), 0755);
  const std::string config = TempDir() + "/usr1.yaml";
  Spit(config,
       "capture:\n  source: synthetic\n  synthetic:\n    frames: 2\n    objects: 3\n"
       "    rate_hz: 30\nloop:\n  arm: none\n  snapshot_dir: \"" +
           dir + "\"\n");
  const Spawned s = SpawnRun({"--config", config, "--json"}, "usr1");
  ASSERT_GT(s.pid, 0);
  ASSERT_TRUE(WaitFor(s, s.out_path, "\"frame_index\": ", 120.0)) << Slurp(s.err_path);
  ASSERT_EQ(kill(s.pid, SIGUSR1), 0);
  const std::string png_prefix = dir + "/snapshot-";
  std::string found;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (found.empty() && std::chrono::steady_clock::now() < until) {
    if (DIR* d = opendir(dir.c_str())) {
      while (dirent* e = readdir(d)) {
        if (std::string(e->d_name).rfind("snapshot-", 0) == 0) found = dir + "/" + e->d_name;
      }
      closedir(d);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(found.empty()) << "no snapshot after SIGUSR1: " << Slurp(s.err_path);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(kill(s.pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(s, 5.0), 0) << Slurp(s.err_path);
  int files = 0;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) files += std::string(e->d_name).rfind("snapshot-", 0) == 0;
    closedir(d);
  }
  EXPECT_EQ(files, 1);  // one signal, one picture (snapshot_every is 0)
  // A PNG of the frame's size: the signature, then IHDR's width and height (big-endian).
  const std::string png = Slurp(found);
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  auto be32 = [&](std::size_t i) {
    return (static_cast<unsigned char>(png[i]) << 24) |
           (static_cast<unsigned char>(png[i + 1]) << 16) |
           (static_cast<unsigned char>(png[i + 2]) << 8) | static_cast<unsigned char>(png[i + 3]);
  };
  EXPECT_EQ(be32(16), 640u);
  EXPECT_EQ(be32(20), 480u);
  EXPECT_NE(Slurp(s.out_path).find("\"snapshots\": 1"), std::string::npos);
}

// Plays systemd's side of Type=notify with a watchdog.
TEST(RunCliTest, ServiceManagerSeesReadyWatchdogAndStoppingAndSigtermExitsZero) {
  const std::string sock_path = TempDir() + "/notify.sock";
  const int sock = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(sock, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", sock_path.c_str());
  unlink(sock_path.c_str());
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);

  const std::string out_path = TempDir() + "/service-out.jsonl";
  const std::string config = kSource + "/config/sim.yaml";
  const std::string env_socket = "NOTIFY_SOCKET=" + sock_path;
  const std::string env_watchdog = "WATCHDOG_USEC=1000000";  // a ping at least every 250 ms
  std::vector<std::string> argv_s = {SQGRASP_BINARY, "run", "--config", config, "--json"};
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_s = {env_socket, env_watchdog, "JOURNAL_STREAM=8:1234"};
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string v = *e;
    if (v.rfind("NOTIFY_SOCKET=", 0) != 0 && v.rfind("WATCHDOG_", 0) != 0) env_s.push_back(v);
  }
  std::vector<char*> envp;
  for (std::string& e : env_s) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const std::string err_path = TempDir() + "/service-err.txt";
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data()), 0);
  posix_spawn_file_actions_destroy(&actions);

  using Clock = std::chrono::steady_clock;
  auto receive = [&](int timeout_ms, std::string* message) {
    pollfd p{sock, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return false;
    char buf[512];
    const ssize_t n = recv(sock, buf, sizeof(buf), 0);
    if (n <= 0) return false;
    message->assign(buf, static_cast<std::size_t>(n));
    return true;
  };
  // READY within 60 s (start-up renders the synthetic ring and parks the arm).
  std::string m;
  bool ready = false;
  const auto start = Clock::now();
  while (!ready && Clock::now() - start < std::chrono::seconds(60)) {
    if (receive(1000, &m)) ready = m.find("READY=1") != std::string::npos;
  }
  ASSERT_TRUE(ready) << Slurp(err_path);
  // Eight seconds of service: pings every quarter of the period (allowing a loaded machine
  // up to half of it, still well inside the watchdog), picks among them.
  int pings = 0;
  bool status_seen = false;
  double longest_gap_s = 0.0;
  auto last = Clock::now();
  const auto until = Clock::now() + std::chrono::seconds(8);
  while (Clock::now() < until) {
    if (!receive(500, &m)) continue;
    if (m.find("WATCHDOG=1") != std::string::npos) {
      const auto now = Clock::now();
      longest_gap_s = std::max(longest_gap_s, std::chrono::duration<double>(now - last).count());
      last = now;
      ++pings;
    }
    if (m.find("STATUS=frames ") != std::string::npos) status_seen = true;
  }
  EXPECT_GE(pings, 16);
  EXPECT_LT(longest_gap_s, 0.5);
  EXPECT_TRUE(status_seen);

  const auto term = Clock::now();
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  bool stopping = false;
  int status = 0;
  pid_t done = 0;
  while (Clock::now() - term < std::chrono::seconds(5)) {
    if (receive(50, &m) && m.find("STOPPING=1") != std::string::npos) stopping = true;
    done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
  }
  if (done != pid) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    FAIL() << "no exit within 5 s of SIGTERM";
  }
  while (!stopping && receive(0, &m)) stopping = m.find("STOPPING=1") != std::string::npos;
  EXPECT_TRUE(stopping);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << Slurp(err_path);
  const std::string out = Slurp(out_path);
  EXPECT_NE(out.find("\"paused\": true"), std::string::npos);  // pings went on during a pick
  EXPECT_NE(out.find("\"stopped_by\": \"signal\""), std::string::npos);
  // Under systemd (JOURNAL_STREAM), log lines carry sd-daemon priority prefixes.
  EXPECT_EQ(Slurp(err_path).rfind("<6>", 0), 0u) << Slurp(err_path);
  close(sock);
  unlink(sock_path.c_str());
}

}  // namespace
}  // namespace sqgrasp::testing
