// ConfiguredBus, the bus a HalConfig names: the in-process bus with the simulator (the
// master configures every node through it on a simulated clock), the loopback UDP bus on
// an ephemeral port, the candump log around either, and the errors of each backend as
// its one readable line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "canopen/canopen_hal.hpp"
#include "sqgrasp/hal/transport_factory.hpp"

namespace sqgrasp::hal {
namespace {

TEST(HalTransportsTest, InprocCarriesTheSimulatorOfTheConfiguredNodes) {
  HalConfig c;
  c.transport = "inproc";
  ConfiguredBus bus;
  ASSERT_TRUE(bus.Open(c).ok());
  EXPECT_EQ(bus.description(), "inproc bus with the simulator in this process");
  EXPECT_EQ(bus.udp_local_port(), 0);
  ASSERT_NE(bus.transport(), nullptr);
  CanopenHal hal(c, bus.transport());
  std::int64_t now = 0;
  ASSERT_TRUE(hal.Configure(now).ok());
  while (hal.state() == HalState::kConfiguring && now < 5'000'000) {
    now += 1000;
    bus.Tick(now);
    (void)hal.Update(now);
  }
  EXPECT_EQ(hal.state(), HalState::kInactive);
  EXPECT_EQ(hal.node_count(), 7);
}

TEST(HalTransportsTest, UdpBindsAnEphemeralPortAndSaysWhich) {
  HalConfig c;
  c.transport = "udp";
  ConfiguredBus bus;
  ASSERT_TRUE(bus.Open(c).ok());
  EXPECT_GT(bus.udp_local_port(), 0);
  EXPECT_EQ(bus.description(), "udp 127.0.0.1:" + std::to_string(bus.udp_local_port()));
  // A second bus on the same port is refused with the backend's reason.
  HalConfig taken = c;
  taken.udp_port = bus.udp_local_port();
  ConfiguredBus second;
  const Status s = second.Open(taken);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.reason()).find("cannot bind 127.0.0.1:"), std::string::npos)
      << s.reason();
  EXPECT_EQ(second.transport(), nullptr);
}

TEST(HalTransportsTest, FrameLogWrapsTheTransport) {
  const std::string path =
      ::testing::TempDir() + "/hal_transports_" + std::to_string(getpid()) + ".log";
  HalConfig c;
  c.transport = "inproc";
  c.frame_log = path;
  ConfiguredBus bus;
  ASSERT_TRUE(bus.OpenTransport(c).ok());
  CanTransport* raw = bus.transport();
  ASSERT_TRUE(bus.OpenFrameLog(c).ok());
  EXPECT_NE(bus.transport(), raw);
  EXPECT_EQ(bus.description(), "inproc bus with the simulator in this process, frame log " + path);
  CanFrame f;
  f.id = 0x080;  // SYNC
  ASSERT_EQ(bus.transport()->Send(f), CanResult::kOk);
  std::ifstream in(path);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_NE(line.find(") inproc 080#"), std::string::npos) << line;
  std::remove(path.c_str());
}

TEST(HalTransportsTest, ErrorsAreTheBackendsOneLine) {
  HalConfig log;
  log.transport = "inproc";
  log.frame_log = "/nonexistent-dir/x.log";
  ConfiguredBus a;
  Status s = a.Open(log);
  EXPECT_FALSE(s.ok());
  EXPECT_STREQ(s.reason(),
               "frame log /nonexistent-dir/x.log: cannot create (No such file or directory)");

  HalConfig can;
  can.transport = "socketcan";
  can.interface = "sqgraspnone0";
  ConfiguredBus b;
  s = b.Open(can);
  EXPECT_FALSE(s.ok());
  const std::string why = s.reason();
  EXPECT_EQ(why.rfind("socketcan sqgraspnone0: ", 0), 0u) << why;
  EXPECT_TRUE(why.find("the kernel has no CAN support") != std::string::npos ||
              why.find("no such CAN interface") != std::string::npos)
      << why;
}

}  // namespace
}  // namespace sqgrasp::hal
