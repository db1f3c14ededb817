// Opens the bus a HalConfig names (see transport_factory.hpp).
#include "sqgrasp/hal/transport_factory.hpp"

#include <cstdio>

#include "inproc/inproc_bus.hpp"
#include "sim/drive_sim.hpp"
#include "socketcan/socketcan.hpp"
#include "sqgrasp/hal/frame_log.hpp"
#include "udp/udp_can.hpp"

namespace sqgrasp::hal {

ConfiguredBus::ConfiguredBus() = default;
ConfiguredBus::~ConfiguredBus() = default;

Status ConfiguredBus::Open(const HalConfig& config) {
  if (Status s = OpenTransport(config); !s.ok()) return s;
  return OpenFrameLog(config);
}

Status ConfiguredBus::OpenTransport(const HalConfig& c) {
  if (c.transport == "socketcan") {
    socketcan_ = std::make_unique<SocketCanTransport>();
    // Only the frames of CANopen's predefined connection set for 7-bit node ids.
    const CanFilter all{0, 0};
    if (Status s = socketcan_->Open(c.interface.c_str(), &all, 1); !s.ok()) return s;
    transport_ = socketcan_.get();
    description_ = "socketcan " + c.interface;
  } else if (c.transport == "udp") {
    udp_ = std::make_unique<UdpCanTransport>();
    if (Status s = udp_->Open(c.udp_port, c.udp_peer_port); !s.ok()) return s;
    transport_ = udp_.get();
    char text[40];
    std::snprintf(text, sizeof(text), "udp 127.0.0.1:%d", udp_->local_port());
    description_ = text;
  } else {
    // Two endpoints: the master's and the simulator's.
    inproc_ = std::make_unique<InprocBus>(2, 4096);
    InprocBus::Endpoint* master = inproc_->Attach();
    sim_ = std::make_unique<DriveSim>(inproc_->Attach());
    sim_->AddNodesFromConfig(c, 0.0);
    gripper_node_ = c.gripper.node_id;
    gripper_counts_per_m_ = c.gripper.counts_per_m;
    transport_ = master;
    description_ = "inproc bus with the simulator in this process";
  }
  return Status::Ok();
}

Status ConfiguredBus::OpenFrameLog(const HalConfig& c) {
  if (c.frame_log.empty()) return Status::Ok();
  log_ = std::make_unique<FrameLogTransport>(transport_, c.frame_log);
  if (!log_->ok()) return Status::Error(StatusCode::kFault, "%s", log_->last_error());
  transport_ = log_.get();
  description_ += ", frame log " + c.frame_log;
  return Status::Ok();
}

int ConfiguredBus::udp_local_port() const { return udp_ ? udp_->local_port() : 0; }

void ConfiguredBus::Tick(std::int64_t now_us) {
  if (sim_) sim_->Update(now_us);
}

bool ConfiguredBus::SetSimulatedGripperObject(double width_m) {
  if (!sim_ || gripper_node_ == 0) return false;
  sim_->SetGripperObject(gripper_node_, width_m * gripper_counts_per_m_);
  return true;
}

}  // namespace sqgrasp::hal
