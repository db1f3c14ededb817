// CAN transports and the frame log: the ring buffer, the in-process bus and its fault
// injection, candump's log format, CAN over loopback UDP (bound to 127.0.0.1, hearing its
// one peer alone), and SocketCAN's report on a
// kernel without CAN support (with a vcan test where a kernel has vcan).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "alloc_counter.hpp"
#include "inproc/inproc_bus.hpp"
#include "socketcan/socketcan.hpp"
#include "sqgrasp/hal/frame_log.hpp"
#include "udp/udp_can.hpp"

namespace sqgrasp::hal {
namespace {

CanFrame Frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  for (std::uint8_t b : bytes) f.data[f.dlc++] = b;
  return f;
}

TEST(HalCanTest, RingIsFixedAndRefusesWhenFull) {
  Ring<int> r(3);
  EXPECT_TRUE(r.Push(1));
  EXPECT_TRUE(r.Push(2));
  EXPECT_TRUE(r.Push(3));
  EXPECT_FALSE(r.Push(4));
  int v = 0;
  ASSERT_TRUE(r.Pop(&v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(r.Push(4));
  sqgrasp::testing::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    r.Pop(&v);
    r.Push(i);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(r.size(), 3u);
}

TEST(HalCanTest, InprocBusDeliversToOthersOnly) {
  InprocBus bus(4, 8);
  auto* a = bus.Attach();
  auto* b = bus.Attach();
  auto* c = bus.Attach();
  ASSERT_EQ(a->Send(Frame(0x123, {1, 2})), CanResult::kOk);
  CanFrame f;
  EXPECT_EQ(a->Receive(&f), CanResult::kEmpty);  // no echo of one's own frames
  ASSERT_EQ(b->Receive(&f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.dlc, 2);
  EXPECT_EQ(f.data[1], 2);
  ASSERT_EQ(c->Receive(&f), CanResult::kOk);
  EXPECT_EQ(b->Receive(&f), CanResult::kEmpty);
}

TEST(HalCanTest, InprocBusInjectsFaults) {
  InprocBus bus(2, 4);
  auto* a = bus.Attach();
  auto* b = bus.Attach();
  CanFrame f;
  bus.DropFrames(0x700, 0x780, 2);  // the next two heartbeats are lost
  a->Send(Frame(0x701, {5}));
  a->Send(Frame(0x185, {1}));
  a->Send(Frame(0x702, {5}));
  a->Send(Frame(0x703, {5}));
  ASSERT_EQ(b->Receive(&f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x185u);
  ASSERT_EQ(b->Receive(&f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x703u);
  EXPECT_EQ(bus.frames_dropped(), 2u);
  InprocBus::FailSends(a, 1);
  EXPECT_EQ(a->Send(Frame(0x1, {})), CanResult::kError);
  EXPECT_NE(std::string(a->last_error()).find("injected"), std::string::npos);
  EXPECT_EQ(a->Send(Frame(0x1, {})), CanResult::kOk);
  InprocBus::Detach(b, true);
  b->Receive(&f);
  a->Send(Frame(0x2, {}));
  EXPECT_EQ(b->Receive(&f), CanResult::kEmpty);
  InprocBus::Detach(b, false);
  for (int i = 0; i < 6; ++i) a->Send(Frame(0x3, {}));
  EXPECT_EQ(b->overruns(), 2u);  // queue of 4
}

TEST(HalCanTest, CandumpLineFormat) {
  char line[96];
  FormatCandumpLine(Frame(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 1702380000123456, "can0",
                    line, sizeof(line));
  EXPECT_STREQ(line, "(1702380000.123456) can0 601#4000100000000000");
  FormatCandumpLine(Frame(0x080, {}), 5000001, "udp", line, sizeof(line));
  EXPECT_STREQ(line, "(5.000001) udp 080#");
  CanFrame ext = Frame(0x18FF0102, {0xAB});
  ext.flags = CanFrame::kExtended;
  FormatCandumpLine(ext, 0, "vcan0", line, sizeof(line));
  EXPECT_STREQ(line, "(0.000000) vcan0 18FF0102#AB");
  CanFrame rtr = Frame(0x701, {});
  rtr.flags = CanFrame::kRemote;
  FormatCandumpLine(rtr, 0, "can0", line, sizeof(line));
  EXPECT_STREQ(line, "(0.000000) can0 701#R");
  CanFrame err;
  err.flags = CanFrame::kError;
  err.id = kCanErrorBusOff;
  err.dlc = 8;
  FormatCandumpLine(err, 0, "can0", line, sizeof(line));
  EXPECT_STREQ(line, "(0.000000) can0 20000002#0000000000000000");
}

TEST(HalCanTest, CandumpLineRoundTrips) {
  CanFrame f;
  std::int64_t t = 0;
  ASSERT_TRUE(ParseCandumpLine("(1436509052.249713) can0 044#2A366C2BBA", &f, &t));
  EXPECT_EQ(t, 1436509052249713);
  EXPECT_EQ(f.id, 0x44u);
  EXPECT_EQ(f.dlc, 5);
  EXPECT_EQ(f.data[4], 0xBA);
  ASSERT_TRUE(ParseCandumpLine("(0.000001) can0 18FF0102#AB", &f, &t));
  EXPECT_EQ(f.flags, CanFrame::kExtended);
  EXPECT_FALSE(ParseCandumpLine("can0 123#00", &f, &t));
  EXPECT_FALSE(ParseCandumpLine("(1.0) can0 12#00", &f, &t));
}

std::int64_t FixedClock() { return 42000007; }

TEST(HalCanTest, FrameLogWritesEveryFrameBothWays) {
  InprocBus bus(2, 16);
  auto* a = bus.Attach();
  auto* b = bus.Attach();
  const std::string path =
      ::testing::TempDir() + "/hal_frame_log_" + std::to_string(getpid()) + ".log";
  {
    FrameLogTransport log(a, path, &FixedClock);
    ASSERT_TRUE(log.ok()) << log.last_error();
    ASSERT_EQ(log.Send(Frame(0x000, {0x01, 0x00})), CanResult::kOk);
    b->Send(Frame(0x705, {0x05}));
    CanFrame f;
    ASSERT_EQ(log.Receive(&f), CanResult::kOk);
    EXPECT_EQ(log.Receive(&f), CanResult::kEmpty);
    EXPECT_EQ(log.lines(), 2u);
  }
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "(42.000007) inproc 000#0100\n(42.000007) inproc 705#05\n");
  std::remove(path.c_str());
  FrameLogTransport bad(a, "/nonexistent-dir/x.log");
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.last_error()).find("/nonexistent-dir/x.log"), std::string::npos);
}

// A log that cannot be written fails the transport from then on, saying why; the frame
// itself still goes out.
TEST(HalCanTest, FrameLogThatCannotBeWrittenFailsTheTransport) {
  InprocBus bus;
  InprocBus::Endpoint* a = bus.Attach();
  InprocBus::Endpoint* b = bus.Attach();
  FrameLogTransport log(a, "/dev/full");
  ASSERT_TRUE(log.ok());
  CanFrame f;
  f.id = 0x181;
  f.dlc = 2;
  EXPECT_EQ(log.Send(f), CanResult::kError);
  EXPECT_STREQ(log.last_error(), "frame log /dev/full: write failed (No space left on device)");
  CanFrame got;
  EXPECT_EQ(b->Receive(&got), CanResult::kOk);
  EXPECT_EQ(log.Send(f), CanResult::kError);
  EXPECT_EQ(log.Receive(&got), CanResult::kError);
}

TEST(HalCanTest, UdpCarriesFramesBetweenEphemeralPorts) {
  UdpCanTransport master;
  ASSERT_TRUE(master.Open(0, 0).ok());
  ASSERT_GT(master.local_port(), 0);
  UdpCanTransport node;
  ASSERT_TRUE(node.Open(0, master.local_port()).ok());
  // The master learns the node's address from its first frame.
  ASSERT_EQ(node.Send(Frame(0x701, {0x00})), CanResult::kOk);
  CanFrame f;
  CanResult r = CanResult::kEmpty;
  for (int i = 0; i < 1000 && r == CanResult::kEmpty; ++i) {
    r = master.Receive(&f);
    if (r == CanResult::kEmpty) usleep(100);
  }
  ASSERT_EQ(r, CanResult::kOk);
  EXPECT_EQ(f.id, 0x701u);
  EXPECT_EQ(master.peer_count(), 1);
  CanFrame ext = Frame(0x1ABCDEF, {1, 2, 3, 4, 5, 6, 7, 8});
  ext.flags = CanFrame::kExtended;
  ASSERT_EQ(master.Send(ext), CanResult::kOk);
  r = CanResult::kEmpty;
  for (int i = 0; i < 1000 && r == CanResult::kEmpty; ++i) {
    r = node.Receive(&f);
    if (r == CanResult::kEmpty) usleep(100);
  }
  ASSERT_EQ(r, CanResult::kOk);
  EXPECT_EQ(f.id, 0x1ABCDEFu);
  EXPECT_EQ(f.flags, CanFrame::kExtended);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[7], 8);
}

// A datagram of the bus's format carrying `id`, sent from a socket bound to `from_addr`
// (port 0: ephemeral) to 127.0.0.1:to_port; returns the sender's port.
int SendDatagram(const char* from_addr, int from_port, int to_port, std::uint32_t id) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  EXPECT_GE(fd, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(from_port));
  EXPECT_EQ(inet_pton(AF_INET, from_addr, &a.sin_addr), 1);
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0) << from_addr;
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  std::uint8_t d[UdpCanTransport::kDatagramSize] = {'S', 'C', 1, 0};
  PutU32(d + 4, id);
  d[8] = 1;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<std::uint16_t>(to_port));
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::sendto(fd, d, sizeof(d), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to)),
            static_cast<ssize_t>(sizeof(d)));
  ::close(fd);
  return ntohs(a.sin_port);
}

