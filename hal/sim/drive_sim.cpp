// The drive simulator (see drive_sim.hpp). Each node is written from CiA 301 and CiA 402
// as a drive vendor would implement them, independently of the master's code paths.
#include "sim/drive_sim.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>

#include "sqgrasp/hal/canopen.hpp"

namespace sqgrasp::hal {
namespace {

using cia402::State;
namespace co = canopen;

enum Access : std::uint8_t { kRo, kRw, kWo };

struct OdEntry {
  std::uint16_t index{0};
  std::uint8_t sub{0};
  std::uint8_t size{0};  // bytes; for strings the capacity
  Access access{kRo};
  bool mappable{false};
  bool string{false};
  bool comm{false};  // a communication object (0x1000-0x1FFF), reset by reset communication
  std::uint8_t length{0};
  std::uint8_t bytes[32]{};
  std::uint8_t defaults[32]{};
  std::uint8_t default_length{0};
};

constexpr int kMaxEntries = 160;
constexpr int kPdos = 4;
constexpr std::uint32_t kVendorId = 0x00005153;  // the simulator's own (0x1018 sub 1)

// The simulator's manufacturer-specific objects: a value and a label long enough for
// segmented transfers, which the tests write and read.
constexpr std::uint16_t kScratchValue = co::kManufacturerArea;
constexpr std::uint16_t kScratchLabel = co::kManufacturerArea + 1;

bool IsPdoParameter(std::uint16_t index, std::uint16_t first) {
  return index >= first && index < first + kPdos;
}

}  // namespace

class DriveSim::Node {
 public:
  Node(DriveSim* sim, const NodeParams& p) : sim_(sim), p_(p) {
    BuildDictionary();
    pos_ = p.initial_position;
    ref_ = pos_;
  }

  int id() const { return p_.node_id; }
  const NodeParams& params() const { return p_; }
  State state() const { return state_; }
  std::uint8_t nmt() const { return nmt_; }
  double pos() const { return pos_; }
  int peak_torque() const { return peak_torque_; }

  void InjectOverCurrent(State s) {
    overcurrent_armed_ = true;
    overcurrent_state_ = s;
  }
  void SetHeartbeatSilent(bool v) { heartbeat_silent_ = v; }
  void SetSdoSilent(bool v) { sdo_silent_ = v; }
  void SetObject(double w) { p_.object_width = w; }
  void SetStalled(bool v) { stalled_ = v; }
  void SetAbortReaction(int r) { p_.abort_reaction = r; }
  void PowerCycle() { booted_ = false; }

  std::uint32_t Read(std::uint16_t index, std::uint8_t sub) const {
    const OdEntry* e = Find(index, sub);
    if (e == nullptr) return 0;
    std::uint8_t b[4] = {};
    std::memcpy(b, e->bytes, std::min<int>(4, e->size));
    return GetU32(b);
  }

  void OnFrame(const CanFrame& f, std::int64_t now) {
    if (!booted_ || f.is_error() || (f.flags & (CanFrame::kExtended | CanFrame::kRemote))) return;
    if (f.id == co::kNmt) {
      if (f.dlc >= 2 && (f.data[1] == 0 || f.data[1] == id())) Nmt(f.data[0], now);
      return;
    }
    if (f.id == co::kSync) {
      if (nmt_ == co::kNmtOperational) OnSync();
      return;
    }
    if (f.id == co::kSdoRx + static_cast<std::uint32_t>(id())) {
      if (nmt_ != co::kNmtStopped && !sdo_silent_ && f.dlc == 8) Sdo(f.data);
      return;
    }
    if ((f.id & co::kCobFunctionMask) == co::kHeartbeat) {
      const int producer = static_cast<int>(f.id & co::kCobNodeMask);
      const std::uint32_t consumer = Read(co::kConsumerHeartbeatTime, 1);
      if (consumer != 0 && co::ConsumerHeartbeatNode(consumer) == producer) {
        master_seen_ = true;
        master_lost_ = false;
        last_master_us_ = now;
      }
      return;
    }
    if (nmt_ != co::kNmtOperational) return;
    for (int k = 0; k < kPdos; ++k) {
      const std::uint32_t cob = Read(co::RpdoCommunication(k), co::kPdoCobId);
      if ((cob & co::kPdoDisabled) || f.id != (cob & co::kCobIdMask)) continue;
      const std::uint8_t type =
          static_cast<std::uint8_t>(Read(co::RpdoCommunication(k), co::kPdoTransmissionType));
      if (type <= co::kMaxSyncTransmission) {
        rpdo_buffer_[k] = f;
        rpdo_pending_[k] = true;
      } else {
        ApplyRpdo(k, f);
      }
    }
  }

  void Update(std::int64_t now) {
    if (!booted_) {
      Boot();
      last_update_us_ = now;
      next_heartbeat_us_ = now;
      return;
    }
    const double dt = std::max<std::int64_t>(0, now - last_update_us_) * 1e-6;
    last_update_us_ = now;
    now_us_ = now;
    // Heartbeat consumer: monitoring starts with the first heartbeat received.
    const std::uint32_t consumer = Read(co::kConsumerHeartbeatTime, 1);
    const std::int64_t consumer_us =
        static_cast<std::int64_t>(co::ConsumerHeartbeatMs(consumer)) * 1000;
    if (master_seen_ && !master_lost_ && consumer_us > 0 && now - last_master_us_ > consumer_us) {
      master_lost_ = true;
      LoseMaster(co::kEmcyHeartbeat);
    }
    if (overcurrent_armed_ && state_ == overcurrent_state_) {
      overcurrent_armed_ = false;
      RaiseFault(co::kEmcyOverCurrent, co::kErrorGeneric | co::kErrorCurrent);
    }
    StateMachine();
    Move(dt);
    Write16(cia402::kStatusword, Statusword());
    WriteI32(cia402::kPositionActual, static_cast<std::int32_t>(std::lround(pos_)));
    WriteI32(cia402::kVelocityActual, static_cast<std::int32_t>(std::lround(vel_)));
    Write16(cia402::kTorqueActual, static_cast<std::uint16_t>(static_cast<std::int16_t>(torque_)));
    peak_torque_ = std::max(peak_torque_, std::abs(torque_));
    if (nmt_ == co::kNmtOperational) SendEventTpdos();
    const std::int64_t hb_us =
        static_cast<std::int64_t>(Read(co::kProducerHeartbeatTime, 0)) * 1000;
    if (hb_us > 0 && now >= next_heartbeat_us_) {
      if (!heartbeat_silent_) Send(co::MakeHeartbeat(id(), nmt_));
      next_heartbeat_us_ = now + hb_us;
    }
  }

