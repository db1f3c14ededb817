// CiA 402 state machine decoding (see cia402.hpp). The masks are those of CiA 402
// table "statusword bits": 0x4F for the states that ignore bit 5, 0x6F for the rest.
#include "sqgrasp/hal/cia402.hpp"

namespace sqgrasp::hal::cia402 {

const char* ToString(State s) {
  switch (s) {
    case State::kNotReadyToSwitchOn:
      return "not_ready_to_switch_on";
    case State::kSwitchOnDisabled:
      return "switch_on_disabled";
    case State::kReadyToSwitchOn:
      return "ready_to_switch_on";
    case State::kSwitchedOn:
      return "switched_on";
    case State::kOperationEnabled:
      return "operation_enabled";
    case State::kQuickStopActive:
      return "quick_stop_active";
    case State::kFaultReactionActive:
      return "fault_reaction_active";
    case State::kFault:
      return "fault";
  }
  return "unknown";
}

State DecodeStatusword(std::uint16_t sw) {
  switch (sw & 0x4F) {
    case 0x00:
      return State::kNotReadyToSwitchOn;
    case 0x40:
      return State::kSwitchOnDisabled;
    case 0x0F:
      return State::kFaultReactionActive;
    case 0x08:
      return State::kFault;
    default:
      break;
  }
  switch (sw & 0x6F) {
    case 0x21:
      return State::kReadyToSwitchOn;
    case 0x23:
      return State::kSwitchedOn;
    case 0x27:
      return State::kOperationEnabled;
    case 0x07:
      return State::kQuickStopActive;
    default:
      break;
  }
  return State::kNotReadyToSwitchOn;
}

std::uint16_t StatuswordFor(State s) {
  switch (s) {
    case State::kNotReadyToSwitchOn:
      return 0x00;
    case State::kSwitchOnDisabled:
      return 0x40;
    case State::kReadyToSwitchOn:
      return 0x31;
    case State::kSwitchedOn:
      return 0x33;
    case State::kOperationEnabled:
      return 0x37;
    case State::kQuickStopActive:
      return 0x17;
    case State::kFaultReactionActive:
      return 0x1F;
    case State::kFault:
      return 0x08;
  }
  return 0x00;
}

std::uint16_t ControlwordToward(State state, Goal goal) {
  const bool faulted = state == State::kFault || state == State::kFaultReactionActive;
  switch (goal) {
    case Goal::kDisabled:
      return kCwDisableVoltage;
    case Goal::kQuickStop:
      return faulted ? kCwDisableVoltage : kCwQuickStop;
    case Goal::kReady:
      if (faulted || state == State::kQuickStopActive) return kCwDisableVoltage;
      return kCwShutdown;
    case Goal::kEnabled:
      switch (state) {
        case State::kSwitchOnDisabled:
          return kCwShutdown;
        case State::kReadyToSwitchOn:
          return kCwSwitchOn;
        case State::kSwitchedOn:
        case State::kOperationEnabled:
          return kCwEnableOperation;
        default:
          return kCwDisableVoltage;
      }
  }
  return kCwDisableVoltage;
}

Command DecodeControlword(std::uint16_t cw) {
  if ((cw & 0x02) == 0) return Command::kDisableVoltage;
  if ((cw & 0x06) == 0x02) return Command::kQuickStop;
  if ((cw & 0x87) == 0x06) return Command::kShutdown;
  if ((cw & 0x8F) == 0x07) return Command::kSwitchOn;
  if ((cw & 0x8F) == 0x0F) return Command::kEnableOperation;
  return Command::kNone;
}

}  // namespace sqgrasp::hal::cia402