// Receives until a frame or 100 ms without one.
CanResult ReceiveWithin(UdpCanTransport& bus, CanFrame* f) {
  CanResult r = CanResult::kEmpty;
  for (int i = 0; i < 1000 && r == CanResult::kEmpty; ++i) {
    r = bus.Receive(f);
    if (r == CanResult::kEmpty) usleep(100);
  }
  return r;
}

TEST(HalCanTest, UdpBindsLoopbackOnlyAndHearsItsPeerAlone) {
  UdpCanTransport bus;
  ASSERT_TRUE(bus.Open(0, 0).ok());
  sockaddr_in bound{};
  socklen_t len = sizeof(bound);
  ASSERT_EQ(::getsockname(bus.fd(), reinterpret_cast<sockaddr*>(&bound), &len), 0);
  EXPECT_EQ(bound.sin_addr.s_addr, htonl(INADDR_LOOPBACK)) << "bound to another address";
  // Before there is a peer, a sender on another loopback address is not one.
  SendDatagram("127.0.0.2", 0, bus.local_port(), 0x702);
  CanFrame f;
  EXPECT_EQ(ReceiveWithin(bus, &f), CanResult::kEmpty);
  EXPECT_EQ(bus.foreign(), 1u);
  EXPECT_EQ(bus.peer_count(), 0);
  // The first valid datagram from 127.0.0.1 makes its sender the peer.
  const int peer = SendDatagram("127.0.0.1", 0, bus.local_port(), 0x701);
  ASSERT_EQ(ReceiveWithin(bus, &f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x701u);
  EXPECT_EQ(bus.peer_count(), 1);
  // Another port on 127.0.0.1, another loopback address: dropped and counted, never decoded.
  SendDatagram("127.0.0.1", 0, bus.local_port(), 0x181);
  SendDatagram("127.0.0.3", peer, bus.local_port(), 0x182);
  EXPECT_EQ(ReceiveWithin(bus, &f), CanResult::kEmpty);
  EXPECT_EQ(bus.foreign(), 3u);
  EXPECT_EQ(bus.malformed(), 0u);
  EXPECT_EQ(bus.peer_count(), 1);
  // The peer itself is still heard.
  SendDatagram("127.0.0.1", peer, bus.local_port(), 0x183);
  ASSERT_EQ(ReceiveWithin(bus, &f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x183u);
}

TEST(HalCanTest, UdpWithAConfiguredPeerHearsNoOtherPort) {
  UdpCanTransport node;
  ASSERT_TRUE(node.Open(0, 0).ok());
  UdpCanTransport master;
  ASSERT_TRUE(master.Open(0, node.local_port()).ok());
  EXPECT_EQ(master.peer_count(), 1);
  SendDatagram("127.0.0.1", 0, master.local_port(), 0x701);
  CanFrame f;
  EXPECT_EQ(ReceiveWithin(master, &f), CanResult::kEmpty);
  EXPECT_EQ(master.foreign(), 1u);
  // The configured peer is heard once it sends.
  ASSERT_EQ(master.Send(Frame(0x000, {0x01, 0x00})), CanResult::kOk);
  ASSERT_EQ(ReceiveWithin(node, &f), CanResult::kOk);  // the node learns the master
  ASSERT_EQ(node.Send(Frame(0x705, {0x05})), CanResult::kOk);
  ASSERT_EQ(ReceiveWithin(master, &f), CanResult::kOk);
  EXPECT_EQ(f.id, 0x705u);
  EXPECT_EQ(master.foreign(), 1u);
}

TEST(HalCanTest, SocketCanReportsAKernelWithoutCan) {
  SocketCanTransport can;
  const Status s = can.Open("can0");
  if (s.ok()) GTEST_SKIP() << "this kernel has CAN support and a can0; nothing to report";
  const std::string why = s.reason();
  if (why.find("no such CAN interface") != std::string::npos) {
    GTEST_SKIP() << "this kernel has CAN support (no can0): " << why;
  }
  EXPECT_EQ(why,
            "socketcan can0: the kernel has no CAN support (socket(PF_CAN) failed: EAFNOSUPPORT); "
            "load the can and can_raw modules or use transport: udp");
  EXPECT_EQ(can.Send(Frame(0x1, {})), CanResult::kError);
  CanFrame f;
  EXPECT_EQ(can.Receive(&f), CanResult::kEmpty);
}

TEST(HalCanTest, SocketCanOnVcan) {
  SocketCanTransport a;
  const Status s = a.Open("vcan0");
  if (!s.ok()) {
    GTEST_SKIP() << "no vcan0 here (" << s.reason()
                 << "); on a kernel with vcan: ip link add dev vcan0 type vcan && ip link set "
                    "vcan0 up";
  }
  SocketCanTransport b;
  ASSERT_TRUE(b.Open("vcan0").ok());
  ASSERT_EQ(a.Send(Frame(0x181, {0x37, 0x02})), CanResult::kOk);
  CanFrame f;
  CanResult r = CanResult::kEmpty;
  for (int i = 0; i < 1000 && r == CanResult::kEmpty; ++i) {
    r = b.Receive(&f);
    if (r == CanResult::kEmpty) usleep(100);
  }
  ASSERT_EQ(r, CanResult::kOk);
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(f.data[0], 0x37);
}

}  // namespace
}  // namespace sqgrasp::hal