 private:
  // ---- object dictionary ----
  // A new entry holding `length` bytes of `data` (its default, restored at reset).
  OdEntry& AddEntry(std::uint16_t index, std::uint8_t sub, std::uint8_t size, Access a,
                    const void* data, std::uint8_t length) {
    assert(od_count_ < kMaxEntries);
    OdEntry& e = od_[od_count_++];
    e.index = index;
    e.sub = sub;
    e.size = size;
    e.access = a;
    e.comm = index < co::kManufacturerArea;
    e.length = length;
    std::memcpy(e.bytes, data, length);
    std::memcpy(e.defaults, e.bytes, sizeof(e.bytes));
    e.default_length = e.length;
    return e;
  }
  void Add(std::uint16_t index, std::uint8_t sub, std::uint8_t size, Access a, std::uint32_t value,
           bool mappable = false) {
    std::uint8_t bytes[4];
    PutU32(bytes, value);
    AddEntry(index, sub, size, a, bytes, size).mappable = mappable;
  }
  void AddString(std::uint16_t index, std::uint8_t sub, std::uint8_t capacity, Access a,
                 const char* text) {
    AddEntry(index, sub, capacity, a, text, static_cast<std::uint8_t>(std::strlen(text))).string =
        true;
  }

  void BuildDictionary() {
    using namespace cia402;
    const std::uint32_t n = static_cast<std::uint32_t>(id());
    Add(co::kDeviceType, 0, 4, kRo, kDeviceTypeServo | kDeviceProfile);
    Add(co::kErrorRegister, 0, 1, kRo, 0);
    AddString(co::kDeviceName, 0, 32, kRo,
              p_.gripper ? "sqgrasp-sim parallel gripper" : "sqgrasp-sim servo drive");
    AddString(co::kSoftwareVersion, 0, 8, kRo, "1.0");
    Add(co::kConsumerHeartbeatTime, 0, 1, kRo, 1);
    Add(co::kConsumerHeartbeatTime, 1, 4, kRw, 0);
    Add(co::kProducerHeartbeatTime, 0, 2, kRw, 0);
    Add(co::kIdentity, 0, 1, kRo, 1);
    Add(co::kIdentity, 1, 4, kRo, kVendorId);
    // Out of reset PDO 1 each way carries the controlword and the statusword; the others
    // are disabled and empty. Every PDO is event driven until the master says otherwise.
    const std::uint32_t rpdo_default = co::PdoEntry(kControlword, 0, 16);
    const std::uint32_t tpdo_default = co::PdoEntry(kStatusword, 0, 16);
    for (int k = 0; k < kPdos; ++k) {
      AddPdo(co::RpdoCommunication(k), co::RpdoMapping(k), co::kRpdo[k] + n, k == 0, rpdo_default);
      // TPDOs answer no remote request: bit 30 set, as CiA 301 asks of such a device.
      AddPdo(co::TpdoCommunication(k), co::TpdoMapping(k), co::kPdoNoRtr | (co::kTpdo[k] + n),
             k == 0, tpdo_default);
    }
    Add(kScratchValue, 0, 4, kRw, 0);
    AddString(kScratchLabel, 0, 32, kRw, "");
    Add(kControlword, 0, 2, kRw, 0, true);
    Add(kStatusword, 0, 2, kRo, 0, true);
    Add(kQuickStopOption, 0, 2, kRw, 2);
    Add(cia402::kAbortConnectionOption, 0, 2, kRw, cia402::kAbortFault);
    Add(kModesOfOperation, 0, 1, kRw, p_.gripper ? kModeProfilePosition : kModeCyclicPosition,
        true);
    Add(kModesDisplay, 0, 1, kRo, p_.gripper ? kModeProfilePosition : kModeCyclicPosition, true);
    Add(kPositionActual, 0, 4, kRo, 0, true);
    Add(kFollowingErrorWindow, 0, 4, kRw, 0);
    Add(kVelocityActual, 0, 4, kRo, 0, true);
    Add(kMaxTorque, 0, 2, kRw, 1000, true);
    Add(kTorqueActual, 0, 2, kRo, 0, true);
    Add(kTargetPosition, 0, 4, kRw, 0, true);
    Add(kSoftwareLimits, 0, 1, kRo, 2);
    Add(kSoftwareLimits, kMinPositionLimit, 4, kRw,
        static_cast<std::uint32_t>(static_cast<std::int32_t>(p_.min_position)));
    Add(kSoftwareLimits, kMaxPositionLimit, 4, kRw,
        static_cast<std::uint32_t>(static_cast<std::int32_t>(p_.max_position)));
    Add(kProfileVelocity, 0, 4, kRw, static_cast<std::uint32_t>(p_.max_velocity / 4), true);
    Add(kProfileAcceleration, 0, 4, kRw, static_cast<std::uint32_t>(p_.max_acceleration / 4));
    Add(kProfileDeceleration, 0, 4, kRw, static_cast<std::uint32_t>(p_.max_acceleration / 4));
    Add(kQuickStopDeceleration, 0, 4, kRw, static_cast<std::uint32_t>(p_.max_acceleration));
    Add(kInterpolationPeriod, 0, 1, kRo, 2);
    Add(kInterpolationPeriod, kInterpolationValue, 1, kRw, 1);
    Add(kInterpolationPeriod, kInterpolationExponent, 1, kRw, static_cast<std::uint8_t>(-3));
    Add(kSupportedModes, 0, 4, kRo,
        (1u << (kModeProfilePosition - 1)) | (1u << (kModeCyclicPosition - 1)));
  }

