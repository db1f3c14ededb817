// sqgrasp-drive-sim: CiA 402 drives and a gripper (hal/sim) on the loopback UDP CAN bus,
// or on a SocketCAN interface, in real time, so that `sqgrasp hal selftest` and the
// cross-process tests have a robot to talk to. The nodes come from the same configuration
// file as sqgrasp's (hal section).
//
//   sqgrasp-drive-sim [--config FILE] --peer-port PORT [--udp-port PORT]
//                     [--object-width M] [--fault SPEC]... [--max-runtime S]
//   sqgrasp-drive-sim [--config FILE] --socketcan IFACE [...]
//                     [--control-fd FD]
//
// The bus: UDP to --peer-port, or with --socketcan (or hal.transport: socketcan in the
// configuration, on hal.interface) a raw CAN socket on that interface (vcan0 for tests).
//
// Faults: overcurrent:NODE[:STATE] (EMCY 0x2310 when NODE enters STATE, default
// operation_enabled), overcurrent-after:NODE:MS (EMCY 0x2310 once NODE has been
// operational MS and is enabled: a drive that faults mid-move), silent-heartbeat:NODE[:MS]
// (heartbeats stop MS after NODE became operational, default 300), no-sdo:NODE (ignores
// SDO requests), gripper-empty (the fingers close on nothing), die:MS (the process kills
// itself with SIGKILL MS after node 1 became operational: a simulator lost mid-move).
//
// --control-fd FD: a pipe (sqgrasp gives its write end) carrying one command a line,
// read before the bus in every cycle, so that a command written before a CAN frame is
// applied before that frame: `object-width M` (an object M metres wide is between the
// gripper's fingers from now on; 0 = nothing; ignored after gripper-empty) and `fault SPEC` (one of
// the faults above, from now on). Exits on SIGTERM/SIGINT, when its parent dies, when sqgrasp's
// heartbeat has been gone for 5 s after it was seen, or after --max-runtime seconds.
#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "sim/drive_sim.hpp"
#include "socketcan/socketcan.hpp"
#include "sqgrasp/hal/canopen.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "udp/udp_can.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

std::int64_t MonotonicMicros() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

int Usage(const char* why) {
  std::fprintf(stderr,
               "sqgrasp-drive-sim: %s\nusage: sqgrasp-drive-sim [--config FILE] "
               "(--peer-port PORT [--udp-port PORT] | --socketcan IFACE) [--object-width M] "
               "[--fault SPEC]... [--max-runtime S] [--control-fd FD]\n"
               "faults: overcurrent:NODE[:STATE] overcurrent-after:NODE:MS "
               "silent-heartbeat:NODE[:MS] no-sdo:NODE gripper-empty die:MS\n",
               why);
  return 2;
}

bool ParseState(const std::string& s, sqgrasp::hal::cia402::State* out) {
  using sqgrasp::hal::cia402::State;
  for (State st : {State::kSwitchOnDisabled, State::kReadyToSwitchOn, State::kSwitchedOn,
                   State::kOperationEnabled, State::kQuickStopActive}) {
    if (s == sqgrasp::hal::cia402::ToString(st)) {
      *out = st;
      return true;
    }
  }
  return false;
}

bool ParseInt(const std::string& s, long lo, long hi, long* out) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

// A fault that starts `after_us` after `node` became operational.
struct Delayed {
  enum Kind { kSilentHeartbeat, kOverCurrent, kDie } kind;
  int node;
  std::int64_t after_us;
  std::int64_t operational_since_us;
};

