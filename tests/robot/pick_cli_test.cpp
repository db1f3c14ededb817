// `sqgrasp pick` run as a process: a synthetic scene to a placed object on the mock HAL,
// the shared real cloud with config/sim.yaml (the drive simulator process over UDP), the
// in-process drive simulator (Hil: the CANopen master against the simulated drives, whose
// gripper closes on the scene's true shapes), and bad input (one line, exit 2).
#include <gtest/gtest.h>

#include <string>

#include "cli_runner.hpp"

namespace {

using sqgrasp::testing::CountOf;
using sqgrasp::testing::LastLine;
using sqgrasp::testing::RunSqgrasp;

TEST(PickSequenceCli, SyntheticSceneIsPlacedOnTheMockHal) {
  const auto r = RunSqgrasp("pick --seed 3 --objects 4");
  ASSERT_EQ(r.exit_code, 0) << r.err << LastLine(r.out);
  for (const char* state : {"startup", "perceive", "choose", "to_pregrasp", "approach", "close",
                            "check", "lift", "to_place", "open", "home", "placed"}) {
    EXPECT_GE(CountOf(r.out, std::string("\"state\": \"") + state + "\""), 1) << state;
  }
  EXPECT_NE(LastLine(r.out).find("\"outcome\": \"placed\""), std::string::npos);
  EXPECT_NE(LastLine(r.out).find("\"simulated_gripper\": \"ground truth\""), std::string::npos);
}

// The done-when command: config/sim.yaml runs the pick against the drive simulator
// process over the UDP bus, the simulated gripper closing on the fitted superquadrics.
TEST(PickSequenceCli, SharedRealCloudWithSimConfig) {
  const auto r = RunSqgrasp(std::string("pick --input ") + SQGRASP_DATA_DIR +
                            "/milk_cartoon_all_small_clorox.pcd --config " + SQGRASP_SOURCE_DIR +
                            "/config/sim.yaml");
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.err << LastLine(r.out);
  EXPECT_NE(LastLine(r.out).find("\"hal\": \"drive simulator\""), std::string::npos)
      << LastLine(r.out);
  EXPECT_NE(LastLine(r.out).find("\"simulated_gripper\": \"perceived\""), std::string::npos);
}

// --hal sim: the CANopen master against the in-process simulator, whose gripper the
// simulated world tells what it closes on: the synthetic scene is placed.
TEST(HilDriveSim, InProcessSimulatorPlacesTheSyntheticScene) {
  const auto r = RunSqgrasp("pick --seed 3 --objects 4 --hal sim");
  ASSERT_EQ(r.exit_code, 0) << r.err << LastLine(r.out);
  EXPECT_NE(LastLine(r.out).find("\"hal\": \"drive simulator\""), std::string::npos)
      << LastLine(r.out);
  EXPECT_NE(LastLine(r.out).find("\"simulated_gripper\": \"ground truth\""), std::string::npos);
}

TEST(PickSequenceCli, BadInputIsOneLineAndExitTwo) {
  for (const char* args : {"pick --seed 3 --hal bogus", "pick", "pick --input /nonexistent.pcd",
                           "pick --seed 3 --input x.pcd"}) {
    const auto r = RunSqgrasp(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(CountOf(r.err, "\n"), 1) << args << ": " << r.err;
  }
}

TEST(PickSequenceCli, BadConfigurationNamesTheKey) {
  const struct {
    const char* yaml;
    const char* key;
  } cases[] = {
      {"pick:\n  max_attempts: 0\n", "pick.max_attempts"},
      {"arm:\n  a: [0.0, -0.425, -0.3922, 0.0, 0.02, 0.0]\n", "arm.solver"},  // not UR-shaped
      {"arm:\n  max_velocity: [9.0, 3.14, 3.14, 3.14, 3.14, 3.14]\n", "arm.max_velocity"},
      {"pick:\n  home_joints: [0.0, 0.0, 4.0, 0.0, 0.0, 0.0]\n", "pick.home_joints"},
  };
  for (const auto& c : cases) {
    const std::string path = sqgrasp::testing::TempDir() + "/bad_pick.yaml";
    sqgrasp::testing::Spit(path, c.yaml);
    const auto r = RunSqgrasp("pick --seed 3 --config " + path);
    EXPECT_EQ(r.exit_code, 2) << c.yaml;
    EXPECT_EQ(CountOf(r.err, "\n"), 1) << r.err;
    EXPECT_NE(r.err.find(c.key), std::string::npos) << c.key << ": " << r.err;
  }
}

}  // namespace
