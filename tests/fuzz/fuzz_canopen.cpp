// libFuzzer target: the CAN/CANopen decoders of hal/ (used read-only), fed frames a bus
// could carry. The first byte picks what is fuzzed:
//   0: the SDO client in an upload (expedited, segmented, abort, toggle errors)
//   1: the SDO client in a segmented download
//   2: the CANopen master (canopen/canopen_hal.hpp) booting, configuring and enabling the
//      arm: heartbeats, boot-ups, EMCY, SDO responses and TPDO feedback from any node
//   3: the CiA 402 drive simulator (its SDO server, NMT, SYNC and RPDOs)
//   4: the UDP bus's datagrams (udp/udp_can.hpp), sent over loopback as a peer would
//   5: EMCY decoding and the code texts
// A crash, a sanitizer report, a leak, a hang or a huge allocation is a finding; the
// decoders must also keep their contracts (sizes within bounds, texts never null).
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "canopen/canopen_hal.hpp"
#include "sim/drive_sim.hpp"
#include "sqgrasp/hal/canopen.hpp"
#include "sqgrasp/hal/hal_config.hpp"
#include "udp/udp_can.hpp"

namespace {

using namespace sqgrasp::hal;

void Check(bool ok) {
  if (!ok) std::abort();
}

// A bus whose received frames come from the fuzzer's bytes; sent frames are dropped.
class FuzzBus final : public CanTransport {
 public:
  FuzzBus(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  CanResult Send(const CanFrame& frame) override {
    Check(frame.dlc <= 8);
    ++sent_;
    return CanResult::kOk;
  }
  CanResult Receive(CanFrame* frame) override {
    if (pending_ == 0 || !Next(frame)) return CanResult::kEmpty;
    --pending_;
    return CanResult::kOk;
  }
  const char* last_error() const override { return ""; }
  const char* name() const override { return "fuzz"; }

  // Lets the next `n` frames through on Receive.
  void Allow(int n) { pending_ = n; }
  bool done() const { return pos_ >= size_; }
  // 12 bytes a frame: id (2, 11 bits), flags, dlc, 8 data bytes.
  bool Next(CanFrame* f) {
    if (size_ - pos_ < 4) {
      pos_ = size_;
      return false;
    }
    const std::uint8_t* p = data_ + pos_;
    *f = CanFrame{};
    f->id = (static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8) & 0x7ffu;
    f->flags = p[2] & (CanFrame::kRemote | CanFrame::kError);
    if (f->is_error()) f->id = p[0];
    f->dlc = static_cast<std::uint8_t>(p[3] % 9);
    const std::size_t n = std::min<std::size_t>(8, size_ - pos_ - 4);
    std::memcpy(f->data, p + 4, n);
    pos_ += 4 + n;
    return true;
  }
  std::size_t sent() const { return sent_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_{0};
  int pending_{0};
  std::size_t sent_{0};
};

void FuzzSdo(bool upload, const std::uint8_t* data, std::size_t size) {
  FuzzBus bus(data, size);
  canopen::SdoClient sdo;
  sdo.Bind(&bus, 3);
  std::int64_t now = 0;
  std::uint8_t payload[canopen::SdoClient::kMaxData];
  for (std::size_t i = 0; i < sizeof(payload); ++i) payload[i] = static_cast<std::uint8_t>(i);
  const std::size_t length = size > 0 ? 1 + data[0] % canopen::SdoClient::kMaxData : 8;
  const sqgrasp::Status started = upload
                                      ? sdo.StartUpload(0x1008, 0, now, 50000)
                                      : sdo.StartDownload(0x2000, 1, payload, length, now, 50000);
  Check(started.ok());
  CanFrame f;
  while (!bus.done()) {
    if (!bus.Next(&f)) break;
    // Mostly the server's replies, sometimes any node's frames.
    if ((f.id & 0x80u) == 0) f.id = canopen::kSdoTx + 3;
    now += f.data[7] % 8 * 10000;
    sdo.OnFrame(f, now);
    sdo.Update(now);
    Check(sdo.size() <= canopen::SdoClient::kMaxData);
    Check(sdo.error() != nullptr);
    if (!sdo.busy()) {
      // Start again, so that long inputs keep exercising transfers.
      const sqgrasp::Status again = (f.data[6] & 1) != 0
                                        ? sdo.StartUpload(0x1018, 1, now, 50000)
                                        : sdo.StartDownload(0x2000, 1, payload, length, now, 50000);
      Check(again.ok());
    }
  }
  (void)sdo.value_u32();
}

void FuzzMaster(const std::uint8_t* data, std::size_t size) {
  HalConfig config;  // six joints and a gripper, as config/sqgrasp.yaml
  FuzzBus bus(data, size);
  CanopenHal hal(config, &bus);
  std::int64_t now = 0;
  (void)hal.Configure(now);
  int cycles = 0;
  while (!bus.done() && cycles < 4096) {
    bus.Allow(1 + cycles % 3);
    now += config.sync_period_us;
    (void)hal.Update(now);
    if (cycles == 64) (void)hal.Activate(now);
    if (cycles == 128) {
      JointTargets t;
      t.count = hal.joint_count();
      (void)hal.SetJointTargets(t);
    }
    if (cycles == 256) (void)hal.QuickStop(now);
    ++cycles;
  }
  JointStates js;
  hal.ReadJointStates(&js);
  Check(js.count <= kMaxJoints);
  Fault faults[16];
  const int n = hal.ReadFaults(faults, 16);
  Check(n >= 0 && n <= 16);
  for (int i = 0; i < hal.node_count(); ++i) (void)hal.node(i);
  (void)hal.Shutdown(now);
}

void FuzzSimulator(const std::uint8_t* data, std::size_t size) {
  HalConfig config;
  FuzzBus bus(data, size);
  DriveSim sim(&bus);
  sim.AddNodesFromConfig(config, 0.05);
  std::int64_t now = 0;
  for (int cycles = 0; !bus.done() && cycles < 4096; ++cycles) {
    bus.Allow(1 + cycles % 4);
    now += 1000;
    sim.Update(now);
  }
}

void FuzzUdp(const std::uint8_t* data, std::size_t size) {
  static UdpCanTransport* bus = [] {
    auto* b = new UdpCanTransport();
    Check(b->Open(0, 0).ok());
    return b;
  }();
  static const int sender = ::socket(AF_INET, SOCK_DGRAM, 0);
  Check(sender >= 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  to.sin_port = htons(static_cast<std::uint16_t>(bus->local_port()));
  // Up to four datagrams: the input split at its first bytes' lengths.
  std::size_t pos = 0;
  for (int k = 0; k < 4 && pos < size; ++k) {
    const std::size_t n = std::min<std::size_t>(size - pos, 1 + data[pos] % 40);
    ++pos;
    const std::size_t len = std::min(n, size - pos);
    (void)::sendto(sender, data + pos, len, 0, reinterpret_cast<const sockaddr*>(&to), sizeof(to));
    pos += len;
  }
  CanFrame f;
  for (int guard = 0; guard < 8 && bus->Receive(&f) == CanResult::kOk; ++guard) {
    Check(f.dlc <= 8);
  }
  Check(bus->peer_count() <= UdpCanTransport::kMaxPeers);
  // Every datagram comes from the one sender, which the bus took as its peer.
  Check(bus->foreign() == 0);
}

void FuzzEmcy(const std::uint8_t* data, std::size_t size) {
  FuzzBus bus(data, size);
  CanFrame f;
  while (bus.Next(&f)) {
    canopen::Emcy e;
    if (canopen::DecodeEmcy(f, &e)) Check(canopen::EmcyText(e.code) != nullptr);
    std::uint32_t code = 0;
    std::memcpy(&code, f.data, 4);
    Check(canopen::SdoAbortText(code) != nullptr);
    Check(canopen::NmtStateName(f.data[0]) != nullptr);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t mode = data[0] % 6;
  ++data;
  --size;
  switch (mode) {
    case 0:
      FuzzSdo(true, data, size);
      break;
    case 1:
      FuzzSdo(false, data, size);
      break;
    case 2:
      FuzzMaster(data, size);
      break;
    case 3:
      FuzzSimulator(data, size);
      break;
    case 4:
      FuzzUdp(data, size);
      break;
    default:
      FuzzEmcy(data, size);
      break;
  }
  return 0;
}
