// CAN frames over loopback UDP, so that separate programs (sqgrasp and the drive
// simulator) share one simulated bus. The idea of cannelloni and socketcand: each end
// owns a UDP socket and sends every frame to its peers; a frame is one datagram.
//
// Datagram (17 bytes): 'S' 'C' version(1) flags, id (u32 little-endian), dlc, 8 data
// bytes. A peer is either configured (a port on 127.0.0.1) or learned from the first
// valid datagram, which lets both ends use ephemeral ports: the side started first binds
// port 0, tells the other its port, and learns the answer's source. Up to kMaxPeers.
#pragma once

#include <netinet/in.h>

#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/can.hpp"

namespace sqgrasp::hal {

class UdpCanTransport final : public CanTransport {
 public:
  static constexpr int kMaxPeers = 4;
  static constexpr int kDatagramSize = 17;

  UdpCanTransport() = default;
  ~UdpCanTransport() override;
  UdpCanTransport(const UdpCanTransport&) = delete;
  UdpCanTransport& operator=(const UdpCanTransport&) = delete;

  // Binds 127.0.0.1:`local_port` (0 = ephemeral) and, when `peer_port` != 0, sends to
  // 127.0.0.1:`peer_port`; otherwise peers are learned from what arrives.
  Status Open(int local_port, int peer_port);
  void Close();

  CanResult Send(const CanFrame& frame) override;
  CanResult Receive(CanFrame* frame) override;
  const char* last_error() const override { return error_; }
  const char* name() const override { return "udp"; }

  int local_port() const { return local_port_; }
  int peer_count() const { return peer_count_; }
  int fd() const { return fd_; }
  std::uint64_t malformed() const { return malformed_; }

 private:
  void AddPeer(const sockaddr_in& addr);

  int fd_{-1};
  int local_port_{0};
  sockaddr_in peers_[kMaxPeers]{};
  int peer_count_{0};
  std::uint64_t malformed_{0};
  char error_[160]{};
};

}  // namespace sqgrasp::hal
