// CAN over loopback UDP (see udp_can.hpp).
#include "udp/udp_can.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace sqgrasp::hal {
namespace {

constexpr std::uint8_t kMagic0 = 'S';
constexpr std::uint8_t kMagic1 = 'C';
constexpr std::uint8_t kVersion = 1;

sockaddr_in Loopback(int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

}  // namespace

UdpCanTransport::~UdpCanTransport() { Close(); }

void UdpCanTransport::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  peer_count_ = 0;
}

Status UdpCanTransport::Open(int local_port, int peer_port) {
  Close();
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    return Status::Error(StatusCode::kFault, "udp bus: socket() failed: %s", std::strerror(errno));
  }
  // A bigger receive buffer rides out a scheduling hiccup of the other process.
  int rcvbuf = 1 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  sockaddr_in local = Loopback(local_port);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) != 0) {
    const int err = errno;
    Close();
    return Status::Error(StatusCode::kFault, "udp bus: cannot bind 127.0.0.1:%d: %s", local_port,
                         std::strerror(err));
  }
  socklen_t len = sizeof(local);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &len);
  local_port_ = ntohs(local.sin_port);
  if (peer_port != 0) AddPeer(Loopback(peer_port));
  return Status::Ok();
}

void UdpCanTransport::AddPeer(const sockaddr_in& addr) {
  for (int i = 0; i < peer_count_; ++i) {
    if (peers_[i].sin_port == addr.sin_port && peers_[i].sin_addr.s_addr == addr.sin_addr.s_addr) {
      return;
    }
  }
  if (peer_count_ < kMaxPeers) peers_[peer_count_++] = addr;
}

CanResult UdpCanTransport::Send(const CanFrame& frame) {
  if (fd_ < 0) {
    std::snprintf(error_, sizeof(error_), "udp bus: not open");
    return CanResult::kError;
  }
  std::uint8_t d[kDatagramSize] = {kMagic0, kMagic1, kVersion, frame.flags};
  PutU32(d + 4, frame.id);
  d[8] = frame.dlc > 8 ? 8 : frame.dlc;
  std::memcpy(d + 9, frame.data, 8);
  for (int i = 0; i < peer_count_; ++i) {
    const ssize_t n = ::sendto(fd_, d, sizeof(d), 0, reinterpret_cast<const sockaddr*>(&peers_[i]),
                               sizeof(peers_[i]));
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return CanResult::kWouldBlock;
      // A peer that has gone away (ECONNREFUSED from an ICMP) is like a node off the bus:
      // the frame is lost, the bus itself is fine.
      if (errno == ECONNREFUSED) continue;
      std::snprintf(error_, sizeof(error_), "udp bus: sendto failed: %s", std::strerror(errno));
      return CanResult::kError;
    }
  }
  return CanResult::kOk;
}

CanResult UdpCanTransport::Receive(CanFrame* frame) {
  if (fd_ < 0) return CanResult::kEmpty;
  for (;;) {
    std::uint8_t d[32];
    sockaddr_in from{};
    socklen_t len = sizeof(from);
    const ssize_t n = ::recvfrom(fd_, d, sizeof(d), 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return CanResult::kEmpty;
      if (errno == ECONNREFUSED || errno == EINTR) continue;
      std::snprintf(error_, sizeof(error_), "udp bus: recvfrom failed: %s", std::strerror(errno));
      return CanResult::kError;
    }
    // Only the peer (or, before there is one, a sender on 127.0.0.1) is heard.
    const bool from_peer = peer_count_ > 0 ? from.sin_addr.s_addr == peers_[0].sin_addr.s_addr &&
                                                 from.sin_port == peers_[0].sin_port
                                           : from.sin_addr.s_addr == htonl(INADDR_LOOPBACK);
    if (len != sizeof(from) || from.sin_family != AF_INET || !from_peer) {
      ++foreign_;
      continue;
    }
    if (n != kDatagramSize || d[0] != kMagic0 || d[1] != kMagic1 || d[2] != kVersion || d[8] > 8) {
      ++malformed_;
      continue;
    }
    AddPeer(from);
    CanFrame f;
    f.flags = d[3];
    f.id = GetU32(d + 4);
    f.dlc = d[8];
    std::memcpy(f.data, d + 9, 8);
    *frame = f;
    return CanResult::kOk;
  }
}

}  // namespace sqgrasp::hal
