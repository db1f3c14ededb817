// SocketCAN: a raw CAN socket bound to one interface (can0, vcan0), non-blocking, with
// receive filters and error frames. The only code in sqgrasp that includes <linux/can.h>
// (in the .cpp; this header stays free of it).
//
// Error frames arrive as CanFrame with kError set and CanErrorClass bits in the id;
// bus-off makes Send return kBusOff until the controller reports a restart. A kernel
// without CAN support (socket(PF_CAN) fails with EAFNOSUPPORT) is reported in one line
// that names the interface and says so.
#pragma once

#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/can.hpp"

namespace sqgrasp::hal {

struct CanFilter {
  std::uint32_t id{0};
  std::uint32_t mask{0};  // 0 accepts everything
};

class SocketCanTransport final : public CanTransport {
 public:
  static constexpr int kMaxFilters = 16;

  SocketCanTransport() = default;
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  // Opens and binds `interface`; with `filter_count` > 0 only matching frames (plus error
  // frames) are received.
  Status Open(const char* interface, const CanFilter* filters = nullptr, int filter_count = 0);
  void Close();

  CanResult Send(const CanFrame& frame) override;
  CanResult Receive(CanFrame* frame) override;
  const char* last_error() const override { return error_; }
  const char* name() const override { return interface_; }

  bool bus_off() const { return bus_off_; }
  bool error_passive() const { return error_passive_; }
  int fd() const { return fd_; }

 private:
  int fd_{-1};
  bool bus_off_{false};
  bool error_passive_{false};
  char interface_[32]{};
  char error_[200]{};
};

}  // namespace sqgrasp::hal
