// CiA 402 (drives and motion control) facts shared by the master and the simulator: the
// power state machine decoded from the statusword, the controlword commands and the modes
// of operation (the object indices are in canopen_objects.hpp). See
// ../shared/docs/reference.md section 3.
#pragma once

#include <cstdint>

#include "sqgrasp/hal/canopen_objects.hpp"  // the object indices (cia402::kControlword, ...)

namespace sqgrasp::hal::cia402 {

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