  // A PDO's communication parameter (COB-ID `cob`, enabled when `enabled`, event driven)
  // and its mapping (`entry` first when enabled, else empty).
  void AddPdo(std::uint16_t comm, std::uint16_t map, std::uint32_t cob, bool enabled,
              std::uint32_t entry) {
    Add(comm, co::kPdoCount, 1, kRo, 2);
    Add(comm, co::kPdoCobId, 4, kRw, (enabled ? 0u : co::kPdoDisabled) | cob);
    Add(comm, co::kPdoTransmissionType, 1, kRw, co::kEventDrivenProfile);
    Add(map, co::kPdoCount, 1, kRw, enabled ? 1 : 0);
    for (int s = 1; s <= co::kMaxPdoEntries; ++s) {
      Add(map, static_cast<std::uint8_t>(s), 4, kRw, enabled && s == 1 ? entry : 0u);
    }
  }

  OdEntry* Find(std::uint16_t index, std::uint8_t sub) {
    for (int i = 0; i < od_count_; ++i) {
      if (od_[i].index == index && od_[i].sub == sub) return &od_[i];
    }
    return nullptr;
  }
  const OdEntry* Find(std::uint16_t index, std::uint8_t sub) const {
    return const_cast<Node*>(this)->Find(index, sub);
  }
  bool IndexExists(std::uint16_t index) const {
    for (int i = 0; i < od_count_; ++i) {
      if (od_[i].index == index) return true;
    }
    return false;
  }
  void Write16(std::uint16_t index, std::uint16_t v) { PutU16(Find(index, 0)->bytes, v); }
  void WriteI32(std::uint16_t index, std::int32_t v) {
    PutU32(Find(index, 0)->bytes, static_cast<std::uint32_t>(v));
  }
  std::int32_t ReadI32(std::uint16_t index, std::uint8_t sub) const {
    return static_cast<std::int32_t>(Read(index, sub));
  }

  // Checks a write of `len` bytes to `e`; an abort code, or 0 when it is allowed.
  std::uint32_t CheckWrite(const OdEntry& e, const std::uint8_t* data, std::size_t len) const {
    if (e.access == kRo) return co::kAbortReadOnly;
    if (e.string ? len > e.size : len != e.size) return co::kAbortLength;
    std::uint8_t b[4] = {};
    std::memcpy(b, data, std::min<std::size_t>(4, len));
    const std::uint32_t v = GetU32(b);
    const bool rpdo_map = IsPdoParameter(e.index, co::kRpdoMapping);
    const bool tpdo_map = IsPdoParameter(e.index, co::kTpdoMapping);
    if (rpdo_map || tpdo_map) {
      const std::uint16_t comm = rpdo_map ? co::RpdoCommunication(e.index - co::kRpdoMapping)
                                          : co::TpdoCommunication(e.index - co::kTpdoMapping);
      if (!(Read(comm, co::kPdoCobId) & co::kPdoDisabled)) {
        return co::kAbortDeviceState;  // PDO still enabled
      }
      if (e.sub == co::kPdoCount) {
        if (v > co::kMaxPdoEntries) return co::kAbortRange;
        int bits = 0;
        for (std::uint32_t s = 1; s <= v; ++s) {
          const std::uint32_t m = Read(e.index, static_cast<std::uint8_t>(s));
          const OdEntry* target = Find(co::PdoEntryIndex(m), co::PdoEntrySub(m));
          const int length = co::PdoEntryBits(m);
          if (target == nullptr || !target->mappable || length != target->size * 8) {
            return co::kAbortNotMappable;
          }
          bits += length;
        }
        if (bits > co::kMaxPdoBits) return co::kAbortPdoLength;
      } else if (Read(e.index, co::kPdoCount) != 0) {
        return co::kAbortDeviceState;  // entries change only while the count is zero
      }
    }
    const bool pdo_comm = IsPdoParameter(e.index, co::kRpdoCommunication) ||
                          IsPdoParameter(e.index, co::kTpdoCommunication);
    if (pdo_comm && e.sub == co::kPdoCobId) {
      const std::uint32_t old = Read(e.index, co::kPdoCobId);
      // A valid PDO's COB-ID may not change to another valid one (CiA 301 7.5.2.35).
      if (!(old & co::kPdoDisabled) && !(v & co::kPdoDisabled) &&
          (old & co::kCobIdMask) != (v & co::kCobIdMask)) {
        return co::kAbortRange;
      }
      // These TPDOs answer no remote request: bit 30 stays set.
      if (IsPdoParameter(e.index, co::kTpdoCommunication) && !(v & co::kPdoNoRtr)) {
        return co::kAbortRange;
      }
    }
    if (pdo_comm && e.sub == co::kPdoTransmissionType && v == 0) return co::kAbortRange;
    if (e.index == cia402::kModesOfOperation) {
      const std::int8_t m = static_cast<std::int8_t>(v);
      if (m != cia402::kModeProfilePosition && m != cia402::kModeCyclicPosition) {
        return co::kAbortRange;
      }
    }
    return 0;
  }

