// CANopen protocol pieces against one simulated node on the in-process bus: SDO
// expedited and segmented transfers both ways, aborts with their codes and texts, the
// client's timeout, the PDO remapping rules, NMT and heartbeat, EMCY decoding, and the
// CiA 402 statusword/controlword tables.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "inproc/inproc_bus.hpp"
#include "sim/drive_sim.hpp"
#include "sqgrasp/hal/canopen.hpp"
#include "sqgrasp/hal/cia402.hpp"

namespace sqgrasp::hal {
namespace {

using canopen::SdoClient;

class HalSdoTest : public ::testing::Test {
 protected:
  HalSdoTest()
      : bus_(3, 256), master_(bus_.Attach()), sniffer_(bus_.Attach()), sim_(bus_.Attach()) {
    DriveSim::NodeParams p;
    p.node_id = 5;
    sim_.AddNode(p);
    sim_.Update(now_);  // boots: boot-up message, pre-operational
    sdo_.Bind(master_, 5);
  }

  // Runs the transfer to its end (bounded by the simulated time).
  SdoClient::State Finish(std::int64_t limit_us = 1'000'000) {
    const std::int64_t end = now_ + limit_us;
    while (sdo_.busy() && now_ < end) {
      now_ += 1000;
      sim_.Update(now_);
      CanFrame f;
      while (master_->Receive(&f) == CanResult::kOk) {
        if (f.id == 0x585) sdo_.OnFrame(f, now_);
        frames_.push_back(f);
      }
      sdo_.Update(now_);
    }
    return sdo_.state();
  }

