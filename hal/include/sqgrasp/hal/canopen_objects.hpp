// The numbers CANopen puts on the wire, named once for the master (hal/canopen), the drive
// simulator (hal/sim) and the tools: object dictionary indices and sub-indices (CiA 301
// communication objects, CiA 402 drive objects), PDO mapping entries, the consumer
// heartbeat entry, EMCY codes and error register bits the simulator raises, and the SDO
// command bytes. Tests spell the numbers out instead, as an independent check of these.
// Facts from CiA 301 and CiA 402; see ../shared/docs/reference.md section 3.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sqgrasp::hal::canopen {

// ---- identifiers ----

inline constexpr int kMaxNodeId = 127;
inline constexpr std::uint32_t kCobIdMask = 0x7FF;         // 11-bit identifier
inline constexpr std::uint32_t kCobFunctionMask = 0x780;   // the function code of a COB-ID
inline constexpr std::uint32_t kCobNodeMask = 0x7F;        // the node id of a COB-ID
inline constexpr std::uint8_t kHeartbeatStateMask = 0x7F;  // bit 7 is the toggle bit

// ---- CiA 301 communication objects (0x1000-0x1FFF) ----

inline constexpr std::uint16_t kDeviceType = 0x1000;  // low 16 bits: the device profile
inline constexpr std::uint32_t kDeviceProfileMask = 0xFFFF;
inline constexpr std::uint16_t kErrorRegister = 0x1001;
inline constexpr std::uint16_t kDeviceName = 0x1008;
inline constexpr std::uint16_t kSoftwareVersion = 0x1009;
inline constexpr std::uint16_t kConsumerHeartbeatTime = 0x1016;  // sub n: node << 16 | ms
inline constexpr std::uint16_t kProducerHeartbeatTime = 0x1017;  // ms
inline constexpr std::uint16_t kIdentity = 0x1018;               // sub 1: vendor id
inline constexpr std::uint16_t kManufacturerArea = 0x2000;       // the first index after them

// Consumer heartbeat time entry (0x1016 sub n): whom to watch and how long silence may last.
constexpr std::uint32_t ConsumerHeartbeat(int node, int time_ms) {
  return (static_cast<std::uint32_t>(node) << 16) | static_cast<std::uint32_t>(time_ms);
}
constexpr int ConsumerHeartbeatNode(std::uint32_t entry) {
  return static_cast<int>((entry >> 16) & kCobNodeMask);
}
constexpr int ConsumerHeartbeatMs(std::uint32_t entry) { return static_cast<int>(entry & 0xFFFF); }

// Error register (0x1001) bits.
inline constexpr std::uint8_t kErrorGeneric = 0x01;
inline constexpr std::uint8_t kErrorCurrent = 0x02;
inline constexpr std::uint8_t kErrorCommunication = 0x10;
inline constexpr std::uint8_t kErrorDeviceProfile = 0x20;

// EMCY error codes the simulator raises (the text of every code is EmcyText's).
inline constexpr std::uint16_t kEmcyNoError = 0x0000;  // error reset
inline constexpr std::uint16_t kEmcyOverCurrent = 0x2310;
inline constexpr std::uint16_t kEmcyHeartbeat = 0x8130;
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;
inline constexpr std::uint16_t kEmcyFollowingError = 0x8611;

// ---- PDOs ----

// Communication and mapping parameters of PDO `k` (0-based: PDO number - 1).
inline constexpr std::uint16_t kRpdoCommunication = 0x1400;
inline constexpr std::uint16_t kRpdoMapping = 0x1600;
inline constexpr std::uint16_t kTpdoCommunication = 0x1800;
inline constexpr std::uint16_t kTpdoMapping = 0x1A00;
constexpr std::uint16_t RpdoCommunication(int k) {
  return static_cast<std::uint16_t>(kRpdoCommunication + k);
}
constexpr std::uint16_t RpdoMapping(int k) { return static_cast<std::uint16_t>(kRpdoMapping + k); }
constexpr std::uint16_t TpdoCommunication(int k) {
  return static_cast<std::uint16_t>(kTpdoCommunication + k);
}
constexpr std::uint16_t TpdoMapping(int k) { return static_cast<std::uint16_t>(kTpdoMapping + k); }

// Sub-indices of a communication parameter; a mapping parameter's sub 0 is its entry count.
inline constexpr std::uint8_t kPdoCount = 0;
inline constexpr std::uint8_t kPdoCobId = 1;
inline constexpr std::uint8_t kPdoTransmissionType = 2;
inline constexpr std::uint32_t kPdoDisabled = 0x80000000u;  // bit 31 of a PDO's COB-ID
inline constexpr std::uint32_t kPdoNoRtr = 0x40000000u;     // bit 30: no remote request
inline constexpr int kMaxPdoEntries = 8;
inline constexpr int kMaxPdoBits = 64;

// Transmission types: 1-240 act on every n-th SYNC; 0xFE and 0xFF are event driven.
inline constexpr std::uint32_t kMaxSyncTransmission = 240;
inline constexpr std::uint32_t kEventDrivenManufacturer = 0xFE;
inline constexpr std::uint32_t kEventDrivenProfile = 0xFF;

// A mapping entry: index << 16 | sub-index << 8 | length in bits.
constexpr std::uint32_t PdoEntry(std::uint16_t index, std::uint8_t sub, int bits) {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) |
         static_cast<std::uint32_t>(bits);
}
constexpr std::uint16_t PdoEntryIndex(std::uint32_t entry) {
  return static_cast<std::uint16_t>(entry >> 16);
}
constexpr std::uint8_t PdoEntrySub(std::uint32_t entry) {
  return static_cast<std::uint8_t>(entry >> 8);
}
constexpr int PdoEntryBits(std::uint32_t entry) { return static_cast<int>(entry & 0xFF); }