  void StoreWrite(OdEntry& e, const std::uint8_t* data, std::size_t len) {
    std::memset(e.bytes, 0, sizeof(e.bytes));
    std::memcpy(e.bytes, data, len);
    e.length = static_cast<std::uint8_t>(len);
    if (e.index == cia402::kModesOfOperation) {
      Find(cia402::kModesDisplay, 0)->bytes[0] = e.bytes[0];
      ref_ = pos_;
    }
    if (e.index == co::kProducerHeartbeatTime) next_heartbeat_us_ = now_us_;
    if (e.index == co::kConsumerHeartbeatTime) master_seen_ = false;
  }

  // ---- NMT ----
  void Boot() {
    booted_ = true;
    state_ = State::kSwitchOnDisabled;  // self-test passed: not ready -> switch on disabled
    vel_ = 0.0;
    ref_ = pos_;
    ResetCommunication(false);
  }
  // Back to the defaults (the communication objects only, or the whole dictionary at
  // boot), no transfer or PDO under way, then the boot-up message and pre-operational.
  void ResetCommunication(bool communication_only) {
    for (int i = 0; i < od_count_; ++i) {
      if (!communication_only || od_[i].comm) ResetEntry(od_[i]);
    }
    master_seen_ = master_lost_ = false;
    transfer_ = Transfer{};
    for (bool& p : rpdo_pending_) p = false;
    for (bool& t : tpdo_sent_) t = false;
    nmt_ = co::kNmtPreOp;
    Send(co::MakeHeartbeat(id(), co::kNmtBootUp));
  }
  static void ResetEntry(OdEntry& e) {
    std::memcpy(e.bytes, e.defaults, sizeof(e.bytes));
    e.length = e.default_length;
  }

  void Nmt(std::uint8_t command, std::int64_t now) {
    (void)now;
    switch (command) {
      case co::kNmtStart:
        nmt_ = co::kNmtOperational;
        break;
      case co::kNmtStop:
        if (nmt_ == co::kNmtOperational) LoseMaster(co::kEmcyHeartbeat);
        nmt_ = co::kNmtStopped;
        break;
      case co::kNmtPreOperational:
        LeaveOperational();
        nmt_ = co::kNmtPreOp;
        break;
      case co::kNmtResetNode:
        LeaveOperational();
        booted_ = false;  // boots on the next Update with every default
        break;
      case co::kNmtResetCommunication:
        LeaveOperational();
        ResetCommunication(true);
        break;
      default:
        break;
    }
  }

  // Losing PDO communication while powered stops the motor on the quick-stop ramp.
  void LeaveOperational() {
    if (state_ == State::kOperationEnabled) state_ = State::kQuickStopActive;
  }

  // The master is gone (NMT stop, its heartbeat lost): the abort connection reaction.
  void LoseMaster(std::uint16_t emcy_code) {
    const int r = p_.abort_reaction >= 0
                      ? p_.abort_reaction
                      : static_cast<int>(Read(cia402::kAbortConnectionOption, 0));
    const bool powered = state_ == State::kOperationEnabled || state_ == State::kSwitchedOn ||
                         state_ == State::kReadyToSwitchOn || state_ == State::kQuickStopActive;
    switch (r) {
      case cia402::kAbortFault:
        RaiseFault(emcy_code, co::kErrorGeneric | co::kErrorCommunication);
        break;
      case cia402::kAbortDisableVoltage:
        if (powered) state_ = State::kSwitchOnDisabled;  // the motor coasts onto its brake
        break;
      case cia402::kAbortQuickStop:
        if (state_ == State::kOperationEnabled) {
          state_ = State::kQuickStopActive;
        } else if (powered && state_ != State::kQuickStopActive) {
          state_ = State::kSwitchOnDisabled;
        }
        break;
      default:  // kAbortNone: carries on as it was
        break;
    }
  }

  // ---- SDO server ----
  struct Transfer {
    bool active{false};
    bool upload{false};
    OdEntry* entry{nullptr};
    std::uint8_t buffer[32]{};
    std::size_t size{0};
    std::size_t offset{0};
    std::uint8_t toggle{0};
  };

  void SdoReply(const std::uint8_t b[8]) {
    CanFrame f;
    f.id = co::kSdoTx + static_cast<std::uint32_t>(id());
    f.dlc = 8;
    std::memcpy(f.data, b, 8);
    Send(f);
  }
  void SdoAbort(std::uint16_t index, std::uint8_t sub, std::uint32_t code) {
    std::uint8_t b[8] = {co::kSdoAbort};
    PutU16(b + 1, index);
    b[3] = sub;
    PutU32(b + 4, code);
    SdoReply(b);
    transfer_ = Transfer{};
  }

  // The entry a request names, or nullptr after answering with the abort that says why.
  OdEntry* FindOrAbort(std::uint16_t index, std::uint8_t sub) {
    OdEntry* e = Find(index, sub);
    if (e == nullptr) {
      SdoAbort(index, sub, IndexExists(index) ? co::kAbortNoSubindex : co::kAbortNoObject);
    }
    return e;
  }

