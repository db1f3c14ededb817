// A transport decorator that logs every frame in candump's log format, so that the
// can-utils tools (canplayer, log2asc, cansniffer -L) and people read sqgrasp's traffic:
//
//   (1702380000.123456) can0 601#4000100000000000
//
// Standard identifiers are 3 hex digits, extended ones 8, remote frames end in "R", error
// frames carry SocketCAN's error flag (0x20000000) and their class bits in the id. Lines
// are formatted into a fixed buffer and written through a line-buffered FILE opened at
// construction, so logging allocates nothing per frame. A log that cannot be written (a
// full disk, /dev/full) is not lost silently: from the failed write on, every Send and
// Receive returns kError with last_error() saying so (the frame itself still goes out), so
// that the master stops the arm and reports the log's failure.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "sqgrasp/hal/can.hpp"

namespace sqgrasp::hal {

// Microseconds since the Unix epoch (candump's clock).
std::int64_t WallClockMicros();

// One log line for `frame` at `time_us` into `out` (at least 64 bytes), without newline.
// Returns the number of characters written.
int FormatCandumpLine(const CanFrame& frame, std::int64_t time_us, const char* iface, char* out,
                      std::size_t capacity);
// Parses one candump log line; false when it is not one.
bool ParseCandumpLine(const char* line, CanFrame* frame, std::int64_t* time_us);

class FrameLogTransport final : public CanTransport {
 public:
  using Clock = std::int64_t (*)();
  // `inner` must outlive this object. The file is created (truncated) here; ok() tells
  // whether that worked and last_error() why not.
  FrameLogTransport(CanTransport* inner, const std::string& path, Clock clock = &WallClockMicros);
  ~FrameLogTransport() override;
  FrameLogTransport(const FrameLogTransport&) = delete;
  FrameLogTransport& operator=(const FrameLogTransport&) = delete;

  bool ok() const { return file_ != nullptr; }
  CanResult Send(const CanFrame& frame) override;
  CanResult Receive(CanFrame* frame) override;
  const char* last_error() const override;
  const char* name() const override { return inner_->name(); }
  std::uint64_t lines() const { return lines_; }

 private:
  void Log(const CanFrame& frame);

  CanTransport* inner_;
  Clock clock_;
  std::FILE* file_{nullptr};
  char buffer_[4096]{};
  char error_[160]{};
  std::uint64_t lines_{0};
  bool write_failed_{false};
  std::string path_;
};

}  // namespace sqgrasp::hal