// Applies one fault SPEC (see the header) now or arms it in `delayed`; false with `why`.
// gripper-empty sets *gripper_empty, after which object-width commands are ignored.
bool ApplyFault(const std::string& f, const sqgrasp::hal::HalConfig& config,
                sqgrasp::hal::DriveSim* sim, std::vector<Delayed>* delayed, bool* gripper_empty,
                std::string* why) {
  namespace hal = sqgrasp::hal;
  const std::size_t c1 = f.find(':');
  const std::string kind = f.substr(0, c1);
  std::string rest = c1 == std::string::npos ? "" : f.substr(c1 + 1);
  const std::size_t c2 = rest.find(':');
  const std::string node_text = rest.substr(0, c2);
  const std::string arg = c2 == std::string::npos ? "" : rest.substr(c2 + 1);
  long node = 0;
  if (kind == "gripper-empty") {
    sim->SetGripperObject(config.gripper.node_id, 0.0);
    *gripper_empty = true;
    return true;
  }
  if (kind == "die") {
    long ms = 0;
    if (!ParseInt(node_text, 0, 3600000, &ms)) {
      *why = "bad time in fault '" + f + "' (die:MS)";
      return false;
    }
    delayed->push_back({Delayed::kDie, 1, ms * 1000, -1});
    return true;
  }
  if (!ParseInt(node_text, 1, hal::canopen::kMaxNodeId, &node)) {
    *why = "bad node in fault '" + f + "'";
    return false;
  }
  if (kind == "overcurrent") {
    hal::cia402::State st = hal::cia402::State::kOperationEnabled;
    if (!arg.empty() && !ParseState(arg, &st)) {
      *why = "bad state in fault '" + f + "' (e.g. operation_enabled)";
      return false;
    }
    sim->InjectOverCurrent(static_cast<int>(node), st);
  } else if (kind == "overcurrent-after" || kind == "silent-heartbeat") {
    long ms = 300;
    if ((kind == "overcurrent-after" && arg.empty()) ||
        (!arg.empty() && !ParseInt(arg, 0, 3600000, &ms))) {
      *why = "bad time in fault '" + f + "'";
      return false;
    }
    delayed->push_back(
        {kind == "overcurrent-after" ? Delayed::kOverCurrent : Delayed::kSilentHeartbeat,
         static_cast<int>(node), ms * 1000, -1});
  } else if (kind == "no-sdo") {
    sim->SetSdoSilent(static_cast<int>(node), true);
  } else {
    *why = "unknown fault '" + f + "'";
    return false;
  }
  return true;
}

