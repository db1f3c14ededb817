// `sqgrasp info`, run as a user runs it: the real clouds give the right numbers as one JSON
// line; truncated, garbled or missing files give exactly one stderr line and exit code 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"

namespace sqgrasp::testing {
namespace {

std::string Quoted(const std::string& path) { return "'" + path + "'"; }

std::string Vec(const Point3f& p) {
  return "[" + io::FormatNumber(p.x()) + ", " + io::FormatNumber(p.y()) + ", " +
         io::FormatNumber(p.z()) + "]";
}

// The expected line, computed from the library rather than typed in, plus the README's
// numbers checked separately.
std::string ExpectedLine(const std::string& path) {
  const io::PcdData d = io::ReadPcdFile(path);
  const float inf = std::numeric_limits<float>::infinity();
  Point3f lo(inf, inf, inf);
  Point3f hi = -lo;
  std::size_t finite = 0;
  for (std::size_t i = 0; i < d.cloud.size(); ++i) {
    if (!IsFinite(d.cloud[i])) continue;
    ++finite;
    lo = lo.cwiseMin(d.cloud[i]);
    hi = hi.cwiseMax(d.cloud[i]);
  }
  std::string fields;
  for (const std::string& f : d.header.fields)
    fields += (fields.empty() ? "\"" : ", \"") + f + "\"";
  return "{\"schema\": \"sqgrasp/1\", \"file\": \"" + path +
         "\", \"width\": " + std::to_string(d.header.width) +
         ", \"height\": " + std::to_string(d.header.height) +
         ", \"organized\": " + (d.header.height > 1 ? "true" : "false") + ", \"encoding\": \"" +
         io::ToString(d.header.encoding) + "\", \"fields\": [" + fields +
         "], \"points\": " + std::to_string(d.header.points) +
         ", \"finite\": " + std::to_string(finite) +
         (finite > 0 ? ", \"bbox_min\": " + Vec(lo) + ", \"bbox_max\": " + Vec(hi)
                     : std::string(", \"bbox_min\": null, \"bbox_max\": null")) +
         "}\n";
}

void ExpectOneLineError(const CommandResult& r, const std::string& what) {
  EXPECT_FALSE(r.signalled);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n');
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
  EXPECT_EQ(r.err.rfind("sqgrasp info: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
}

TEST(InfoCliTest, RealCloudsPrintTheirNumbers) {
  struct Case {
    const char* file;
    const char* expect;
  };
  const Case cases[] = {
      {"milk_cartoon_all_small_clorox.pcd",
       "\"width\": 640, \"height\": 480, \"organized\": true, \"encoding\": \"binary_compressed\", "
       "\"fields\": [\"x\", \"y\", \"z\", \"rgba\"], \"points\": 307200, \"finite\": 241407, "},
      {"table_scene_mug_stereo_textured.pcd",
       "\"width\": 640, \"height\": 480, \"organized\": true, \"encoding\": \"binary_compressed\", "
       "\"fields\": [\"x\", \"y\", \"z\", \"rgba\"], \"points\": 307200, \"finite\": 209280, "},
      {"segmented_objects.pcd",
       "\"width\": 18884, \"height\": 1, \"organized\": false, \"encoding\": \"ascii\", "
       "\"fields\": [\"x\", \"y\", \"z\", \"rgb\"], \"points\": 18884, \"finite\": 18884, "},
  };
  for (const Case& c : cases) {
    const std::string path = testing::SharedData(c.file);
    const CommandResult r = RunSqgrasp("info " + Quoted(path));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_EQ(r.out, ExpectedLine(path));
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << r.out;
  }
  // The segmented objects lie between 0.739 and 0.908 m in front of the camera.
  const CommandResult seg =
      RunSqgrasp("info " + Quoted(testing::SharedData("segmented_objects.pcd")));
  EXPECT_NE(seg.out.find("\"bbox_min\": [-0.164953336, -0.245653331, 0.739000022], "
                         "\"bbox_max\": [0.227249533, 0.044879999, 0.908000052]}"),
            std::string::npos)
      << seg.out;
}

TEST(InfoCliTest, CloudWithoutFinitePointsHasNullBox) {
  const std::string path = TempDir() + "/empty.pcd";
  io::WritePcdFile(path, OrganizedCloud(4, 3, false), io::PcdEncoding::kBinary);
  const CommandResult r = RunSqgrasp("info " + Quoted(path));
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, ExpectedLine(path));
  EXPECT_NE(r.out.find("\"finite\": 0, \"bbox_min\": null, \"bbox_max\": null}"),
            std::string::npos);
}

TEST(InfoCliTest, TruncatedFileIsOneLineAndExitTwo) {
  const std::string milk = Slurp(testing::SharedData("milk_cartoon_all_small_clorox.pcd"));
  const std::string path = TempDir() + "/truncated.pcd";
  Spit(path, milk.substr(0, milk.size() / 2));
  ExpectOneLineError(RunSqgrasp("info " + Quoted(path)),
                     path + ": truncated binary_compressed data: LZF block of 2542902 bytes");
  Spit(path, milk.substr(0, 150));  // inside the header
  ExpectOneLineError(RunSqgrasp("info " + Quoted(path)), path + ": ");
}

TEST(InfoCliTest, GarbledFilesAreOneLineAndExitTwo) {
  std::string noise(4096, '\0');
  std::uint64_t s = 7;
  for (char& c : noise) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    c = static_cast<char>(s >> 56);
  }
  const std::string path = TempDir() + "/garbled.pcd";
  Spit(path, noise);
  ExpectOneLineError(RunSqgrasp("info " + Quoted(path)), path + ": ");
  // A sound header over a garbled LZF block.
  const std::string milk = Slurp(testing::SharedData("milk_cartoon_all_small_clorox.pcd"));
  std::string bad = milk;
  const std::size_t header_end = milk.find("DATA binary_compressed\n");
  ASSERT_NE(header_end, std::string::npos);
  const std::size_t data = header_end + 23 + 8;
  ASSERT_LT(data + 64, milk.size());
  for (std::size_t i = data; i < data + 64; ++i) bad[i] = '\xff';
  Spit(path, bad);
  ExpectOneLineError(RunSqgrasp("info " + Quoted(path)), path + ": bad LZF stream");
  // Text that is not a PCD.
  Spit(path, "hello\nworld\n");
  ExpectOneLineError(RunSqgrasp("info " + Quoted(path)),
                     path + ": header line 1: unknown header line starting 'hello'");
}

TEST(InfoCliTest, UsageErrors) {
  ExpectOneLineError(RunSqgrasp("info " + Quoted(TempDir() + "/missing.pcd")),
                     "missing.pcd: cannot open (No such file or directory)");
  ExpectOneLineError(RunSqgrasp("info"), "needs one FILE.pcd");
  ExpectOneLineError(RunSqgrasp("info a.pcd b.pcd"), "unexpected argument 'b.pcd'");
  ExpectOneLineError(RunSqgrasp("info --bogus x.pcd"), "unknown flag '--bogus'");
  const CommandResult help = RunSqgrasp("info --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_EQ(help.out.rfind("usage: sqgrasp info FILE.pcd\n", 0), 0u) << help.out;
}

}  // namespace
}  // namespace sqgrasp::testing
