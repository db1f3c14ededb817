// The CAN frame and the transport interface every backend implements.
//
// In the manner of ArduPilot's AP_HAL: a frame is a plain struct with a fixed data array,
// a transport is a small abstract class whose calls never block, never throw and return a
// code. Backends are sibling folders (socketcan/, udp/, inproc/); nothing above this
// header knows which one carries the frames. Only hal/socketcan includes <linux/can.h>.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

namespace sqgrasp::hal {

struct CanFrame {
  static constexpr std::uint8_t kExtended = 1u << 0;  // 29-bit identifier
  static constexpr std::uint8_t kRemote = 1u << 1;    // remote transmission request
  static constexpr std::uint8_t kError = 1u << 2;     // error frame: id holds CanErrorClass bits

  std::uint32_t id{0};
  std::uint8_t dlc{0};
  std::uint8_t data[8]{};
  std::uint8_t flags{0};

  bool is_error() const { return (flags & kError) != 0; }
};

// Bits carried in CanFrame::id of an error frame (a subset of SocketCAN's error classes).
enum CanErrorClass : std::uint32_t {
  kCanErrorTxTimeout = 1u << 0,
  kCanErrorBusOff = 1u << 1,
  kCanErrorPassive = 1u << 2,    // controller reached error passive (TEC or REC >= 128)
  kCanErrorWarning = 1u << 3,    // controller reached the warning level (>= 96)
  kCanErrorBus = 1u << 4,        // protocol violation on the bus
  kCanErrorRestarted = 1u << 5,  // controller restarted after bus-off
};

enum class CanResult {
  kOk = 0,
  kEmpty,       // Receive: nothing waiting
  kWouldBlock,  // Send: the transmit queue is full; try on the next cycle
  kBusOff,      // the controller is bus-off; nothing is sent until it restarts
  kError,       // any other failure; last_error() says what
};

const char* ToString(CanResult r);

// A bidirectional CAN endpoint. Send/Receive are non-blocking and allocation-free.
class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual CanResult Send(const CanFrame& frame) = 0;
  // Takes the oldest waiting frame into `frame`; kEmpty when there is none.
  virtual CanResult Receive(CanFrame* frame) = 0;
  // A readable line for the last failure ("" when none).
  virtual const char* last_error() const = 0;
  // The interface name used in frame logs ("can0", "udp", "inproc").
  virtual const char* name() const = 0;
};

// A fixed-capacity FIFO: storage is allocated once at construction; Push returns false
// when full (the caller decides whether to drop or retry), Pop false when empty.
template <typename T>
class Ring {
 public:
  explicit Ring(std::size_t capacity)
      : storage_(new T[capacity > 0 ? capacity : 1]), capacity_(capacity > 0 ? capacity : 1) {}

  bool Push(const T& v) {
    if (size_ == capacity_) return false;
    storage_[(head_ + size_) % capacity_] = v;
    ++size_;
    return true;
  }
  bool Pop(T* v) {
    if (size_ == 0) return false;
    *v = storage_[head_];
    head_ = (head_ + 1) % capacity_;
    --size_;
    return true;
  }
  const T& operator[](std::size_t i) const { return storage_[(head_ + i) % capacity_]; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  bool empty() const { return size_ == 0; }
  void Clear() { head_ = size_ = 0; }

 private:
  std::unique_ptr<T[]> storage_;
  std::size_t capacity_{0};
  std::size_t head_{0};
  std::size_t size_{0};
};

// Little-endian packing, as CANopen uses for every multi-byte value.
inline void PutU16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void PutU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t GetU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t GetU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace sqgrasp::hal
