// `sqgrasp detect`, run as a user runs it: on a labelled mOSD scene the --labels image
// holds the segmentation (object k's pixels are k + 1, as many as the JSON says), every
// object says whether it is in reach, and a label image that cannot be written is one
// stderr line and exit code 2.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "cli_runner.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"

namespace sqgrasp::testing {
namespace {

TEST(DetectCliTest, LabelsImageHoldsTheSegmentation) {
  const std::string pcd = testing::SharedData("mosd/learn0.pcd");
  const std::string png = TempDir() + "/detect_labels.png";
  const CommandResult r = RunSqgrasp("detect --input '" + pcd + "' --labels " + png);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::PngImage image = io::ReadPngFile(png);
  ASSERT_EQ(image.width, 640);
  ASSERT_EQ(image.height, 480);
  EXPECT_EQ(image.channels, 1);
  EXPECT_EQ(image.bit_depth, 16);
  std::map<int, int> pixels;
  for (std::uint16_t l : image.samples) ++pixels[l];
  const int objects = CountOf(r.out, "\"bbox_px\": ");
  ASSERT_GE(objects, 2);
  EXPECT_EQ(static_cast<int>(pixels.size()), objects + 1);  // and 0 for the rest
  EXPECT_EQ(CountOf(r.out, "\"in_reach\": true"), objects);
  for (int k = 1; k <= objects; ++k) {
    EXPECT_NE(r.out.find("\"pixels\": " + std::to_string(pixels[k]) + ","), std::string::npos)
        << "object " << k - 1 << " has " << pixels[k] << " pixels in the image";
  }
  // Each object's pixels are on the scene's labelled objects (mOSD: label >= 20).
  const io::PcdData data = io::ReadPcdFile(pcd);
  int on_objects = 0, segmented = 0;
  for (std::size_t i = 0; i < image.samples.size(); ++i) {
    if (image.samples[i] == 0) continue;
    ++segmented;
    on_objects += data.labels[i] >= 20;
  }
  EXPECT_GT(on_objects, 0.9 * segmented);
}

TEST(DetectCliTest, UnwritableLabelsIsOneLineAndExitTwo) {
  const CommandResult r = RunSqgrasp("detect --input '" + testing::SharedData("mosd/learn0.pcd") +
                                     "' --labels /nonexistent/dir/l.png");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountOf(r.err, "\n"), 1) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/dir/l.png"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace sqgrasp::testing
