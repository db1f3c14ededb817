// The arm's bus and its simulator (see arm_bus.hpp).
#include "arm_bus.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

extern char** environ;

namespace sqgrasp::cli {

namespace {

std::string SimulatorPath(const hal::HalConfig& c) {
  if (!c.simulator_path.empty()) return c.simulator_path;
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n <= 0) return "sqgrasp-drive-sim";
  self[n] = '\0';
  std::string dir(self);
  dir.erase(dir.find_last_of('/') + 1);
  return dir + "sqgrasp-drive-sim";
}

}  // namespace

bool ArmBus::Open(const hal::HalConfig& c, const std::string& config_path,
                  const std::vector<std::string>& sim_faults, std::string* detail,
                  std::string* why) {
  if (Status s = bus_.OpenTransport(c); !s.ok()) {
    *why = s.reason();
    return false;
  }
  inproc_ = c.transport != "udp" && c.transport != "socketcan";
  if (c.transport == "udp" && c.start_simulator && !Spawn(c, config_path, sim_faults, why)) {
    return false;
  }
  if (Status s = bus_.OpenFrameLog(c); !s.ok()) {
    *why = s.reason();
    return false;
  }
  *detail = bus_.description();
  return true;
}

bool ArmBus::SetSimulatedGripperObject(double width_m) {
  if (inproc_) return bus_.SetSimulatedGripperObject(width_m);
  char line[64];
  std::snprintf(line, sizeof(line), "object-width %.6f\n", width_m);
  return WriteControl(line);
}

bool ArmBus::InjectSimulatorFault(const std::string& spec) {
  return WriteControl("fault " + spec + "\n");
}

bool ArmBus::WriteControl(const std::string& line) {
  if (control_fd_ < 0) return false;
  // A line is far below PIPE_BUF: written whole or not at all.
  return ::write(control_fd_, line.data(), line.size()) == static_cast<ssize_t>(line.size());
}

std::string ArmBus::SimulatorGone() {
  if (pid_ <= 0) return "";
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) != pid_) return "";
  pid_ = -1;
  char text[120];
  if (WIFEXITED(status)) {
    std::snprintf(text, sizeof(text), "the simulator exited with status %d (see its message above)",
                  WEXITSTATUS(status));
  } else {
    std::snprintf(text, sizeof(text), "the simulator was killed by signal %d", WTERMSIG(status));
  }
  return text;
}

void ArmBus::StopSimulator() {
  if (control_fd_ >= 0) {
    ::close(control_fd_);
    control_fd_ = -1;
  }
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  for (int i = 0; i < 200; ++i) {
    if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
      pid_ = -1;
      return;
    }
    ::usleep(10000);
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

bool ArmBus::Spawn(const hal::HalConfig& c, const std::string& config_path,
                   const std::vector<std::string>& faults, std::string* why) {
  sim_path_ = SimulatorPath(c);
  if (::access(sim_path_.c_str(), X_OK) != 0) {
    *why = "cannot start the simulator: " + sim_path_ + ": " + std::strerror(errno) +
           " (build the sqgrasp-drive-sim target, or set hal.simulator_path)";
    return false;
  }
  // The control pipe: the simulator inherits the read end; the write end stays here.
  int fds[2];
  if (::pipe(fds) != 0 || ::fcntl(fds[1], F_SETFD, FD_CLOEXEC) != 0) {
    *why = std::string("cannot make the simulator's control pipe: ") + std::strerror(errno);
    return false;
  }
  // A simulator that dies must not take us with it through SIGPIPE on the control pipe.
  ::signal(SIGPIPE, SIG_IGN);
  std::vector<std::string> args = {sim_path_, "--peer-port", std::to_string(bus_.udp_local_port()),
                                   "--control-fd", std::to_string(fds[0])};
  if (!config_path.empty()) {
    args.push_back("--config");
    args.push_back(config_path);
  }
  for (const std::string& f : faults) {
    args.push_back("--fault");
    args.push_back(f);
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int err = ::posix_spawn(&pid_, sim_path_.c_str(), nullptr, nullptr, argv.data(), environ);
  ::close(fds[0]);
  if (err != 0) {
    ::close(fds[1]);
    pid_ = -1;
    *why = "cannot start the simulator " + sim_path_ + ": " + std::strerror(err);
    return false;
  }
  control_fd_ = fds[1];
  ::fcntl(control_fd_, F_SETFL, ::fcntl(control_fd_, F_GETFL) | O_NONBLOCK);
  return true;
}

}  // namespace sqgrasp::cli