// The control pipe: complete lines are taken as commands; a partial one waits.
class ControlPipe {
 public:
  explicit ControlPipe(int fd) : fd_(fd) {
    if (fd_ >= 0) ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  int fd() const { return fd_; }
  // Runs `apply` on every complete line received so far.
  template <typename F>
  void Poll(F&& apply) {
    if (fd_ < 0) return;
    char buf[512];
    for (;;) {
      const ssize_t n = ::read(fd_, buf, sizeof(buf));
      if (n > 0) {
        pending_.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) {  // the writer is gone: no more commands
        ::close(fd_);
        fd_ = -1;
      }
      break;
    }
    for (std::size_t eol = pending_.find('\n'); eol != std::string::npos;
         eol = pending_.find('\n')) {
      apply(pending_.substr(0, eol));
      pending_.erase(0, eol + 1);
    }
  }

 private:
  int fd_;
  std::string pending_;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace sqgrasp;
  std::string config_path;
  long peer_port = 0;
  long udp_port = 0;
  double object_width = 0.0;
  double max_runtime_s = 600.0;
  std::string socketcan_interface;
  long control_fd = -1;
  std::vector<std::string> faults;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        char what[96];
        std::snprintf(what, sizeof(what), "%s needs a value", flag);
        std::exit(Usage(what));
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      Usage("CiA 402 drive simulator on the loopback UDP CAN bus");
      return 0;
    } else if (a == "--config") {
      config_path = value("--config");
    } else if (a == "--peer-port") {
      if (!ParseInt(value("--peer-port"), 1, 65535, &peer_port)) return Usage("bad --peer-port");
    } else if (a == "--socketcan") {
      socketcan_interface = value("--socketcan");
    } else if (a == "--udp-port") {
      if (!ParseInt(value("--udp-port"), 0, 65535, &udp_port)) return Usage("bad --udp-port");
    } else if (a == "--object-width") {
      object_width = std::atof(value("--object-width"));
      if (!(object_width >= 0.0 && object_width < 0.5)) return Usage("bad --object-width");
    } else if (a == "--max-runtime") {
      max_runtime_s = std::atof(value("--max-runtime"));
      if (!(max_runtime_s > 0.0)) return Usage("bad --max-runtime");
    } else if (a == "--control-fd") {
      if (!ParseInt(value("--control-fd"), 0, 1 << 20, &control_fd))
        return Usage("bad --control-fd");
    } else if (a == "--fault") {
      faults.push_back(value("--fault"));
    } else {
      return Usage(("unknown argument '" + a + "'").c_str());
    }
  }
  Config config;
  if (!config_path.empty()) {
    try {
      config = io::LoadConfigFile(config_path);
    } catch (const io::ConfigError& e) {
      std::fprintf(stderr, "sqgrasp-drive-sim: %s\n", e.what());
      return 2;
    }
  }
  if (socketcan_interface.empty() && config.hal.transport == "socketcan") {
    socketcan_interface = config.hal.interface;
  }
  if (peer_port == 0 && socketcan_interface.empty()) {
    return Usage("--peer-port (UDP) or --socketcan IFACE is required");
  }
  // Started by sqgrasp: go when it goes, even if it was killed without a word.
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);

  hal::UdpCanTransport udp;
  hal::SocketCanTransport socketcan;
  hal::CanTransport* bus = &udp;
  int bus_fd = -1;
  char bus_text[64];
  if (!socketcan_interface.empty()) {
    if (Status s = socketcan.Open(socketcan_interface.c_str()); !s.ok()) {
      std::fprintf(stderr, "sqgrasp-drive-sim: %s\n", s.reason());
      return 4;
    }
    bus = &socketcan;
    bus_fd = socketcan.fd();
    std::snprintf(bus_text, sizeof(bus_text), "socketcan %s", socketcan_interface.c_str());
  } else {
    if (Status s = udp.Open(static_cast<int>(udp_port), static_cast<int>(peer_port)); !s.ok()) {
      std::fprintf(stderr, "sqgrasp-drive-sim: %s\n", s.reason());
      return 4;
    }
    bus_fd = udp.fd();
    std::snprintf(bus_text, sizeof(bus_text), "udp 127.0.0.1:%d -> %ld", udp.local_port(),
                  peer_port);
  }
  hal::DriveSim sim(bus);
  sim.AddNodesFromConfig(config.hal, object_width);

  std::vector<Delayed> delayed;
  bool gripper_empty = false;
  for (const std::string& f : faults) {
    std::string why;
    if (!ApplyFault(f, config.hal, &sim, &delayed, &gripper_empty, &why)) {
      return Usage(why.c_str());
    }
  }
  ControlPipe control(static_cast<int>(control_fd));
  auto command = [&](const std::string& line) {
    std::string why;
    if (line.rfind("object-width ", 0) == 0) {
      char* end = nullptr;
      const double w = std::strtod(line.c_str() + 13, &end);
      if (*end == '\0' && w >= 0.0 && w < 0.5) {
        if (!gripper_empty) {
          sim.SetGripperObject(config.hal.gripper.node_id, w * config.hal.gripper.counts_per_m);
        }
        return;
      }
      why = "bad width";
    } else if (line.rfind("fault ", 0) == 0) {
      if (ApplyFault(line.substr(6), config.hal, &sim, &delayed, &gripper_empty, &why)) return;
    } else {
      why = "unknown command";
    }
    std::fprintf(stderr, "sqgrasp-drive-sim: control: '%s': %s\n", line.c_str(), why.c_str());
  };
  std::fprintf(stderr, "sqgrasp-drive-sim: %d joints%s on %s\n", config.hal.joints.count,
               config.hal.gripper.node_id ? " + gripper" : "", bus_text);

  const std::int64_t start = MonotonicMicros();
  std::int64_t master_seen_us = -1;
  std::uint64_t syncs = 0;
  while (!g_stop) {
    const std::int64_t now = MonotonicMicros();
    // Commands first: one written before a frame was sent applies before that frame.
    control.Poll(command);
    sim.Update(now);
    // The master's liveness, judged from its SYNCs (it sends them while configured).
    if (sim.syncs_seen() != syncs) {
      syncs = sim.syncs_seen();
      master_seen_us = now;
    }
    if (master_seen_us >= 0 && now - master_seen_us > 5'000'000) break;
    if (now - start > static_cast<std::int64_t>(max_runtime_s * 1e6)) break;
    for (Delayed& d : delayed) {
      if (d.operational_since_us < 0 && sim.nmt_state(d.node) == hal::canopen::kNmtOperational) {
        d.operational_since_us = now;
      }
      if (d.operational_since_us < 0 || now - d.operational_since_us < d.after_us) continue;
      if (d.kind == Delayed::kSilentHeartbeat) {
        sim.SetHeartbeatSilent(d.node, true);
      } else if (d.kind == Delayed::kOverCurrent) {
        sim.InjectOverCurrent(d.node, hal::cia402::State::kOperationEnabled);
        d.after_us = INT64_MAX / 2;  // once
      } else {
        std::fprintf(stderr, "sqgrasp-drive-sim: fault die: killing myself\n");
        std::raise(SIGKILL);
      }
    }
    pollfd p[2] = {{bus_fd, POLLIN, 0}, {control.fd(), POLLIN, 0}};
    ::poll(p, control.fd() >= 0 ? 2 : 1, 1);
  }
  return 0;
}
