// PNG writer and reader: round trips of 8-bit RGB and 16-bit grey, fixed bytes, errors.
#include "sqgrasp/io/png.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace sqgrasp::io {
namespace {

std::vector<Rgb> Gradient(int w, int h) {
  std::vector<Rgb> px(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      px[v * w + u] = Rgb{static_cast<std::uint8_t>(u * 7), static_cast<std::uint8_t>(v * 3),
                          static_cast<std::uint8_t>((u + v) & 0xff)};
  return px;
}

TEST(Png, RgbRoundTrip) {
  const int w = 37, h = 21;
  const std::vector<Rgb> px = Gradient(w, h);
  const std::string bytes = EncodePngRgb(w, h, px);
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  const PngImage image = DecodePng(bytes, "mem");
  ASSERT_EQ(image.width, w);
  ASSERT_EQ(image.height, h);
  ASSERT_EQ(image.channels, 3);
  ASSERT_EQ(image.bit_depth, 8);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Rgb& c = px[v * w + u];
      ASSERT_EQ(image.at(u, v, 0), c.r);
      ASSERT_EQ(image.at(u, v, 1), c.g);
      ASSERT_EQ(image.at(u, v, 2), c.b);
    }
}

TEST(Png, Gray16RoundTripKeepsFullRange) {
  const int w = 64, h = 9;
  std::vector<std::uint16_t> px(w * h);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint16_t>(i * 1021 + 3);
  px[0] = 0;
  px[1] = 65535;
  px[2] = 256;  // a value whose low byte is zero: catches a byte-order slip
  const PngImage image = DecodePng(EncodePngGray16(w, h, px), "mem");
  ASSERT_EQ(image.channels, 1);
  ASSERT_EQ(image.bit_depth, 16);
  ASSERT_EQ(image.samples, px);
}

TEST(Png, SamePixelsGiveSameBytes) {
  const std::vector<Rgb> px = Gradient(50, 40);
  EXPECT_EQ(EncodePngRgb(50, 40, px), EncodePngRgb(50, 40, px));
  std::vector<Rgb> other = px;
  other[17].g ^= 1;
  EXPECT_NE(EncodePngRgb(50, 40, px), EncodePngRgb(50, 40, other));
}

TEST(Png, FileWriteAndRead) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("sqgrasp_png_test_" + std::to_string(::getpid()) + ".png"))
                               .string();
  std::vector<std::uint16_t> labels(640 * 480, 0);
  labels[1000] = 3;
  WritePngGray16(path, 640, 480, labels);
  const PngImage image = ReadPngFile(path);
  std::remove(path.c_str());
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 480);
  EXPECT_EQ(image.at(1000 % 640, 1000 / 640), 3);
  EXPECT_EQ(image.samples, labels);
}

// Both writers refuse a symbolic link at the path they are given (a link planted in an
// output folder), in one line naming the path, and leave the link's target as it was.
TEST(Png, WritersRefuseASymbolicLinkAndLeaveItsTarget) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("sqgrasp_png_link_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string target = (dir / "target.txt").string();
  const std::string link = (dir / "picture.png").string();
  {
    std::FILE* f = std::fopen(target.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("untouched", f);
    std::fclose(f);
  }
  fs::create_symlink("target.txt", link);
  try {
    WritePngRgb(link, 4, 4, Gradient(4, 4));
    ADD_FAILURE() << "wrote through the link";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()), link + ": a symbolic link, not written through");
  }
  PngWriter writer(4, 4);
  const std::vector<Rgb> pixels = Gradient(4, 4);
  const Status s = writer.WriteFile(link.c_str(), 4, 4, pixels.data());
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(std::string(s.reason()), link + ": a symbolic link, not written through");
  EXPECT_EQ(fs::file_size(target), 9u);
  EXPECT_TRUE(fs::is_symlink(link));
  fs::remove_all(dir);
}

TEST(Png, ErrorsAreOneLineWithTheName) {
  EXPECT_THROW(EncodePngRgb(10, 10, std::vector<Rgb>(99)), FormatError);
  EXPECT_THROW(EncodePngGray16(0, 10, {}), FormatError);
  try {
    DecodePng("not a png at all", "junk.png");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("junk.png: ", 0), 0u) << e.what();
  }
  std::string bytes = EncodePngRgb(30, 30, Gradient(30, 30));
  EXPECT_THROW(DecodePng(bytes.substr(0, bytes.size() / 2), "half.png"), FormatError);
  bytes[bytes.size() / 2] ^= 0x55;  // breaks the zlib stream or a CRC
  EXPECT_THROW(DecodePng(bytes, "flipped.png"), FormatError);
  EXPECT_THROW(ReadPngFile("/nonexistent/dir/x.png"), FormatError);
}

}  // namespace
}  // namespace sqgrasp::io
