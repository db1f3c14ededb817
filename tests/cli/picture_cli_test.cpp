// Pictures from the command line (issue 16): `--png` of detect, demo and pick (a 640x480
// RGB image, the same bytes on a rerun, the timing only on request), `--ply` with the
// grippers of the decision, and the one-line errors of a cloud that has no image.
#include <gtest/gtest.h>

#include <string>

#include "cli_runner.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/ply.hpp"
#include "sqgrasp/io/png.hpp"

namespace sqgrasp {
namespace {

using testing::RunSqgrasp;
using testing::SharedData;
using testing::Slurp;
using testing::TempDir;

constexpr Rgb kBest{40, 230, 40};         // draw::kBestGraspColor
constexpr Rgb kBestLight{147, 242, 147};  // its lighter pre-grasp
constexpr Rgb kOther{250, 215, 30};       // draw::kGraspColor

int Count(const io::PlyData& ply, Rgb colour) {
  int n = 0;
  for (const Rgb& c : ply.colors) n += c == colour ? 1 : 0;
  return n;
}

bool HasColour(const io::PngImage& image, Rgb colour) {
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      if (image.at(u, v, 0) == colour.r && image.at(u, v, 1) == colour.g &&
          image.at(u, v, 2) == colour.b)
        return true;
    }
  }
  return false;
}

TEST(PictureCliTest, DetectDrawsTheMilkCloudTheSameEveryTime) {
  const std::string input = SharedData("milk_cartoon_all_small_clorox.pcd");
  const std::string a = TempDir() + "/milk_a.png";
  const std::string b = TempDir() + "/milk_b.png";
  const testing::CommandResult ra =
      RunSqgrasp("detect --input " + input + " --png " + a + " --png-rejected");
  ASSERT_EQ(ra.exit_code, 0) << ra.err;
  const testing::CommandResult rb =
      RunSqgrasp("detect --input " + input + " --png " + b + " --png-rejected");
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  const std::string bytes = Slurp(a);
  EXPECT_EQ(bytes, Slurp(b));
  const io::PngImage image = io::DecodePng(bytes, a);
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 480);
  EXPECT_EQ(image.channels, 3);
  EXPECT_EQ(image.bit_depth, 8);
  EXPECT_TRUE(HasColour(image, kBest));  // the frame's best grasp
  // The JSON does not change with --png.
  const testing::CommandResult plain = RunSqgrasp("detect --input " + input);
  ASSERT_EQ(plain.exit_code, 0);
  const auto no_timing = [](const std::string& out) {
    return out.substr(0, out.find("\"timing_ms\""));
  };
  EXPECT_EQ(no_timing(plain.out), no_timing(ra.out));
}

TEST(PictureCliTest, TimingOnlyOnRequest) {
  const std::string input = SharedData("table_scene_mug_stereo_textured.pcd");
  const std::string a = TempDir() + "/mug_a.png";
  const std::string b = TempDir() + "/mug_b.png";
  ASSERT_EQ(RunSqgrasp("detect --input " + input + " --png " + a).exit_code, 0);
  ASSERT_EQ(RunSqgrasp("detect --input " + input + " --png " + b + " --png-timing").exit_code, 0);
  const io::PngImage plain = io::ReadPngFile(a);
  const io::PngImage timed = io::ReadPngFile(b);
  ASSERT_EQ(plain.samples.size(), timed.samples.size());
  // Only the caption line (the top 13 rows) differs.
  int differ_below = 0;
  int differ_caption = 0;
  for (std::size_t i = 0; i < plain.samples.size(); ++i) {
    const bool caption = i / (640 * 3) < 13;
    if (plain.samples[i] != timed.samples[i]) ++(caption ? differ_caption : differ_below);
  }
  EXPECT_EQ(differ_below, 0);
  EXPECT_GT(differ_caption, 0);
}

TEST(PictureCliTest, DemoAndPickDrawTheirSyntheticFrames) {
  const std::string a = TempDir() + "/demo_a.png";
  const std::string b = TempDir() + "/demo_b.png";
  ASSERT_EQ(RunSqgrasp("demo --png " + a).exit_code, 0);
  ASSERT_EQ(RunSqgrasp("demo --png " + b).exit_code, 0);
  EXPECT_EQ(Slurp(a), Slurp(b));
  EXPECT_EQ(io::ReadPngFile(a).width, 640);
  const std::string p = TempDir() + "/pick.png";
  const testing::CommandResult pick = RunSqgrasp("pick --seed 3 --png " + p);
  EXPECT_NE(pick.exit_code, 2) << pick.err;
  const io::PngImage image = io::ReadPngFile(p);
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 480);
}

TEST(PictureCliTest, PlySceneHoldsTheGrippersOfTheDecision) {
  const std::string ply_path = TempDir() + "/mug.ply";
  const testing::CommandResult r = RunSqgrasp(
      "detect --input " + SharedData("table_scene_mug_stereo_textured.pcd") + " --ply " + ply_path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::PlyData ply = io::ReadPlyBuffer(Slurp(ply_path), ply_path);
  // Best gripper at the grasp (3 boxes) and the approach bar: 4 boxes of 8 corners; at the
  // pre-grasp 3 boxes; other accepted grasps 3 boxes each.
  EXPECT_EQ(Count(ply, kBest), 32);
  EXPECT_EQ(Count(ply, kBestLight), 24);
  EXPECT_EQ(Count(ply, kOther) % 24, 0);
  EXPECT_GT(Count(ply, kOther), 0);
}

TEST(PictureCliTest, CloudWithoutAnImageIsOneLineAndExitTwo) {
  const testing::CommandResult r =
      RunSqgrasp("detect --input " + SharedData("segmented_objects.pcd") + " --png " + TempDir() +
                 "/none.png");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--png"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const testing::CommandResult unwritable =
      RunSqgrasp("detect --input " + SharedData("milk_cartoon_all_small_clorox.pcd") +
                 " --png /nonexistent/dir/x.png");
  EXPECT_EQ(unwritable.exit_code, 2) << unwritable.err;
  EXPECT_EQ(std::count(unwritable.err.begin(), unwritable.err.end(), '\n'), 1) << unwritable.err;
}

}  // namespace
}  // namespace sqgrasp
