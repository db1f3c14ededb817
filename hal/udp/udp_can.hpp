// CAN frames over loopback UDP, so that separate programs (sqgrasp and the drive
// simulator) share one simulated bus. The idea of cannelloni and socketcand: each end
// owns a UDP socket and sends every frame to its peers; a frame is one datagram.
//
// Datagram (17 bytes): 'S' 'C' version(1) flags, id (u32 little-endian), dlc, 8 data
// bytes. The socket is bound to 127.0.0.1 only (nothing off this machine reaches it) and
// has exactly one peer: either configured (a port on 127.0.0.1) or learned from the first
// valid datagram from 127.0.0.1, which lets both ends use ephemeral ports: the side started
// first binds port 0, tells the other its port, and learns the answer's source. From then
// on a datagram from any other address or port is dropped and counted (foreign()), never
// decoded, and frames are sent to the peer alone.
#pragma once

#include <netinet/in.h>

#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/can.hpp"

namespace sqgrasp::hal {

class UdpCanTransport final : public CanTransport {
 public:
  static constexpr int kMaxPeers = 1;
  static constexpr int kDatagramSize = 17;

  UdpCanTransport() = default;
  ~UdpCanTransport() override;
  UdpCanTransport(const UdpCanTransport&) = delete;
  UdpCanTransport& operator=(const UdpCanTransport&) = delete;

  // Binds 127.0.0.1:`local_port` (0 = ephemeral) and, when `peer_port` != 0, takes
  // 127.0.0.1:`peer_port` as the peer; otherwise the peer is the source of the first valid
  // datagram from 127.0.0.1.
  Status Open(int local_port, int peer_port);
  void Close();

  CanResult Send(const CanFrame& frame) override;
  CanResult Receive(CanFrame* frame) override;
  const char* last_error() const override { return error_; }
  const char* name() const override { return "udp"; }

  int local_port() const { return local_port_; }
  int peer_count() const { return peer_count_; }
  int fd() const { return fd_; }
  // Datagrams dropped: not of the format above; from another address or port than the peer.
  std::uint64_t malformed() const { return malformed_; }
  std::uint64_t foreign() const { return foreign_; }

 private:
  void AddPeer(const sockaddr_in& addr);

  int fd_{-1};
  int local_port_{0};
  sockaddr_in peers_[kMaxPeers]{};
  int peer_count_{0};
  std::uint64_t malformed_{0};
  std::uint64_t foreign_{0};
  char error_[160]{};
};

}  // namespace sqgrasp::hal