  void Sdo(const std::uint8_t* b) {
    const std::uint16_t index = GetU16(b + 1);
    const std::uint8_t sub = b[3];
    switch (b[0] & co::kSdoSpecifierMask) {
      case co::kSdoInitiateDownload: {
        OdEntry* e = FindOrAbort(index, sub);
        if (e == nullptr) return;
        const bool expedited = b[0] & co::kSdoExpedited;
        const bool sized = b[0] & co::kSdoSizeIndicated;
        const std::uint8_t done[8] = {co::kSdoInitiateDownloadReply, b[1], b[2], b[3]};
        if (expedited) {
          const std::size_t len = sized ? co::SdoExpeditedSize(b[0]) : e->size;
          if (const std::uint32_t abort = CheckWrite(*e, b + 4, len)) {
            SdoAbort(index, sub, abort);
            return;
          }
          StoreWrite(*e, b + 4, len);
          SdoReply(done);
          return;
        }
        const std::uint32_t total = sized ? GetU32(b + 4) : 0;
        if (e->access == kRo) {
          SdoAbort(index, sub, co::kAbortReadOnly);
          return;
        }
        if (total > sizeof(transfer_.buffer) || (!e->string && total != e->size)) {
          SdoAbort(index, sub, co::kAbortLength);
          return;
        }
        transfer_ = Transfer{};
        transfer_.active = true;
        transfer_.entry = e;
        transfer_.size = total;
        SdoReply(done);
        return;
      }
      case co::kSdoDownloadSegment: {
        if (!transfer_.active || transfer_.upload) {
          SdoAbort(0, 0, co::kAbortCommand);
          return;
        }
        OdEntry* e = transfer_.entry;
        if (co::SdoToggleOf(b[0]) != transfer_.toggle) {
          SdoAbort(e->index, e->sub, co::kAbortToggle);
          return;
        }
        const std::size_t n = co::SdoSegmentSize(b[0]);
        if (transfer_.offset + n > sizeof(transfer_.buffer)) {
          SdoAbort(e->index, e->sub, co::kAbortLength);
          return;
        }
        std::memcpy(transfer_.buffer + transfer_.offset, b + 1, n);
        transfer_.offset += n;
        std::uint8_t r[8] = {static_cast<std::uint8_t>(co::kSdoDownloadSegmentReply |
                                                       (transfer_.toggle ? co::kSdoToggle : 0))};
        transfer_.toggle ^= 1;
        if (b[0] & co::kSdoLastSegment) {
          if (transfer_.size != 0 && transfer_.offset != transfer_.size) {
            SdoAbort(e->index, e->sub, co::kAbortLength);
            return;
          }
          if (const std::uint32_t abort = CheckWrite(*e, transfer_.buffer, transfer_.offset)) {
            SdoAbort(e->index, e->sub, abort);
            return;
          }
          StoreWrite(*e, transfer_.buffer, transfer_.offset);
          transfer_ = Transfer{};
        }
        SdoReply(r);
        return;
      }
      case co::kSdoInitiateUpload: {
        OdEntry* e = FindOrAbort(index, sub);
        if (e == nullptr) return;
        if (e->access == kWo) {
          SdoAbort(index, sub, co::kAbortWriteOnly);
          return;
        }
        const std::size_t len = e->string ? e->length : e->size;
        std::uint8_t r[8] = {0, b[1], b[2], b[3]};
        if (len <= co::kSdoExpeditedMax && !e->string) {
          r[0] = co::SdoExpedited(co::kSdoInitiateUploadReply, len);
          std::memcpy(r + 4, e->bytes, len);
          SdoReply(r);
          return;
        }
        transfer_ = Transfer{};
        transfer_.active = true;
        transfer_.upload = true;
        transfer_.entry = e;
        transfer_.size = len;
        std::memcpy(transfer_.buffer, e->bytes, len);
        r[0] = co::kSdoInitiateUploadReply | co::kSdoSizeIndicated;
        PutU32(r + 4, static_cast<std::uint32_t>(len));
        SdoReply(r);
        return;
      }
      case co::kSdoUploadSegment: {
        if (!transfer_.active || !transfer_.upload) {
          SdoAbort(0, 0, co::kAbortCommand);
          return;
        }
        if (co::SdoToggleOf(b[0]) != transfer_.toggle) {
          SdoAbort(transfer_.entry->index, transfer_.entry->sub, co::kAbortToggle);
          return;
        }
        const std::size_t left = transfer_.size - transfer_.offset;
        const std::size_t n = left > co::kSdoSegmentMax ? co::kSdoSegmentMax : left;
        const bool last = n == left;
        std::uint8_t r[8] = {co::SdoSegment(co::kSdoUploadSegmentReply, transfer_.toggle, n, last)};
        std::memcpy(r + 1, transfer_.buffer + transfer_.offset, n);
        transfer_.offset += n;
        transfer_.toggle ^= 1;
        if (last) transfer_ = Transfer{};
        SdoReply(r);
        return;
      }
      case co::kSdoAbort:  // from the client
        transfer_ = Transfer{};
        return;
      default:
        SdoAbort(index, sub, co::kAbortCommand);
        return;
    }
  }

  // ---- PDO ----
  void ApplyRpdo(int k, const CanFrame& f) {
    const std::uint16_t map = co::RpdoMapping(k);
    const std::uint32_t count = Read(map, co::kPdoCount);
    std::size_t offset = 0;
    for (std::uint32_t s = 1; s <= count; ++s) {
      const std::uint32_t m = Read(map, static_cast<std::uint8_t>(s));
      OdEntry* e = Find(co::PdoEntryIndex(m), co::PdoEntrySub(m));
      const std::size_t len = co::PdoEntryBits(m) / 8;
      if (e == nullptr || offset + len > f.dlc) {
        RaiseFault(co::kEmcyPdoLength, co::kErrorCommunication);
        return;
      }
      if (e->access != kRo) std::memcpy(e->bytes, f.data + offset, len);
      offset += len;
    }
    OnControlword();
  }

