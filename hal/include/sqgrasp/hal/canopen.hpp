// CANopen (CiA 301) protocol pieces used by the master and the simulator: COB-IDs, NMT,
// heartbeat, EMCY decoding, SDO abort codes, and an SDO client that runs one expedited or
// segmented transfer at a time, driven by frames and a clock (no thread, no blocking).
// Facts from CiA 301; see ../shared/docs/reference.md section 3.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/canopen_objects.hpp"

namespace sqgrasp::hal::canopen {

// COB-ID function codes (add the node id).
inline constexpr std::uint32_t kNmt = 0x000;
inline constexpr std::uint32_t kSync = 0x080;
inline constexpr std::uint32_t kEmcy = 0x080;
inline constexpr std::uint32_t kTpdo[4] = {0x180, 0x280, 0x380, 0x480};
inline constexpr std::uint32_t kRpdo[4] = {0x200, 0x300, 0x400, 0x500};
inline constexpr std::uint32_t kSdoTx = 0x580;  // server -> client
inline constexpr std::uint32_t kSdoRx = 0x600;  // client -> server
inline constexpr std::uint32_t kHeartbeat = 0x700;

enum NmtCommand : std::uint8_t {
  kNmtStart = 0x01,
  kNmtStop = 0x02,
  kNmtPreOperational = 0x80,
  kNmtResetNode = 0x81,
  kNmtResetCommunication = 0x82,
};

enum NmtState : std::uint8_t {
  kNmtBootUp = 0x00,
  kNmtStopped = 0x04,
  kNmtOperational = 0x05,
  kNmtPreOp = 0x7F,
};
const char* NmtStateName(std::uint8_t state);

// SDO abort codes used here.
inline constexpr std::uint32_t kAbortToggle = 0x05030000;
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommand = 0x05040001;
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042;
inline constexpr std::uint32_t kAbortLength = 0x06070010;
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortRange = 0x06090030;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;
const char* SdoAbortText(std::uint32_t code);

struct Emcy {
  std::uint16_t code{0};
  std::uint8_t error_register{0};
  std::uint8_t manufacturer[5]{};
};
// False when the frame is too short to be an EMCY.
bool DecodeEmcy(const CanFrame& frame, Emcy* out);
// "over-current" for 0x2310, falling back to the code's class ("current, device output
// side"); never null.
const char* EmcyText(std::uint16_t code);

CanFrame MakeNmt(NmtCommand command, int node);  // node 0 = all nodes
CanFrame MakeHeartbeat(int node, std::uint8_t state);
CanFrame MakeSync();
CanFrame MakeEmcy(int node, std::uint16_t code, std::uint8_t error_register);

// Runs one SDO transfer with one server at a time. The caller routes frames with id
// 0x580 + node to OnFrame and calls Update for the timeout, which applies to each
// request/response exchange (so a long segmented transfer is not cut short). On a timeout
// or an abort from the server, the transfer fails with a readable reason; a timeout also
// sends an abort (0x05040000) so the server drops the transfer.
class SdoClient {
 public:
  static constexpr std::size_t kMaxData = 64;
  enum class State { kIdle, kBusy, kDone, kFailed };

  SdoClient() = default;
  void Bind(CanTransport* bus, int node) {
    bus_ = bus;
    node_ = node;
  }

  // Writes `size` bytes (1..kMaxData): expedited up to 4, segmented above.
  Status StartDownload(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                       std::size_t size, std::int64_t now_us, std::int64_t timeout_us);
  // Reads up to kMaxData bytes.
  Status StartUpload(std::uint16_t index, std::uint8_t sub, std::int64_t now_us,
                     std::int64_t timeout_us);
  void OnFrame(const CanFrame& frame, std::int64_t now_us);
  void Update(std::int64_t now_us);
  // Back to kIdle, abandoning a transfer (the server is sent an abort if one was busy).
  void Cancel();

  State state() const { return state_; }
  bool busy() const { return state_ == State::kBusy; }
  // After an upload: the bytes read.
  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }
  std::uint32_t value_u32() const;
  // 0 unless the transfer failed with an abort (from either side).
  std::uint32_t abort_code() const { return abort_code_; }
  // Why it failed ("node 3: SDO upload 0x1000:00 aborted: 0x06020000 object does not
  // exist"); empty while ok.
  const char* error() const { return error_; }

 private:
  enum class Phase { kNone, kDownloadInit, kDownloadSegment, kUploadInit, kUploadSegment };
  // Starts a transfer's bookkeeping (everything but the data).
  void Begin(bool upload, std::uint16_t index, std::uint8_t sub, std::int64_t now_us,
             std::int64_t timeout_us);
  CanFrame Request(const std::uint8_t bytes[8]) const;
  bool Send(const std::uint8_t bytes[8]);
  void SendSegment();
  void RequestUploadSegment();
  void Fail(std::uint32_t abort_code, const char* why, bool send_abort);
  void Complete();
  // A segment reply's toggle bit: flips ours and true when it alternated, else fails.
  bool Toggled(std::uint8_t command);
  void FailTooLong();

  CanTransport* bus_{nullptr};
  int node_{0};
  State state_{State::kIdle};
  Phase phase_{Phase::kNone};
  bool upload_{false};
  std::uint16_t index_{0};
  std::uint8_t sub_{0};
  std::uint8_t data_[kMaxData]{};
  std::size_t size_{0};
  std::size_t offset_{0};
  std::uint8_t toggle_{0};
  std::int64_t timeout_us_{0};
  std::int64_t deadline_us_{0};
  std::uint32_t abort_code_{0};
  char error_[160]{};
};

}  // namespace sqgrasp::hal::canopen
