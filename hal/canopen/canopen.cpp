// CiA 301 pieces: NMT/heartbeat/EMCY frames, EMCY and abort-code texts, the SDO client.
#include "sqgrasp/hal/canopen.hpp"

#include <cstdio>
#include <cstring>

namespace sqgrasp::hal::canopen {
namespace {

struct CodeText {
  std::uint32_t code;
  const char* text;
};

constexpr CodeText kAbortTexts[] = {
    {0x05030000, "toggle bit not alternated"},
    {0x05040000, "SDO protocol timed out"},
    {0x05040001, "client/server command specifier not valid or unknown"},
    {0x05040005, "out of memory"},
    {0x06010000, "unsupported access to an object"},
    {0x06010001, "attempt to read a write-only object"},
    {0x06010002, "attempt to write a read-only object"},
    {0x06020000, "object does not exist in the object dictionary"},
    {0x06040041, "object cannot be mapped to the PDO"},
    {0x06040042, "number and length of mapped objects exceed the PDO length"},
    {0x06040043, "general parameter incompatibility"},
    {0x06060000, "access failed due to a hardware error"},
    {0x06070010, "data type does not match, length of service parameter does not match"},
    {0x06090011, "sub-index does not exist"},
    {0x06090030, "value range of parameter exceeded"},
    {0x06090031, "value of parameter written too high"},
    {0x06090032, "value of parameter written too low"},
    {0x08000000, "general error"},
    {0x08000020, "data cannot be transferred or stored to the application"},
    {0x08000021, "data cannot be transferred because of local control"},
    {0x08000022, "data cannot be transferred because of the present device state"},
};

// CiA 301 / CiA 402 emergency error codes: exact codes first, then classes.
constexpr CodeText kEmcyTexts[] = {
    {0x0000, "error reset or no error"},
    {0x1000, "generic error"},
    {0x2310, "over-current (continuous)"},
    {0x2311, "over-current (device internal)"},
    {0x2320, "short circuit at outputs"},
    {0x3210, "DC link over-voltage"},
    {0x3220, "DC link under-voltage"},
    {0x4210, "excess temperature of the device"},
    {0x4310, "excess temperature of the drive"},
    {0x5530, "data storage (non-volatile memory) error"},
    {0x7121, "motor blocked"},
    {0x7305, "incremental position sensor 1 fault"},
    {0x8110, "CAN overrun (objects lost)"},
    {0x8120, "CAN in error passive mode"},
    {0x8130, "life guard or heartbeat error"},
    {0x8140, "recovered from bus off"},
    {0x8210, "PDO not processed due to length error"},
    {0x8611, "following error"},
    {0x8612, "reference limit"},
};

constexpr CodeText kEmcyClasses[] = {
    {0x10, "generic error"},
    {0x20, "current"},
    {0x21, "current, device input side"},
    {0x22, "current inside the device"},
    {0x23, "current, device output side"},
    {0x30, "voltage"},
    {0x40, "temperature"},
    {0x50, "device hardware"},
    {0x60, "device software"},
    {0x70, "additional modules"},
    {0x80, "monitoring"},
    {0x81, "communication"},
    {0x86, "control"},
    {0x90, "external error"},
    {0xF0, "additional functions"},
    {0xFF, "device specific"},
};

void PutIndex(std::uint8_t* b, std::uint16_t index, std::uint8_t sub) {
  PutU16(b + 1, index);
  b[3] = sub;
}

}  // namespace

const char* NmtStateName(std::uint8_t state) {
  switch (state) {
    case kNmtBootUp:
      return "boot_up";
    case kNmtStopped:
      return "stopped";
    case kNmtOperational:
      return "operational";
    case kNmtPreOp:
      return "pre_operational";
    default:
      return "unknown";
  }
}

const char* SdoAbortText(std::uint32_t code) {
  for (const CodeText& c : kAbortTexts) {
    if (c.code == code) return c.text;
  }
  return "unknown abort code";
}

bool DecodeEmcy(const CanFrame& frame, Emcy* out) {
  if (frame.dlc < 3) return false;
  out->code = GetU16(frame.data);
  out->error_register = frame.data[2];
  std::memcpy(out->manufacturer, frame.data + 3, 5);
  return true;
}

const char* EmcyText(std::uint16_t code) {
  for (const CodeText& c : kEmcyTexts) {
    if (c.code == code) return c.text;
  }
  const std::uint32_t high = code >> 8;
  for (const CodeText& c : kEmcyClasses) {
    if (c.code == high) return c.text;
  }
  const std::uint32_t top = (code >> 12) << 4;
  for (const CodeText& c : kEmcyClasses) {
    if (c.code == top) return c.text;
  }
  return "unknown error";
}

CanFrame MakeNmt(NmtCommand command, int node) {
  CanFrame f;
  f.id = kNmt;
  f.dlc = 2;
  f.data[0] = command;
  f.data[1] = static_cast<std::uint8_t>(node);
  return f;
}

CanFrame MakeHeartbeat(int node, std::uint8_t state) {
  CanFrame f;
  f.id = kHeartbeat + static_cast<std::uint32_t>(node);
  f.dlc = 1;
  f.data[0] = state;
  return f;
}

CanFrame MakeSync() {
  CanFrame f;
  f.id = kSync;
  f.dlc = 0;
  return f;
}

CanFrame MakeEmcy(int node, std::uint16_t code, std::uint8_t error_register) {
  CanFrame f;
  f.id = kEmcy + static_cast<std::uint32_t>(node);
  f.dlc = 8;
  PutU16(f.data, code);
  f.data[2] = error_register;
  return f;
}

// ---- SDO client ----

CanFrame SdoClient::Request(const std::uint8_t bytes[8]) const {
  CanFrame f;
  f.id = kSdoRx + static_cast<std::uint32_t>(node_);
  f.dlc = 8;
  std::memcpy(f.data, bytes, 8);
  return f;
}

bool SdoClient::Send(const std::uint8_t bytes[8]) {
  const CanResult r = bus_->Send(Request(bytes));
  if (r != CanResult::kOk) {
    Fail(kAbortGeneral, ToString(r), false);
    std::snprintf(error_, sizeof(error_), "node %d: SDO %s 0x%04X:%02X: cannot send (%s%s%s)",
                  node_, upload_ ? "upload" : "download", index_, sub_, ToString(r),
                  bus_->last_error()[0] ? ": " : "", bus_->last_error());
    return false;
  }
  return true;
}

void SdoClient::Fail(std::uint32_t abort_code, const char* why, bool send_abort) {
  if (send_abort) {
    std::uint8_t b[8] = {kSdoAbort};
    PutIndex(b, index_, sub_);
    PutU32(b + 4, abort_code);
    (void)bus_->Send(Request(b));
  }
  abort_code_ = abort_code;
  state_ = State::kFailed;
  phase_ = Phase::kNone;
  std::snprintf(error_, sizeof(error_), "node %d: SDO %s 0x%04X:%02X %s", node_,
                upload_ ? "upload" : "download", index_, sub_, why);
}

void SdoClient::Begin(bool upload, std::uint16_t index, std::uint8_t sub, std::int64_t now_us,
                      std::int64_t timeout_us) {
  upload_ = upload;
  index_ = index;
  sub_ = sub;
  offset_ = 0;
  toggle_ = 0;
  abort_code_ = 0;
  error_[0] = '\0';
  timeout_us_ = timeout_us;
  deadline_us_ = now_us + timeout_us;
  state_ = State::kBusy;
}

void SdoClient::Complete() {
  state_ = State::kDone;
  phase_ = Phase::kNone;
}

bool SdoClient::Toggled(std::uint8_t command) {
  if (SdoToggleOf(command) != toggle_) {
    Fail(kAbortToggle, "failed: toggle bit not alternated", true);
    return false;
  }
  toggle_ ^= 1;
  return true;
}

void SdoClient::FailTooLong() {
  Fail(kAbortLength, "failed: object longer than the client's buffer", true);
}

Status SdoClient::StartDownload(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                                std::size_t size, std::int64_t now_us, std::int64_t timeout_us) {
  if (busy()) return Status::Error(StatusCode::kInvalidArgument, "node %d: SDO busy", node_);
  if (size == 0 || size > kMaxData) {
    return Status::Error(StatusCode::kInvalidArgument, "node %d: SDO download of %zu bytes", node_,
                         size);
  }
  Begin(false, index, sub, now_us, timeout_us);
  std::memcpy(data_, data, size);
  size_ = size;
  std::uint8_t b[8] = {};
  PutIndex(b, index, sub);
  if (size <= kSdoExpeditedMax) {
    b[0] = SdoExpedited(kSdoInitiateDownload, size);
    std::memcpy(b + 4, data, size);
  } else {
    b[0] = kSdoInitiateDownload | kSdoSizeIndicated;
    PutU32(b + 4, static_cast<std::uint32_t>(size));
  }
  phase_ = Phase::kDownloadInit;
  if (!Send(b)) return Status::Error(StatusCode::kFault, "%s", error_);
  return Status::Ok();
}

Status SdoClient::StartUpload(std::uint16_t index, std::uint8_t sub, std::int64_t now_us,
                              std::int64_t timeout_us) {
  if (busy()) return Status::Error(StatusCode::kInvalidArgument, "node %d: SDO busy", node_);
  Begin(true, index, sub, now_us, timeout_us);
  size_ = 0;
  std::uint8_t b[8] = {kSdoInitiateUpload};
  PutIndex(b, index, sub);
  phase_ = Phase::kUploadInit;
  if (!Send(b)) return Status::Error(StatusCode::kFault, "%s", error_);
  return Status::Ok();
}

void SdoClient::SendSegment() {
  const std::size_t left = size_ - offset_;
  const std::size_t n = left > kSdoSegmentMax ? kSdoSegmentMax : left;
  const bool last = offset_ + n == size_;
  std::uint8_t b[8] = {SdoSegment(kSdoDownloadSegment, toggle_, n, last)};
  std::memcpy(b + 1, data_ + offset_, n);
  offset_ += n;
  phase_ = Phase::kDownloadSegment;
  (void)Send(b);
}

void SdoClient::RequestUploadSegment() {
  std::uint8_t b[8] = {static_cast<std::uint8_t>(kSdoUploadSegment | (toggle_ ? kSdoToggle : 0))};
  phase_ = Phase::kUploadSegment;
  (void)Send(b);
}

void SdoClient::OnFrame(const CanFrame& frame, std::int64_t now_us) {
  if (state_ != State::kBusy || frame.dlc < 8) return;
  const std::uint8_t* b = frame.data;
  const std::uint8_t scs = b[0] & kSdoSpecifierMask;
  const bool same_object = GetU16(b + 1) == index_ && b[3] == sub_;
  if (scs == kSdoAbort) {
    if (!same_object) return;
    const std::uint32_t code = GetU32(b + 4);
    char why[120];
    std::snprintf(why, sizeof(why), "aborted by the node: 0x%08X %s", code, SdoAbortText(code));
    Fail(code, why, false);
    return;
  }
  deadline_us_ = now_us + timeout_us_;
  switch (phase_) {
    case Phase::kDownloadInit:
      if (scs != kSdoInitiateDownloadReply || !same_object) return;
      if (size_ <= kSdoExpeditedMax) {
        Complete();
      } else {
        SendSegment();
      }
      return;
    case Phase::kDownloadSegment:
      if (scs != kSdoDownloadSegmentReply) return;
      if (!Toggled(b[0])) return;
      if (offset_ == size_) {
        Complete();
      } else {
        SendSegment();
      }
      return;
    case Phase::kUploadInit: {
      if (scs != kSdoInitiateUploadReply || !same_object) return;
      const bool expedited = (b[0] & kSdoExpedited) != 0;
      const bool size_indicated = (b[0] & kSdoSizeIndicated) != 0;
      if (expedited) {
        size_ = size_indicated ? SdoExpeditedSize(b[0]) : kSdoExpeditedMax;
        std::memcpy(data_, b + 4, size_);
        Complete();
        return;
      }
      const std::uint32_t total = size_indicated ? GetU32(b + 4) : kMaxData;
      if (total > kMaxData) {
        FailTooLong();
        return;
      }
      offset_ = 0;
      size_ = 0;
      RequestUploadSegment();
      return;
    }
    case Phase::kUploadSegment: {
      if (scs != kSdoUploadSegmentReply) return;
      if (!Toggled(b[0])) return;
      const std::size_t n = SdoSegmentSize(b[0]);
      if (size_ + n > kMaxData) {
        FailTooLong();
        return;
      }
      std::memcpy(data_ + size_, b + 1, n);
      size_ += n;
      if (b[0] & kSdoLastSegment) {
        Complete();
      } else {
        RequestUploadSegment();
      }
      return;
    }
    case Phase::kNone:
      return;
  }
}

void SdoClient::Update(std::int64_t now_us) {
  if (state_ != State::kBusy || now_us < deadline_us_) return;
  char why[80];
  std::snprintf(why, sizeof(why), "timed out: no reply within %lld ms",
                static_cast<long long>(timeout_us_ / 1000));
  Fail(kAbortTimeout, why, true);
}

void SdoClient::Cancel() {
  if (state_ == State::kBusy) Fail(kAbortGeneral, "cancelled", true);
  state_ = State::kIdle;
  phase_ = Phase::kNone;
}

std::uint32_t SdoClient::value_u32() const {
  std::uint8_t b[4] = {};
  std::memcpy(b, data_, size_ < 4 ? size_ : 4);
  return GetU32(b);
}

}  // namespace sqgrasp::hal::canopen