  // Packs TPDO k from the dictionary; false when it is disabled or empty.
  bool PackTpdo(int k, CanFrame* f) const {
    const std::uint32_t cob = Read(co::TpdoCommunication(k), co::kPdoCobId);
    const std::uint16_t map = co::TpdoMapping(k);
    const std::uint32_t count = Read(map, co::kPdoCount);
    if ((cob & co::kPdoDisabled) || count == 0) return false;
    f->id = cob & co::kCobIdMask;
    f->flags = 0;
    std::size_t offset = 0;
    for (std::uint32_t s = 1; s <= count; ++s) {
      const std::uint32_t m = Read(map, static_cast<std::uint8_t>(s));
      const OdEntry* e = Find(co::PdoEntryIndex(m), co::PdoEntrySub(m));
      const std::size_t len = co::PdoEntryBits(m) / 8;
      if (e == nullptr || offset + len > 8) return false;
      std::memcpy(f->data + offset, e->bytes, len);
      offset += len;
    }
    f->dlc = static_cast<std::uint8_t>(offset);
    return true;
  }

  void OnSync() {
    ++sync_counter_;
    // Synchronous TPDOs sample at the SYNC, before the RPDOs received since the last one
    // take effect (CiA 301: synchronous RPDO data is applied at the next SYNC).
    for (int k = 0; k < kPdos; ++k) {
      const std::uint32_t type = Read(co::TpdoCommunication(k), co::kPdoTransmissionType);
      if (type == 0 || type > co::kMaxSyncTransmission || sync_counter_ % type != 0) continue;
      CanFrame f;
      if (PackTpdo(k, &f)) Send(f);
    }
    for (int k = 0; k < kPdos; ++k) {
      if (!rpdo_pending_[k]) continue;
      rpdo_pending_[k] = false;
      ApplyRpdo(k, rpdo_buffer_[k]);
    }
    if (Mode() == cia402::kModeCyclicPosition && state_ == State::kOperationEnabled) {
      ref_ = ClampToLimits(ReadI32(cia402::kTargetPosition, 0));
    }
  }

  void SendEventTpdos() {
    for (int k = 0; k < kPdos; ++k) {
      const std::uint32_t type = Read(co::TpdoCommunication(k), co::kPdoTransmissionType);
      if (type < co::kEventDrivenManufacturer) continue;
      CanFrame f;
      if (!PackTpdo(k, &f)) continue;
      if (tpdo_sent_[k] && f.dlc == tpdo_last_[k].dlc &&
          std::memcmp(f.data, tpdo_last_[k].data, f.dlc) == 0) {
        continue;
      }
      tpdo_last_[k] = f;
      tpdo_sent_[k] = true;
      Send(f);
    }
  }

  // ---- CiA 402 ----
  std::int8_t Mode() const { return static_cast<std::int8_t>(Read(cia402::kModesDisplay, 0)); }

  double ClampToLimits(double v) {
    const double lo = std::max<double>(ReadI32(cia402::kSoftwareLimits, 1), p_.min_position);
    const double hi = std::min<double>(ReadI32(cia402::kSoftwareLimits, 2), p_.max_position);
    limited_ = v < lo || v > hi;
    return std::clamp(v, lo, hi);
  }

  void RaiseFault(std::uint16_t code, std::uint8_t error_register) {
    if (state_ == State::kFault || state_ == State::kFaultReactionActive) return;
    std::uint8_t& errors = Find(co::kErrorRegister, 0)->bytes[0];
    errors |= error_register;
    CanFrame f = co::MakeEmcy(id(), code, errors);
    Send(f);
    ++sim_->emcy_sent_;
    const bool moving = state_ == State::kOperationEnabled || state_ == State::kQuickStopActive;
    state_ = moving ? State::kFaultReactionActive : State::kFault;
  }

  // Runs the transitions the controlword asks for (CiA 402 figure "state machine").
  void OnControlword() {
    const std::uint16_t cw = static_cast<std::uint16_t>(Read(cia402::kControlword, 0));
    const bool reset_edge = (cw & cia402::kCwFaultReset) && !(prev_cw_ & cia402::kCwFaultReset);
    const bool set_point_edge =
        (cw & cia402::kCwNewSetPoint) && !(prev_cw_ & cia402::kCwNewSetPoint);
    prev_cw_ = cw;
    if (state_ == State::kFault) {
      if (reset_edge) {  // transition 15
        Find(co::kErrorRegister, 0)->bytes[0] = 0;
        Send(co::MakeEmcy(id(), co::kEmcyNoError, 0));
        state_ = State::kSwitchOnDisabled;
      }
      return;
    }
    using C = cia402::Command;
    const C c = cia402::DecodeControlword(cw);
    switch (state_) {
      case State::kSwitchOnDisabled:
        if (c == C::kShutdown) state_ = State::kReadyToSwitchOn;  // 2
        break;
      case State::kReadyToSwitchOn:
        if (c == C::kSwitchOn) state_ = State::kSwitchedOn;  // 3
        if (c == C::kEnableOperation) {                      // 3 and then 4 (CiA 402 table)
          state_ = State::kOperationEnabled;
          ref_ = pos_;
          pp_target_ = pos_;
          pp_active_ = false;
        }
        if (c == C::kDisableVoltage || c == C::kQuickStop) state_ = State::kSwitchOnDisabled;  // 7
        break;
      case State::kSwitchedOn:
        if (c == C::kEnableOperation) {  // 4
          state_ = State::kOperationEnabled;
          ref_ = pos_;
          pp_target_ = pos_;
          pp_active_ = false;
        }
        if (c == C::kShutdown) state_ = State::kReadyToSwitchOn;                               // 6
        if (c == C::kDisableVoltage || c == C::kQuickStop) state_ = State::kSwitchOnDisabled;  // 10
        break;
      case State::kOperationEnabled:
        if (c == C::kSwitchOn) state_ = State::kSwitchedOn;              // 5
        if (c == C::kShutdown) state_ = State::kReadyToSwitchOn;         // 8
        if (c == C::kDisableVoltage) state_ = State::kSwitchOnDisabled;  // 9
        if (c == C::kQuickStop) state_ = State::kQuickStopActive;        // 11
        if (state_ != State::kOperationEnabled) {
          vel_ = state_ == State::kQuickStopActive ? vel_ : 0.0;
          break;
        }
        if (Mode() == cia402::kModeProfilePosition) {
          if (set_point_edge) {
            double t = ReadI32(cia402::kTargetPosition, 0);
            if (cw & cia402::kCwRelative) t += pos_;
            pp_target_ = ClampToLimits(t);
            pp_active_ = true;
            set_point_ack_ = true;
          }
          if (!(cw & cia402::kCwNewSetPoint)) set_point_ack_ = false;
        }
        break;
      case State::kQuickStopActive:
        if (c == C::kDisableVoltage) state_ = State::kSwitchOnDisabled;  // 12
        break;
      default:
        break;
    }
  }

