// candump log format writer and reader (see frame_log.hpp).
#include "sqgrasp/hal/frame_log.hpp"

#include <cerrno>
#include <cinttypes>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace sqgrasp::hal {
namespace {

constexpr std::uint32_t kSocketCanErrorFlag = 0x20000000u;

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

const char* ToString(CanResult r) {
  switch (r) {
    case CanResult::kOk:
      return "ok";
    case CanResult::kEmpty:
      return "empty";
    case CanResult::kWouldBlock:
      return "would_block";
    case CanResult::kBusOff:
      return "bus_off";
    case CanResult::kError:
      return "error";
  }
  return "unknown";
}

std::int64_t WallClockMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

int FormatCandumpLine(const CanFrame& frame, std::int64_t time_us, const char* iface, char* out,
                      std::size_t capacity) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  int n = std::snprintf(out, capacity, "(%" PRId64 ".%06" PRId64 ") %s ", time_us / 1000000,
                        time_us % 1000000, iface);
  if (n < 0 || static_cast<std::size_t>(n) + 30 > capacity) return n;
  if (frame.is_error()) {
    n += std::snprintf(out + n, capacity - n, "%08" PRIX32 "#", frame.id | kSocketCanErrorFlag);
  } else if (frame.flags & CanFrame::kExtended) {
    n += std::snprintf(out + n, capacity - n, "%08" PRIX32 "#", frame.id & 0x1FFFFFFFu);
  } else {
    n += std::snprintf(out + n, capacity - n, "%03" PRIX32 "#", frame.id & 0x7FFu);
  }
  if (frame.flags & CanFrame::kRemote) {
    out[n++] = 'R';
  } else {
    const int len = frame.dlc > 8 ? 8 : frame.dlc;
    for (int i = 0; i < len; ++i) {
      out[n++] = kHex[frame.data[i] >> 4];
      out[n++] = kHex[frame.data[i] & 0xF];
    }
  }
  out[n] = '\0';
  return n;
}

bool ParseCandumpLine(const char* line, CanFrame* frame, std::int64_t* time_us) {
  long long sec = 0;
  long long usec = 0;
  int consumed = 0;
  if (std::sscanf(line, " (%lld.%6lld) %*s %n", &sec, &usec, &consumed) != 2 || consumed == 0) {
    return false;
  }
  const char* p = line + consumed;
  const char* hash = std::strchr(p, '#');
  if (hash == nullptr) return false;
  const int id_digits = static_cast<int>(hash - p);
  if (id_digits != 3 && id_digits != 8) return false;
  std::uint32_t id = 0;
  for (const char* q = p; q < hash; ++q) {
    const int v = HexValue(*q);
    if (v < 0) return false;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame f;
  if (id_digits == 8) {
    if (id & kSocketCanErrorFlag) {
      f.flags = CanFrame::kError;
      id &= ~kSocketCanErrorFlag;
    } else {
      f.flags = CanFrame::kExtended;
    }
  }
  f.id = id;
  const char* d = hash + 1;
  if (*d == 'R') {
    f.flags |= CanFrame::kRemote;
  } else {
    int len = 0;
    while (HexValue(d[0]) >= 0 && HexValue(d[1]) >= 0) {
      if (len == 8) return false;
      f.data[len++] = static_cast<std::uint8_t>(HexValue(d[0]) * 16 + HexValue(d[1]));
      d += 2;
    }
    f.dlc = static_cast<std::uint8_t>(len);
  }
  *frame = f;
  if (time_us != nullptr) *time_us = sec * 1000000 + usec;
  return true;
}

FrameLogTransport::FrameLogTransport(CanTransport* inner, const std::string& path, Clock clock)
    : inner_(inner), clock_(clock), path_(path) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    std::snprintf(error_, sizeof(error_), "frame log %s: cannot create (%s)", path.c_str(),
                  std::strerror(errno));
    return;
  }
  std::setvbuf(file_, buffer_, _IOLBF, sizeof(buffer_));
}

FrameLogTransport::~FrameLogTransport() {
  if (file_ != nullptr) std::fclose(file_);
}

void FrameLogTransport::Log(const CanFrame& frame) {
  if (file_ == nullptr) return;
  char line[96];
  const int n = FormatCandumpLine(frame, clock_(), inner_->name(), line, sizeof(line) - 1);
  if (n <= 0) return;
  line[n] = '\n';
  errno = 0;
  const std::size_t written = std::fwrite(line, 1, static_cast<std::size_t>(n) + 1, file_);
  if (written != static_cast<std::size_t>(n) + 1 || std::ferror(file_)) {
    write_failed_ = true;
    std::snprintf(error_, sizeof(error_), "frame log %s: write failed (%s)", path_.c_str(),
                  errno != 0 ? std::strerror(errno) : "short write");
    return;
  }
  ++lines_;
}

CanResult FrameLogTransport::Send(const CanFrame& frame) {
  const CanResult r = inner_->Send(frame);
  if (r == CanResult::kOk && !write_failed_) Log(frame);
  return write_failed_ ? CanResult::kError : r;
}

CanResult FrameLogTransport::Receive(CanFrame* frame) {
  if (write_failed_) return CanResult::kError;
  const CanResult r = inner_->Receive(frame);
  if (r == CanResult::kOk) Log(*frame);
  return r;
}

const char* FrameLogTransport::last_error() const {
  return error_[0] != '\0' ? error_ : inner_->last_error();
}

}  // namespace sqgrasp::hal