  SdoClient::State Write32(std::uint16_t index, std::uint8_t sub, std::uint32_t v,
                           std::uint8_t size = 4) {
    std::uint8_t b[4];
    PutU32(b, v);
    EXPECT_TRUE(sdo_.StartDownload(index, sub, b, size, now_, 100'000).ok());
    return Finish();
  }

  SdoClient::State Read(std::uint16_t index, std::uint8_t sub) {
    EXPECT_TRUE(sdo_.StartUpload(index, sub, now_, 100'000).ok());
    return Finish();
  }

  InprocBus bus_;
  InprocBus::Endpoint* master_;
  InprocBus::Endpoint* sniffer_;
  DriveSim sim_;
  SdoClient sdo_;
  std::int64_t now_{0};
  std::vector<CanFrame> frames_;
};

TEST_F(HalSdoTest, ExpeditedDownloadAndUpload) {
  ASSERT_EQ(Write32(0x2000, 0, 0xCAFEF00D), SdoClient::State::kDone) << sdo_.error();
  EXPECT_EQ(sim_.ReadObject(5, 0x2000, 0), 0xCAFEF00Du);
  ASSERT_EQ(Read(0x2000, 0), SdoClient::State::kDone);
  EXPECT_EQ(sdo_.size(), 4u);
  EXPECT_EQ(sdo_.value_u32(), 0xCAFEF00Du);
  // A 2-byte object: command byte 0x2B.
  ASSERT_EQ(Write32(0x1017, 0, 250, 2), SdoClient::State::kDone);
  EXPECT_EQ(sim_.ReadObject(5, 0x1017, 0), 250u);
  ASSERT_EQ(Read(0x1000, 0), SdoClient::State::kDone);
  EXPECT_EQ(sdo_.value_u32() & 0xFFFF, 402u);
}

TEST_F(HalSdoTest, SegmentedDownloadAndUpload) {
  const char* label = "left arm, joint five";  // 20 bytes: three segments
  ASSERT_TRUE(sdo_.StartDownload(0x2001, 0, reinterpret_cast<const std::uint8_t*>(label),
                                 std::strlen(label), now_, 100'000)
                  .ok());
  ASSERT_EQ(Finish(), SdoClient::State::kDone) << sdo_.error();
  int segments = 0;
  for (const CanFrame& f : frames_) segments += f.id == 0x585 && (f.data[0] & 0xE0) == 0x20;
  EXPECT_EQ(segments, 3);
  ASSERT_EQ(Read(0x2001, 0), SdoClient::State::kDone) << sdo_.error();
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(sdo_.data()), sdo_.size()), label);
  ASSERT_EQ(Read(0x1008, 0), SdoClient::State::kDone);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(sdo_.data()), sdo_.size()),
            "sqgrasp-sim servo drive");
}

TEST_F(HalSdoTest, AbortsCarryCodeAndText) {
  EXPECT_EQ(Read(0x3000, 0), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortNoObject);
  EXPECT_STREQ(sdo_.error(),
               "node 5: SDO upload 0x3000:00 aborted by the node: 0x06020000 object does not "
               "exist in the object dictionary");
  EXPECT_EQ(Read(0x1018, 7), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortNoSubindex);
  EXPECT_EQ(Write32(0x1000, 0, 1), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortReadOnly);
  EXPECT_EQ(Write32(0x1017, 0, 1, 4), SdoClient::State::kFailed);  // u16 written as 4 bytes
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortLength);
  EXPECT_EQ(Write32(0x6060, 0, 3, 1), SdoClient::State::kFailed);  // velocity mode unsupported
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortRange);
}

TEST_F(HalSdoTest, SilentServerTimesOutAndIsAborted) {
  sim_.SetSdoSilent(5, true);
  ASSERT_TRUE(sdo_.StartUpload(0x1000, 0, now_, 50'000).ok());
  const std::int64_t t0 = now_;
  EXPECT_EQ(Finish(), SdoClient::State::kFailed);
  EXPECT_EQ(now_ - t0, 50'000);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortTimeout);
  EXPECT_NE(std::string(sdo_.error()).find("timed out: no reply within 50 ms"), std::string::npos);
  // The client told the server it gave up: request, then abort 0x05040000.
  CanFrame f;
  std::vector<CanFrame> sent;
  while (sniffer_->Receive(&f) == CanResult::kOk) {
    if (f.id == 0x605) sent.push_back(f);
  }
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[1].id, 0x605u);
  EXPECT_EQ(sent[1].data[0], 0x80);
  EXPECT_EQ(GetU32(sent[1].data + 4), canopen::kAbortTimeout);
  EXPECT_TRUE(sdo_.StartUpload(0x1000, 0, now_, 50'000).ok());  // usable again
}

TEST_F(HalSdoTest, PdoRemapNeedsDisableAndZeroCount) {
  // RPDO1 is enabled by default: its mapping is locked.
  EXPECT_EQ(Write32(0x1600, 0, 0, 1), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortDeviceState);
  ASSERT_EQ(Write32(0x1400, 1, 0x80000205), SdoClient::State::kDone);    // disable
  EXPECT_EQ(Write32(0x1600, 2, 0x607A0020), SdoClient::State::kFailed);  // count still 1
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortDeviceState);
  ASSERT_EQ(Write32(0x1600, 0, 0, 1), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1600, 1, 0x60400010), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1600, 2, 0x607A0020), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1600, 3, 0x10000020), SdoClient::State::kDone);  // 0x1000 is not mappable
  EXPECT_EQ(Write32(0x1600, 0, 3, 1), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortNotMappable);
  ASSERT_EQ(Write32(0x1600, 3, 0x607A0020), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1600, 4, 0x607A0020), SdoClient::State::kDone);
  EXPECT_EQ(Write32(0x1600, 0, 4, 1), SdoClient::State::kFailed);  // 112 bits > 64
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortPdoLength);
  ASSERT_EQ(Write32(0x1600, 0, 2, 1), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1400, 1, 0x205), SdoClient::State::kDone);  // enable
  // A valid PDO's COB-ID cannot move to another valid one.
  EXPECT_EQ(Write32(0x1400, 1, 0x206), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortRange);
}

