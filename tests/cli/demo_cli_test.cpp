// `sqgrasp demo`, the README's main job: it runs, finds the table and the objects of the
// built-in scene, and says the same thing every time (but for its timing).
#include <gtest/gtest.h>

#include <string>

#include "cli_runner.hpp"

namespace sqgrasp {
namespace {

using testing::CountOf;
using testing::RunSqgrasp;

// The output without its timing_ms object (the only part that varies between runs).
std::string WithoutTiming(const std::string& out) {
  const std::size_t at = out.find("\"timing_ms\"");
  if (at == std::string::npos) return out;
  return out.substr(0, at) + out.substr(out.find('}', at));
}

double NumberAfter(const std::string& out, const std::string& key) {
  const std::size_t at = out.find("\"" + key + "\": ");
  if (at == std::string::npos) return -1.0;
  return std::stod(out.substr(at + key.size() + 4));
}

TEST(DemoCliTest, FindsTheTableAndEveryObjectDeterministically) {
  const testing::CommandResult a = RunSqgrasp("demo");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_TRUE(a.err.empty()) << a.err;
  EXPECT_NE(a.out.find("\"schema\": \"sqgrasp/1\""), std::string::npos);
  EXPECT_NE(a.out.find("\"frame\": \"world\""), std::string::npos);
  const double plane_error = NumberAfter(a.out, "plane_error_deg");
  EXPECT_GE(plane_error, 0.0);
  EXPECT_LT(plane_error, 1.0);
  // Five objects in the demo scene, each with a detection and a fitted superquadric.
  EXPECT_EQ(CountOf(a.out, "\"truth\": "), 5 + 1);  // + the best grasp's
  EXPECT_EQ(CountOf(a.out, "\"detection\": null"), 0);
  EXPECT_EQ(CountOf(a.out, "\"superquadric\": {"), 5);
  EXPECT_NE(a.out.find("\"executed_on_truth\""), std::string::npos);

  const testing::CommandResult b = RunSqgrasp("demo");
  ASSERT_EQ(b.exit_code, 0);
  EXPECT_EQ(WithoutTiming(a.out), WithoutTiming(b.out));
}

TEST(DemoCliTest, OtherSeedsAndBadFlags) {
  const testing::CommandResult r = RunSqgrasp("demo --seed 3 --objects 8 --camera-frame");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"frame\": \"camera\""), std::string::npos);
  EXPECT_EQ(CountOf(r.out, "\"kind\": "), 8 + 1);
  const testing::CommandResult bad = RunSqgrasp("demo --objects 0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(CountOf(bad.err, "\n"), 1) << bad.err;
  EXPECT_NE(bad.err.find("--objects"), std::string::npos);
  EXPECT_EQ(RunSqgrasp("demo --frobnicate").exit_code, 2);
}

}  // namespace
}  // namespace sqgrasp