  void StateMachine() {
    // Controlword changes by SDO take effect here; PDO writes call OnControlword directly.
    if (static_cast<std::uint16_t>(Read(cia402::kControlword, 0)) != prev_cw_) OnControlword();
  }

  // Brings the velocity toward zero at `decel`; true once stopped.
  bool Decelerate(double decel, double dt) {
    const double dv = decel * dt;
    if (std::abs(vel_) <= dv) {
      vel_ = 0.0;
      return true;
    }
    vel_ -= std::copysign(dv, vel_);
    pos_ += vel_ * dt;
    return false;
  }

  void Move(double dt) {
    if (dt <= 0.0) return;
    const double vmax = p_.max_velocity;
    const double amax = p_.max_acceleration;
    torque_ = 0;
    contact_ = false;
    switch (state_) {
      case State::kOperationEnabled:
        break;
      case State::kQuickStopActive: {
        const double d = std::min<double>(Read(cia402::kQuickStopDeceleration, 0), amax * 4);
        if (Decelerate(std::max(d, 1.0), dt)) state_ = State::kSwitchOnDisabled;  // option 2
        return;
      }
      case State::kFaultReactionActive: {
        const double d = std::min<double>(Read(cia402::kQuickStopDeceleration, 0), amax * 4);
        if (Decelerate(std::max(d, 1.0), dt)) state_ = State::kFault;  // 14
        return;
      }
      default:
        vel_ = 0.0;  // brake engaged
        ref_ = pos_;
        return;
    }
    if (Mode() == cia402::kModeCyclicPosition) {
      const double step = stalled_ ? 0.0 : std::clamp(ref_ - pos_, -vmax * dt, vmax * dt);
      pos_ += step;
      vel_ = step / dt;
      torque_ = static_cast<int>(std::min(300.0, std::abs(vel_) / vmax * 300.0));
      const double window = static_cast<double>(Read(cia402::kFollowingErrorWindow, 0));
      following_error_ = window > 0 && std::abs(ref_ - pos_) > window;
      if (following_error_)
        RaiseFault(co::kEmcyFollowingError, co::kErrorGeneric | co::kErrorDeviceProfile);
      return;
    }
    // Profile position: a trapezoid toward pp_target_.
    const double v_prof = std::min<double>(Read(cia402::kProfileVelocity, 0), vmax);
    const double a_prof = std::min<double>(Read(cia402::kProfileAcceleration, 0), amax);
    const double a = std::max(a_prof, 1.0);
    const double dist = pp_target_ - pos_;
    double v_want = std::copysign(std::min(v_prof, std::sqrt(2.0 * a * std::abs(dist))), dist);
    if (!pp_active_) v_want = 0.0;
    vel_ += std::clamp(v_want - vel_, -a * dt, a * dt);
    if (stalled_) vel_ = 0.0;
    double next = pos_ + vel_ * dt;
    if (pp_active_ && ((dist > 0 && next >= pp_target_) || (dist < 0 && next <= pp_target_) ||
                       std::abs(dist) < 1.0)) {
      next = pp_target_;
      vel_ = 0.0;
    }
    const int max_torque = static_cast<int>(Read(cia402::kMaxTorque, 0));
    if (p_.gripper) {
      // Fingers moving freely need a little torque; an object stops them and the motor
      // pushes with the torque limit, which is the grip force.
      const double w = p_.object_width;
      if (w > 0.0 && pos_ >= w && next <= w && pp_target_ < w) {
        next = w;
        vel_ = 0.0;
        contact_ = true;
      }
      torque_ = contact_ ? max_torque : (std::abs(vel_) > 0.0 ? std::min(50, max_torque) : 0);
    } else {
      torque_ = std::min(max_torque, static_cast<int>(std::abs(vel_) / vmax * 300.0));
    }
    pos_ = std::clamp(next, p_.min_position, p_.max_position);
    if (pos_ == pp_target_ && vel_ == 0.0) pp_active_ = false;
  }

  std::uint16_t Statusword() const {
    std::uint16_t sw = cia402::StatuswordFor(state_) | cia402::kSwRemote;
    if (state_ == State::kOperationEnabled) {
      if (Mode() == cia402::kModeProfilePosition) {
        if (!pp_active_ && std::abs(pos_ - pp_target_) < 1.0 && !set_point_ack_) {
          sw |= cia402::kSwTargetReached;
        }
        if (set_point_ack_) sw |= cia402::kSwSetPointAck;
        if (contact_) sw |= cia402::kSwInternalLimit;
      } else {
        sw |= cia402::kSwSetPointAck;  // CSP: drive follows the command value
        if (std::abs(ref_ - pos_) < 1.0) sw |= cia402::kSwTargetReached;
        if (following_error_) sw |= cia402::kSwFollowingError;
        if (limited_) sw |= cia402::kSwInternalLimit;
      }
    }
    return sw;
  }

  void Send(const CanFrame& f) { (void)sim_->bus_->Send(f); }

