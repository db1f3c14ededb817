// CiA 402 (drives and motion control) facts shared by the master and the simulator: the
// power state machine decoded from the statusword, the controlword commands, the object
// indices and the modes of operation. See ../shared/docs/reference.md section 3.
#pragma once

#include <cstdint>

namespace sqgrasp::hal::cia402 {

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
inline constexpr std::uint16_t kSoftwareLimits = 0x607D;
inline constexpr std::uint16_t kProfileVelocity = 0x6081;
inline constexpr std::uint16_t kProfileAcceleration = 0x6083;
inline constexpr std::uint16_t kProfileDeceleration = 0x6084;
inline constexpr std::uint16_t kQuickStopDeceleration = 0x6085;
inline constexpr std::uint16_t kInterpolationPeriod = 0x60C2;
inline constexpr std::uint16_t kSupportedModes = 0x6502;
inline constexpr std::uint16_t kDeviceProfile = 402;  // low 16 bits of 0x1000

inline constexpr std::int8_t kModeProfilePosition = 1;
inline constexpr std::int8_t kModeCyclicPosition = 8;

enum class State {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
const char* ToString(State s);
State DecodeStatusword(std::uint16_t statusword);
// The statusword bits 0-6 the simulator reports for a state (bit 4, voltage enabled,
// is set in the powered states as real drives do).
std::uint16_t StatuswordFor(State s);

// Controlword commands (bits 0-3 and 7).
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;
// Profile position bits.
inline constexpr std::uint16_t kCwNewSetPoint = 1u << 4;
inline constexpr std::uint16_t kCwChangeImmediately = 1u << 5;
inline constexpr std::uint16_t kCwRelative = 1u << 6;

// Statusword bits beyond the state.
inline constexpr std::uint16_t kSwRemote = 1u << 9;
inline constexpr std::uint16_t kSwTargetReached = 1u << 10;
inline constexpr std::uint16_t kSwInternalLimit = 1u << 11;
inline constexpr std::uint16_t kSwSetPointAck = 1u << 12;
inline constexpr std::uint16_t kSwFollowingError = 1u << 13;

// The state the master wants a drive in.
enum class Goal { kDisabled, kReady, kEnabled, kQuickStop };

// The controlword that moves a drive in `state` one transition toward `goal`. Fault
// reset is not here: it needs an edge, which the caller makes over two cycles.
std::uint16_t ControlwordToward(State state, Goal goal);

// The controlword command a drive sees in `cw` (used by the simulator).
enum class Command { kNone, kShutdown, kSwitchOn, kEnableOperation, kDisableVoltage, kQuickStop };
Command DecodeControlword(std::uint16_t cw);

}  // namespace sqgrasp::hal::cia402