TEST_F(HalSdoTest, NmtAndHeartbeat) {
  ASSERT_EQ(Write32(0x1017, 0, 50, 2), SdoClient::State::kDone);
  master_->Send(canopen::MakeNmt(canopen::kNmtStart, 5));
  frames_.clear();
  for (int i = 0; i < 200; ++i) {
    now_ += 1000;
    sim_.Update(now_);
    CanFrame f;
    while (master_->Receive(&f) == CanResult::kOk) frames_.push_back(f);
  }
  int heartbeats = 0;
  for (const CanFrame& f : frames_) {
    if (f.id != 0x705) continue;
    ++heartbeats;
    EXPECT_EQ(f.data[0], canopen::kNmtOperational);
  }
  EXPECT_EQ(heartbeats, 4);  // every 50 ms over 200 ms
  master_->Send(canopen::MakeNmt(canopen::kNmtStop, 0));
  sim_.Update(now_ += 1000);
  EXPECT_EQ(sim_.nmt_state(5), canopen::kNmtStopped);
  // A stopped node answers no SDO.
  EXPECT_TRUE(sdo_.StartUpload(0x1000, 0, now_, 20'000).ok());
  EXPECT_EQ(Finish(), SdoClient::State::kFailed);
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortTimeout);
  master_->Send(canopen::MakeNmt(canopen::kNmtResetCommunication, 5));
  sim_.Update(now_ += 1000);
  CanFrame f;
  bool boot_up = false;
  while (master_->Receive(&f) == CanResult::kOk) boot_up |= f.id == 0x705 && f.data[0] == 0;
  EXPECT_TRUE(boot_up);
  EXPECT_EQ(sim_.nmt_state(5), canopen::kNmtPreOp);
  EXPECT_EQ(sim_.ReadObject(5, 0x1017, 0), 0u);  // communication objects back to defaults
}

// CiA 402's command table: enable operation (0x000F) in Ready to switch on is switch on
// and then enable operation, in one command.
TEST_F(HalSdoTest, EnableOperationInReadyToSwitchOnEnables) {
  using cia402::State;
  ASSERT_EQ(Write32(cia402::kControlword, 0, 0x06, 2), SdoClient::State::kDone);
  sim_.Update(now_ += 1000);
  ASSERT_EQ(sim_.drive_state(5), State::kReadyToSwitchOn);
  ASSERT_EQ(Write32(cia402::kControlword, 0, 0x0F, 2), SdoClient::State::kDone);
  sim_.Update(now_ += 1000);
  EXPECT_EQ(sim_.drive_state(5), State::kOperationEnabled);
}

// TPDOs answer no remote request: bit 30 of their COB-IDs is set and stays set.
TEST_F(HalSdoTest, TpdoCobIdsSayNoRtr) {
  for (std::uint8_t k = 0; k < 4; ++k) {
    EXPECT_NE(sim_.ReadObject(5, static_cast<std::uint16_t>(0x1800 + k), 1) & 0x40000000u, 0u);
  }
  EXPECT_EQ(Write32(0x1801, 1, 0x80000285u), SdoClient::State::kFailed);  // bit 30 clear
  EXPECT_EQ(sdo_.abort_code(), canopen::kAbortRange);
  EXPECT_EQ(Write32(0x1801, 1, 0xC0000285u), SdoClient::State::kDone);
}

// What losing the master does, as 0x6007 says (0 nothing, 1 fault, 2 disable voltage, 3
// quick stop) or as a fixed reaction: on NMT stop and on the master's heartbeat lost.
TEST_F(HalSdoTest, AbortConnectionReaction) {
  using cia402::State;
  auto enable = [&] {
    master_->Send(canopen::MakeNmt(canopen::kNmtStart, 5));
    sim_.Update(now_ += 1000);
    for (std::uint16_t cw : {0x06, 0x07, 0x0F}) {
      ASSERT_EQ(Write32(cia402::kControlword, 0, cw, 2), SdoClient::State::kDone);
      sim_.Update(now_ += 1000);
    }
    ASSERT_EQ(sim_.drive_state(5), State::kOperationEnabled);
  };
  auto nmt_stop = [&] {
    master_->Send(canopen::MakeNmt(canopen::kNmtStop, 0));
    for (int i = 0; i < 500; ++i) sim_.Update(now_ += 1000);
    const State s = sim_.drive_state(5);
    // Back to a known state for the next case.
    master_->Send(canopen::MakeNmt(canopen::kNmtResetNode, 5));
    sim_.Update(now_ += 1000);
    sim_.Update(now_ += 1000);
    return s;
  };
  EXPECT_EQ(sim_.ReadObject(5, 0x6007, 0), 1u);  // the default: fault
  enable();
  EXPECT_EQ(nmt_stop(), State::kFault);
  for (const auto& [code, want] : {std::pair<std::uint32_t, State>{0, State::kOperationEnabled},
                                   {2, State::kSwitchOnDisabled},
                                   {3, State::kSwitchOnDisabled}}) {
    SCOPED_TRACE(code);
    ASSERT_EQ(Write32(0x6007, 0, code, 2), SdoClient::State::kDone);
    enable();
    EXPECT_EQ(nmt_stop(), want);
  }
  // A fixed "none" ignores 0x6007 = 3.
  sim_.SetAbortReaction(5, cia402::kAbortNone);
  ASSERT_EQ(Write32(0x6007, 0, 3, 2), SdoClient::State::kDone);
  enable();
  EXPECT_EQ(nmt_stop(), State::kOperationEnabled);
  // The master's heartbeat lost (consumer 100 ms), with 0x6007 = 3 followed again.
  sim_.SetAbortReaction(5, -1);
  ASSERT_EQ(Write32(0x6007, 0, 3, 2), SdoClient::State::kDone);
  ASSERT_EQ(Write32(0x1016, 1, canopen::ConsumerHeartbeat(127, 100)), SdoClient::State::kDone);
  enable();
  master_->Send(canopen::MakeHeartbeat(127, canopen::kNmtOperational));
  for (int i = 0; i < 50; ++i) sim_.Update(now_ += 1000);
  EXPECT_EQ(sim_.drive_state(5), State::kOperationEnabled);
  for (int i = 0; i < 500; ++i) sim_.Update(now_ += 1000);
  EXPECT_EQ(sim_.drive_state(5), State::kSwitchOnDisabled);  // quick stop, then stopped
}

// Every transition of the CiA 402 power state machine in the simulator, commanded by SDO
// writes of the controlword (the figure's numbering in the comments).
TEST_F(HalSdoTest, EveryCia402Transition) {
  using cia402::State;
  auto cw = [&](std::uint16_t v) {
    ASSERT_EQ(Write32(cia402::kControlword, 0, v, 2), SdoClient::State::kDone) << sdo_.error();
    sim_.Update(now_ += 1000);
  };
  auto state = [&] { return sim_.drive_state(5); };
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 1: after boot
  cw(0x06);
  EXPECT_EQ(state(), State::kReadyToSwitchOn);  // 2
  cw(0x07);
  EXPECT_EQ(state(), State::kSwitchedOn);  // 3
  cw(0x0F);
  EXPECT_EQ(state(), State::kOperationEnabled);  // 4
  cw(0x07);
  EXPECT_EQ(state(), State::kSwitchedOn);  // 5
  cw(0x06);
  EXPECT_EQ(state(), State::kReadyToSwitchOn);  // 6
  cw(0x00);
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 7
  cw(0x06);
  cw(0x07);
  cw(0x0F);
  cw(0x06);
  EXPECT_EQ(state(), State::kReadyToSwitchOn);  // 8
  cw(0x07);
  cw(0x0F);
  cw(0x00);
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 9
  cw(0x06);
  cw(0x07);
  cw(0x02);
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 10
  // The ramps of 11-12 and 13-14 need a moving motor: a profile position move.
  ASSERT_EQ(Write32(cia402::kModesOfOperation, 0, 1, 1), SdoClient::State::kDone);
  auto start_moving = [&] {
    cw(0x06);
    cw(0x07);
    cw(0x0F);
    ASSERT_EQ(Write32(cia402::kTargetPosition, 0, 100000000), SdoClient::State::kDone);
    cw(0x3F);  // new set-point, change immediately
    for (int i = 0; i < 50; ++i) sim_.Update(now_ += 1000);
  };
  start_moving();
  cw(0x02);
  EXPECT_EQ(state(), State::kQuickStopActive);  // 11
  for (int i = 0; i < 2000; ++i) sim_.Update(now_ += 1000);
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 12: stopped, quick stop option 2
  start_moving();
  sim_.InjectOverCurrent(5, State::kOperationEnabled);
  sim_.Update(now_ += 1000);
  EXPECT_EQ(state(), State::kFaultReactionActive);  // 13
  for (int i = 0; i < 2000; ++i) sim_.Update(now_ += 1000);
  EXPECT_EQ(state(), State::kFault);                // 14
  EXPECT_EQ(sim_.ReadObject(5, 0x1001, 0), 0x03u);  // generic + current
  cw(0x0F);
  EXPECT_EQ(state(), State::kFault);  // no way out but a reset edge
  cw(0x80);
  EXPECT_EQ(state(), State::kSwitchOnDisabled);  // 15
  EXPECT_EQ(sim_.ReadObject(5, 0x1001, 0), 0u);
}

TEST(HalCanopenCodecTest, EmcyDecoding) {
  CanFrame f = canopen::MakeEmcy(3, 0x2310, 0x03);
  canopen::Emcy e;
  ASSERT_TRUE(canopen::DecodeEmcy(f, &e));
  EXPECT_EQ(f.id, 0x083u);
  EXPECT_EQ(e.code, 0x2310);
  EXPECT_EQ(e.error_register, 0x03);
  EXPECT_STREQ(canopen::EmcyText(0x2310), "over-current (continuous)");
  EXPECT_STREQ(canopen::EmcyText(0x8130), "life guard or heartbeat error");
  EXPECT_STREQ(canopen::EmcyText(0x2399), "current, device output side");  // by class
  EXPECT_STREQ(canopen::EmcyText(0x4455), "temperature");
  CanFrame short_frame;
  short_frame.dlc = 2;
  EXPECT_FALSE(canopen::DecodeEmcy(short_frame, &e));
}

TEST(HalCanopenCodecTest, StatuswordStates) {
  using cia402::State;
  struct Case {
    std::uint16_t sw;
    State state;
  } cases[] = {
      {0x0000, State::kNotReadyToSwitchOn},
      {0x0040, State::kSwitchOnDisabled},
      {0x0060, State::kSwitchOnDisabled},
      {0x0021, State::kReadyToSwitchOn},
      {0x0231, State::kReadyToSwitchOn},
      {0x0233, State::kSwitchedOn},
      {0x1637, State::kOperationEnabled},
      {0x0007, State::kQuickStopActive},
      {0x000F, State::kFaultReactionActive},
      {0x0008, State::kFault},
      {0x0218, State::kFault},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(cia402::DecodeStatusword(c.sw), c.state) << std::hex << c.sw;
  }
  for (State s : {State::kSwitchOnDisabled, State::kReadyToSwitchOn, State::kSwitchedOn,
                  State::kOperationEnabled, State::kQuickStopActive, State::kFault}) {
    EXPECT_EQ(cia402::DecodeStatusword(cia402::StatuswordFor(s)), s);
  }
}

TEST(HalCanopenCodecTest, ControlwordTowardEachGoal) {
  using cia402::Goal;
  using cia402::State;
  EXPECT_EQ(cia402::ControlwordToward(State::kSwitchOnDisabled, Goal::kEnabled), 0x06);
  EXPECT_EQ(cia402::ControlwordToward(State::kReadyToSwitchOn, Goal::kEnabled), 0x07);
  EXPECT_EQ(cia402::ControlwordToward(State::kSwitchedOn, Goal::kEnabled), 0x0F);
  EXPECT_EQ(cia402::ControlwordToward(State::kOperationEnabled, Goal::kEnabled), 0x0F);
  EXPECT_EQ(cia402::ControlwordToward(State::kQuickStopActive, Goal::kEnabled), 0x00);
  EXPECT_EQ(cia402::ControlwordToward(State::kOperationEnabled, Goal::kReady), 0x06);
  EXPECT_EQ(cia402::ControlwordToward(State::kOperationEnabled, Goal::kQuickStop), 0x02);
  EXPECT_EQ(cia402::ControlwordToward(State::kOperationEnabled, Goal::kDisabled), 0x00);
  using C = cia402::Command;
  EXPECT_EQ(cia402::DecodeControlword(0x06), C::kShutdown);
  EXPECT_EQ(cia402::DecodeControlword(0x07), C::kSwitchOn);
  EXPECT_EQ(cia402::DecodeControlword(0x0F), C::kEnableOperation);
  EXPECT_EQ(cia402::DecodeControlword(0x3F), C::kEnableOperation);  // with PP bits
  EXPECT_EQ(cia402::DecodeControlword(0x02), C::kQuickStop);
  EXPECT_EQ(cia402::DecodeControlword(0x00), C::kDisableVoltage);
}

}  // namespace
}  // namespace sqgrasp::hal