// ---- SDO command bytes (byte 0 of every SDO frame) ----

// The command specifier, bits 5-7: a client request's (ccs), a server response's (scs).
inline constexpr std::uint8_t kSdoSpecifierMask = 0xE0;
inline constexpr std::uint8_t kSdoDownloadSegment = 0x00;        // ccs 0
inline constexpr std::uint8_t kSdoInitiateDownload = 0x20;       // ccs 1
inline constexpr std::uint8_t kSdoInitiateUpload = 0x40;         // ccs 2: the upload request
inline constexpr std::uint8_t kSdoUploadSegment = 0x60;          // ccs 3
inline constexpr std::uint8_t kSdoAbort = 0x80;                  // either way: 4-byte abort code
inline constexpr std::uint8_t kSdoUploadSegmentReply = 0x00;     // scs 0
inline constexpr std::uint8_t kSdoDownloadSegmentReply = 0x20;   // scs 1
inline constexpr std::uint8_t kSdoInitiateUploadReply = 0x40;    // scs 2
inline constexpr std::uint8_t kSdoInitiateDownloadReply = 0x60;  // scs 3: the download success

// Flags of an initiate (expedited, size indicated) and of a segment (toggle, last).
inline constexpr std::uint8_t kSdoExpedited = 0x02;
inline constexpr std::uint8_t kSdoSizeIndicated = 0x01;
inline constexpr std::uint8_t kSdoToggle = 0x10;
inline constexpr std::uint8_t kSdoLastSegment = 0x01;
inline constexpr std::size_t kSdoExpeditedMax = 4;  // data bytes in an expedited transfer
inline constexpr std::size_t kSdoSegmentMax = 7;    // data bytes in a segment

// An expedited initiate with the size indicated, carrying `bytes` (1-4) of data: for a
// download 0x2F, 0x2B, 0x27, 0x23; for an upload reply 0x4F, 0x4B, 0x47, 0x43.
constexpr std::uint8_t SdoExpedited(std::uint8_t specifier, std::size_t bytes) {
  return static_cast<std::uint8_t>(specifier | ((kSdoExpeditedMax - bytes) << 2) | kSdoExpedited |
                                   kSdoSizeIndicated);
}
// The data bytes an expedited initiate with the size indicated carries.
constexpr std::size_t SdoExpeditedSize(std::uint8_t command) {
  return kSdoExpeditedMax - ((command >> 2) & 0x3);
}
// A segment (download request or upload reply) with `bytes` (0-7) of data.
constexpr std::uint8_t SdoSegment(std::uint8_t specifier, std::uint8_t toggle, std::size_t bytes,
                                  bool last) {
  return static_cast<std::uint8_t>(specifier | (toggle << 4) | ((kSdoSegmentMax - bytes) << 1) |
                                   (last ? kSdoLastSegment : 0));
}
// The data bytes a segment carries, and its toggle bit (0 or 1).
constexpr std::size_t SdoSegmentSize(std::uint8_t command) {
  return kSdoSegmentMax - ((command >> 1) & 0x7);
}
constexpr std::uint8_t SdoToggleOf(std::uint8_t command) { return (command >> 4) & 1; }

}  // namespace sqgrasp::hal::canopen

namespace sqgrasp::hal::cia402 {

// ---- CiA 402 drive objects ----

// 0x6007 abort connection option code: what a drive does when it loses the master (NMT
// stop, heartbeat loss): 0 nothing, 1 fault, 2 disable voltage, 3 quick stop.
inline constexpr std::uint16_t kAbortConnectionOption = 0x6007;
inline constexpr std::uint16_t kAbortNone = 0;
inline constexpr std::uint16_t kAbortFault = 1;
inline constexpr std::uint16_t kAbortDisableVoltage = 2;
inline constexpr std::uint16_t kAbortQuickStop = 3;
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kQuickStopOption = 0x605A;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kFollowingErrorWindow = 0x6065;
inline constexpr std::uint16_t kVelocityActual = 0x606C;
inline constexpr std::uint16_t kMaxTorque = 0x6072;
inline constexpr std::uint16_t kTorqueActual = 0x6077;
inline constexpr std::uint16_t kTargetPosition = 0x607A;
inline constexpr std::uint16_t kSoftwareLimits = 0x607D;  // sub 1 minimum, sub 2 maximum
inline constexpr std::uint16_t kProfileVelocity = 0x6081;
inline constexpr std::uint16_t kProfileAcceleration = 0x6083;
inline constexpr std::uint16_t kProfileDeceleration = 0x6084;
inline constexpr std::uint16_t kQuickStopDeceleration = 0x6085;
inline constexpr std::uint16_t kInterpolationPeriod = 0x60C2;  // sub 1 value, sub 2 exponent
inline constexpr std::uint16_t kSupportedModes = 0x6502;       // bit (mode - 1) per mode
inline constexpr std::uint16_t kDeviceProfile = 402;           // low 16 bits of 0x1000
inline constexpr std::uint32_t kDeviceTypeServo = 0x00020000;  // 0x1000 bits 16-23: servo drive

inline constexpr std::uint8_t kMinPositionLimit = 1;  // sub-indices of 0x607D
inline constexpr std::uint8_t kMaxPositionLimit = 2;
inline constexpr std::uint8_t kInterpolationValue = 1;  // sub-indices of 0x60C2
inline constexpr std::uint8_t kInterpolationExponent = 2;

}  // namespace sqgrasp::hal::cia402
