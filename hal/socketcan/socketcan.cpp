// SocketCAN raw socket backend (see socketcan.hpp).
#include "socketcan/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace sqgrasp::hal {

SocketCanTransport::~SocketCanTransport() { Close(); }

void SocketCanTransport::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Status SocketCanTransport::Open(const char* interface, const CanFilter* filters, int filter_count) {
  Close();
  std::snprintf(interface_, sizeof(interface_), "%s", interface);
  if (std::strlen(interface) >= IFNAMSIZ) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "socketcan %s: interface name longer than %d characters", interface,
                         IFNAMSIZ - 1);
  }
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      return Status::Error(StatusCode::kFault,
                           "socketcan %s: the kernel has no CAN support (socket(PF_CAN) failed: "
                           "EAFNOSUPPORT); load the can and can_raw modules or use transport: udp",
                           interface);
    }
    return Status::Error(StatusCode::kFault, "socketcan %s: socket(PF_CAN) failed: %s", interface,
                         std::strerror(err));
  }
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, IFNAMSIZ, "%s", interface);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) {
    const int err = errno;
    Close();
    return Status::Error(StatusCode::kFault,
                         "socketcan %s: no such CAN interface (%s); bring it up with "
                         "`ip link set %s type can bitrate 1000000 && ip link set %s up`",
                         interface, std::strerror(err), interface, interface);
  }
  if (filter_count > 0) {
    can_filter f[kMaxFilters];
    const int n = filter_count > kMaxFilters ? kMaxFilters : filter_count;
    for (int i = 0; i < n; ++i) {
      f[i].can_id = filters[i].id;
      f[i].can_mask = filters[i].mask;
    }
    ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, f, static_cast<socklen_t>(n * sizeof(f[0])));
  }
  const can_err_mask_t err_mask =
      CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
  ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask));
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    Close();
    return Status::Error(StatusCode::kFault, "socketcan %s: bind failed: %s", interface,
                         std::strerror(err));
  }
  bus_off_ = false;
  error_passive_ = false;
  return Status::Ok();
}

CanResult SocketCanTransport::Send(const CanFrame& frame) {
  if (fd_ < 0) {
    std::snprintf(error_, sizeof(error_), "socketcan %s: not open", interface_);
    return CanResult::kError;
  }
  if (bus_off_) return CanResult::kBusOff;
  can_frame f{};
  f.can_id = frame.id & ((frame.flags & CanFrame::kExtended) ? CAN_EFF_MASK : CAN_SFF_MASK);
  if (frame.flags & CanFrame::kExtended) f.can_id |= CAN_EFF_FLAG;
  if (frame.flags & CanFrame::kRemote) f.can_id |= CAN_RTR_FLAG;
  f.can_dlc = frame.dlc > 8 ? 8 : frame.dlc;
  std::memcpy(f.data, frame.data, 8);
  const ssize_t n = ::write(fd_, &f, sizeof(f));
  if (n == static_cast<ssize_t>(sizeof(f))) return CanResult::kOk;
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    return CanResult::kWouldBlock;
  }
  std::snprintf(error_, sizeof(error_), "socketcan %s: write failed: %s", interface_,
                n < 0 ? std::strerror(errno) : "short write");
  return CanResult::kError;
}

CanResult SocketCanTransport::Receive(CanFrame* frame) {
  if (fd_ < 0) return CanResult::kEmpty;
  can_frame f{};
  const ssize_t n = ::read(fd_, &f, sizeof(f));
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return CanResult::kEmpty;
    std::snprintf(error_, sizeof(error_), "socketcan %s: read failed: %s", interface_,
                  std::strerror(errno));
    return CanResult::kError;
  }
  if (n != static_cast<ssize_t>(sizeof(f))) return CanResult::kEmpty;
  CanFrame out;
  out.dlc = f.can_dlc > 8 ? 8 : f.can_dlc;
  std::memcpy(out.data, f.data, 8);
  if (f.can_id & CAN_ERR_FLAG) {
    std::uint32_t cls = 0;
    if (f.can_id & CAN_ERR_TX_TIMEOUT) cls |= kCanErrorTxTimeout;
    if (f.can_id & CAN_ERR_BUSOFF) cls |= kCanErrorBusOff;
    if (f.can_id & CAN_ERR_BUSERROR) cls |= kCanErrorBus;
    if (f.can_id & CAN_ERR_RESTARTED) cls |= kCanErrorRestarted;
    if (f.can_id & CAN_ERR_CRTL) {
      if (f.data[1] & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) cls |= kCanErrorPassive;
      if (f.data[1] & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) cls |= kCanErrorWarning;
    }
    if (cls & kCanErrorBusOff) bus_off_ = true;
    if (cls & kCanErrorRestarted) bus_off_ = false;
    error_passive_ = (cls & kCanErrorPassive) != 0;
    out.id = cls;
    out.flags = CanFrame::kError;
  } else {
    out.flags = (f.can_id & CAN_EFF_FLAG) ? CanFrame::kExtended : 0;
    if (f.can_id & CAN_RTR_FLAG) out.flags |= CanFrame::kRemote;
    out.id = f.can_id & ((f.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
  }
  *frame = out;
  return CanResult::kOk;
}

}  // namespace sqgrasp::hal