  DriveSim* sim_;
  NodeParams p_;
  OdEntry od_[kMaxEntries];
  int od_count_{0};
  bool booted_{false};
  std::uint8_t nmt_{co::kNmtBootUp};
  State state_{State::kNotReadyToSwitchOn};
  std::uint16_t prev_cw_{0};
  double pos_{0.0};
  double vel_{0.0};
  double ref_{0.0};
  double pp_target_{0.0};
  bool pp_active_{false};
  bool set_point_ack_{false};
  bool contact_{false};
  bool limited_{false};
  bool following_error_{false};
  int torque_{0};
  int peak_torque_{0};
  std::uint32_t sync_counter_{0};
  Transfer transfer_;
  CanFrame rpdo_buffer_[kPdos];
  bool rpdo_pending_[kPdos]{};
  CanFrame tpdo_last_[kPdos];
  bool tpdo_sent_[kPdos]{};
  std::int64_t now_us_{0};
  std::int64_t last_update_us_{0};
  std::int64_t next_heartbeat_us_{0};
  std::int64_t last_master_us_{0};
  bool master_seen_{false};
  bool master_lost_{false};
  bool overcurrent_armed_{false};
  State overcurrent_state_{State::kOperationEnabled};
  bool heartbeat_silent_{false};
  bool sdo_silent_{false};
  bool stalled_{false};
};

DriveSim::DriveSim(CanTransport* bus) : bus_(bus) {}

DriveSim::~DriveSim() {
  for (int i = 0; i < node_count_; ++i) delete nodes_[i];
}

bool DriveSim::AddNode(const NodeParams& params) {
  if (node_count_ == kMaxNodes || Find(params.node_id) != nullptr) return false;
  nodes_[node_count_++] = new Node(this, params);
  return true;
}

void DriveSim::AddNodesFromConfig(const HalConfig& config, double gripper_object_width_m) {
  const HalJointLimits& j = config.joints;
  for (int i = 0; i < j.count; ++i) {
    NodeParams p;
    p.node_id = j.node_ids[i];
    const double c = j.counts_per_rad[i];
    // The drive itself can do a little more than the configured limits, as real ones can.
    p.max_velocity = 1.2 * j.max_velocity[i] * c;
    p.max_acceleration = 1.5 * j.max_acceleration[i] * c;
    p.min_position = j.position_min[i] * c;
    p.max_position = j.position_max[i] * c;
    p.initial_position = 0.5 * (p.min_position + p.max_position);
    AddNode(p);
  }
  if (config.gripper.node_id != 0) {
    const HalGripperLimits& g = config.gripper;
    NodeParams p;
    p.node_id = g.node_id;
    p.gripper = true;
    p.max_velocity = 1.2 * g.speed * g.counts_per_m;
    p.max_acceleration = 1.5 * g.acceleration * g.counts_per_m;
    p.min_position = 0.0;
    p.max_position = g.max_opening * g.counts_per_m;
    p.initial_position = p.max_position;
    p.object_width = gripper_object_width_m * g.counts_per_m;
    AddNode(p);
  }
}

DriveSim::Node* DriveSim::Find(int node) {
  for (int i = 0; i < node_count_; ++i) {
    if (nodes_[i]->id() == node) return nodes_[i];
  }
  return nullptr;
}
const DriveSim::Node* DriveSim::Find(int node) const {
  return const_cast<DriveSim*>(this)->Find(node);
}

void DriveSim::Update(std::int64_t now_us) {
  CanFrame f;
  for (int guard = 0; guard < 4096 && bus_->Receive(&f) == CanResult::kOk; ++guard) {
    if (f.id == canopen::kSync && !f.is_error()) ++syncs_;
    for (int i = 0; i < node_count_; ++i) nodes_[i]->OnFrame(f, now_us);
  }
  for (int i = 0; i < node_count_; ++i) nodes_[i]->Update(now_us);
}

void DriveSim::InjectOverCurrent(int node, cia402::State when_in) {
  if (Node* n = Find(node)) n->InjectOverCurrent(when_in);
}
void DriveSim::SetHeartbeatSilent(int node, bool silent) {
  if (Node* n = Find(node)) n->SetHeartbeatSilent(silent);
}
void DriveSim::SetSdoSilent(int node, bool silent) {
  if (Node* n = Find(node)) n->SetSdoSilent(silent);
}
void DriveSim::SetStalled(int node, bool stalled) {
  if (Node* n = Find(node)) n->SetStalled(stalled);
}
void DriveSim::SetAbortReaction(int node, int reaction) {
  for (int i = 0; i < node_count_; ++i) {
    if (node == 0 || nodes_[i]->id() == node) nodes_[i]->SetAbortReaction(reaction);
  }
}
void DriveSim::SetGripperObject(int node, double width_counts) {
  if (Node* n = Find(node)) n->SetObject(width_counts);
}
void DriveSim::PowerCycle(int node) {
  if (Node* n = Find(node)) n->PowerCycle();
}
cia402::State DriveSim::drive_state(int node) const {
  const Node* n = Find(node);
  return n ? n->state() : cia402::State::kNotReadyToSwitchOn;
}
std::uint8_t DriveSim::nmt_state(int node) const {
  const Node* n = Find(node);
  return n ? n->nmt() : 0xFF;
}
double DriveSim::position(int node) const {
  const Node* n = Find(node);
  return n ? n->pos() : 0.0;
}
std::uint32_t DriveSim::ReadObject(int node, std::uint16_t index, std::uint8_t sub) const {
  const Node* n = Find(node);
  return n ? n->Read(index, sub) : 0;
}
int DriveSim::peak_torque(int node) const {
  const Node* n = Find(node);
  return n ? n->peak_torque() : 0;
}

}  // namespace sqgrasp::hal
