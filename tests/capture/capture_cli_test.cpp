// `sqgrasp record` and `sqgrasp capture` as a user runs them: a recording written from
// synthetic scenes and replayed through Debian's fakenect in place of libfreenect, frame
// by frame against the synthetic Kinect's own depth; the pcd and synthetic sources; the
// missing-device line with the real libfreenect; bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "sanitizer.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"

namespace sqgrasp {
namespace {

namespace fs = std::filesystem;
using sqgrasp::testing::CommandResult;
using sqgrasp::testing::RunSqgrasp;
using sqgrasp::testing::Slurp;
using sqgrasp::testing::Spit;
using sqgrasp::testing::TempDir;

// `ENV sqgrasp ARGS`.
CommandResult RunWithEnv(const std::string& env, const std::string& args) {
  return RunSqgrasp(args, env);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) lines.push_back(line);
  return lines;
}

int CountFrameLines(const std::vector<std::string>& lines) {
  int n = 0;
  for (const std::string& l : lines) n += l.find("\"type\": \"frame\"") != std::string::npos;
  return n;
}

std::string WriteConfig(const std::string& name, const std::string& text) {
  const std::string path = TempDir() + "/" + name;
  Spit(path, text);
  return path;
}

// Every pixel of `got` against the synthetic frame: NaN where it has none, else the same
// depth and ray within float rounding.
void ExpectSameDepth(const OrganizedCloud& got, const OrganizedCloud& want, int k) {
  ASSERT_EQ(got.width(), 640);
  ASSERT_EQ(got.height(), 480);
  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    const Point3f& g = got[i];
    const Point3f& w = want[i];
    if (!IsFinite(w)) {
      mismatches += IsFinite(g);
      continue;
    }
    const float tol = 1e-6f * w.z();
    mismatches += !(IsFinite(g) && std::abs(g.z() - w.z()) <= tol &&
                    std::abs(g.x() - w.x()) <= tol && std::abs(g.y() - w.y()) <= tol);
  }
  EXPECT_EQ(mismatches, 0u) << "frame " << k;
}

TEST(RecordCli, WritesWhatFakenectReads) {
  const std::string dir = TempDir() + "/rec_format";
  const CommandResult r = RunSqgrasp("record --out " + dir + " --frames 2 --seed 4 --objects 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"frames\": 2"), std::string::npos) << r.out;
  const std::vector<std::string> index = Lines(Slurp(dir + "/INDEX.txt"));
  ASSERT_EQ(index.size(), 4u);
  EXPECT_EQ(index[0], "r-0.016667-0.ppm");
  EXPECT_EQ(index[1], "d-0.033333-0.pgm");
  EXPECT_EQ(index[3], "d-0.066667-2000000.pgm");
  const std::string pgm = Slurp(dir + "/" + index[1]);
  const std::string header = "P5 640 480 65535\n";
  ASSERT_EQ(pgm.size(), header.size() + 640u * 480u * 2u);
  EXPECT_EQ(pgm.substr(0, header.size()), header);
  EXPECT_EQ(Slurp(dir + "/" + index[0]).size(), std::string("P6 640 480 255\n").size() + 921600u);
  EXPECT_TRUE(fs::is_regular_file(dir + "/ground_truth/0001.json"));
  // The raw values are the synthetic Kinect's own.
  capture::SyntheticSourceOptions o;
  o.seed = 4;
  o.objects = 2;
  SyntheticFrame frame;
  ASSERT_TRUE(RenderSyntheticFrame(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth(),
                                   0, &frame)
                  .ok());
  EXPECT_EQ(
      std::memcmp(pgm.data() + header.size(), frame.frame.raw_disparity.data(), 640u * 480u * 2u),
      0);
}

TEST(CaptureCli, ReplaysARecordingThroughFakenect) {
  ASSERT_FALSE(std::string(SQGRASP_FAKENECT_DIR).empty())
      << "no fakenect library: install libfreenect0.5 (tools/bootstrap.sh)";
  const std::string rec = TempDir() + "/rec_replay";
  const int frames = testing::UnderSanitizer() ? 2 : 5;  // a frame costs seconds under ASan
  const CommandResult r =
      RunSqgrasp("record --out " + rec + " --frames " + std::to_string(frames) + " --seed 11");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string config =
      WriteConfig("kinect.yaml", "capture:\n  source: kinect\n  kinect:\n    rgb: true\n");
  const std::string out = TempDir() + "/replayed";
  const CommandResult c =
      RunWithEnv("LD_LIBRARY_PATH=" + std::string(SQGRASP_FAKENECT_DIR) + " FAKENECT_PATH=" + rec,
                 "capture --config " + config + " --frames 100 --out " + out + " --json");
  ASSERT_EQ(c.exit_code, 0) << c.err << c.out;
  const std::vector<std::string> lines = Lines(c.out);
  // stdout is only our JSON: fakenect's "Warning: No more lines" went to stderr.
  for (const std::string& l : lines) ASSERT_EQ(l.rfind("{\"schema\": \"sqgrasp/1\"", 0), 0u) << l;
  EXPECT_NE(c.err.find("No more lines"), std::string::npos) << c.err;
  EXPECT_EQ(CountFrameLines(lines), frames);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.back().find("\"end_of_stream\": true"), std::string::npos) << lines.back();
  EXPECT_NE(lines.back().find("\"frames\": " + std::to_string(frames)), std::string::npos)
      << lines.back();
  EXPECT_NE(lines.back().find("fakenect replay"), std::string::npos) << lines.back();
  EXPECT_NE(lines[0].find("\"rgb\": true"), std::string::npos) << lines[0];

  capture::SyntheticSourceOptions o;
  o.seed = 11;
  SyntheticFrame truth;
  for (int k = 0; k < frames; ++k) {
    ASSERT_TRUE(RenderSyntheticFrame(o, SceneOptions{}, SensorOptions{},
                                     Intrinsics::KinectV1Depth(), k, &truth)
                    .ok());
    char name[32];
    std::snprintf(name, sizeof(name), "/%06d.pcd", k);
    const io::PcdData got = io::ReadPcdFile(out + name);
    ExpectSameDepth(got.cloud, truth.frame.cloud, k);
    ASSERT_TRUE(got.cloud.has_rgb());
    std::size_t colour_mismatches = 0;
    for (std::size_t i = 0; i < got.cloud.size(); ++i)
      colour_mismatches += !(got.cloud.rgb(i) == truth.frame.rgb[i]);
    EXPECT_EQ(colour_mismatches, 0u) << "frame " << k;
  }
  EXPECT_FALSE(fs::exists(out + "/000005.pcd"));
}

TEST(CaptureCli, FakenectWithoutRecordingIsAnErrorNotAnExit) {
  const std::string config = WriteConfig("kinect_plain.yaml", "capture:\n  source: kinect\n");
  const std::string empty = TempDir() + "/empty_rec";
  fs::create_directories(empty);
  const CommandResult c =
      RunWithEnv("LD_LIBRARY_PATH=" + std::string(SQGRASP_FAKENECT_DIR) + " FAKENECT_PATH=" + empty,
                 "capture --config " + config + " --json");
  EXPECT_EQ(c.exit_code, 2) << c.err;
  EXPECT_NE(c.err.find("INDEX.txt"), std::string::npos) << c.err;
}

TEST(CaptureCli, NoDeviceWithTheRealLibfreenect) {
  const std::string config = WriteConfig("kinect_real.yaml", "capture:\n  source: kinect\n");
  const CommandResult c = RunWithEnv("-u FAKENECT_PATH", "capture --config " + config + " --json");
  EXPECT_EQ(c.exit_code, 4) << c.err;
  EXPECT_EQ(c.out, "");
  const std::vector<std::string> err = Lines(c.err);
  ASSERT_FALSE(err.empty());
  EXPECT_EQ(err.back(),
            "kinect: no Kinect v1 found (freenect_num_devices = 0); is it plugged in, and is the "
            "user in group plugdev?")
      << c.err;
}

TEST(CaptureCli, SyntheticThenPcdSources) {
  const std::string synthetic =
      WriteConfig("synthetic.yaml",
                  "capture:\n  source: synthetic\n  synthetic:\n    frames: 3\n    objects: 3\n"
                  "    rate_hz: 0\n    repeat: false\n");
  const std::string out = TempDir() + "/synthetic_frames";
  const CommandResult s =
      RunSqgrasp("capture --config " + synthetic + " --frames 10 --out " + out + " --json");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  std::vector<std::string> lines = Lines(s.out);
  EXPECT_EQ(CountFrameLines(lines), 3);
  EXPECT_NE(lines.back().find("\"end_of_stream\": true"), std::string::npos) << lines.back();
  EXPECT_NE(lines.back().find("\"source\": \"synthetic\""), std::string::npos) << lines.back();

  // The same frames back through the pcd source, with an unreadable file among them.
  Spit(out + "/000001x.pcd", "garbage\n");
  const std::string pcd = WriteConfig(
      "pcd.yaml", "capture:\n  source: pcd\n  pcd:\n    folder: " + out + "\n    rate_hz: 100\n");
  const CommandResult p = RunSqgrasp("capture --config " + pcd + " --frames 10 --json");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  lines = Lines(p.out);
  EXPECT_EQ(CountFrameLines(lines), 3);
  EXPECT_NE(lines.back().find("\"skipped\": 1"), std::string::npos) << lines.back();
  EXPECT_NE(lines.back().find("\"storage\": \"preloaded\""), std::string::npos) << lines.back();
  EXPECT_NE(p.err.find("000001x.pcd"), std::string::npos) << p.err;
  EXPECT_EQ(Lines(p.err).size(), 1u) << p.err;

  capture::SyntheticSourceOptions o;
  o.frames = 3;
  o.objects = 3;
  SyntheticFrame truth;
  ASSERT_TRUE(RenderSyntheticFrame(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth(),
                                   2, &truth)
                  .ok());
  ExpectSameDepth(io::ReadPcdFile(out + "/000002.pcd").cloud, truth.frame.cloud, 2);
}

TEST(CaptureCli, BadInputIsOneLineAndExitTwo) {
  const std::string bad = WriteConfig("bad.yaml", "capture:\n  source: webcam\n");
  CommandResult c = RunSqgrasp("capture --config " + bad);
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_EQ(Lines(c.err).size(), 1u) << c.err;
  EXPECT_NE(c.err.find("capture.source"), std::string::npos) << c.err;
  // A synthetic scene that cannot be placed is bad input, not a hardware fault.
  const std::string crowded =
      WriteConfig("crowded.yaml",
                  "scene:\n  clutter_length: 0.05\n  clutter_width: 0.05\ncapture:\n  synthetic:\n"
                  "    objects: 30\n    frames: 1\n");
  c = RunSqgrasp("capture --config " + crowded);
  EXPECT_EQ(c.exit_code, 2) << c.err;
  EXPECT_EQ(Lines(c.err).size(), 1u) << c.err;
  EXPECT_NE(c.err.find("synthetic: scene 0"), std::string::npos) << c.err;
  c = RunSqgrasp("capture --frames zero");
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_NE(c.err.find("--frames"), std::string::npos) << c.err;
  c = RunSqgrasp("record --out " + TempDir() + "/rec_bad --from " + TempDir() + "/missing.pcd");
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_EQ(Lines(c.err).size(), 1u) << c.err;
  EXPECT_NE(c.err.find("missing.pcd"), std::string::npos) << c.err;
}

TEST(CaptureLayout, OnlyKinectCppIncludesLibfreenect) {
  const fs::path root = SQGRASP_SOURCE_DIR;
  for (const char* top : {"include", "src", "hal", "tools"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / top)) {
      if (!entry.is_regular_file()) continue;
      const fs::path relative = fs::relative(entry.path(), root);
      if (relative == fs::path("src/capture/kinect.cpp")) continue;
      std::ifstream in(entry.path());
      std::string line;
      while (std::getline(in, line)) {
        EXPECT_EQ(line.find("#include <libfreenect"), std::string::npos) << relative;
      }
    }
  }
}

}  // namespace
}  // namespace sqgrasp
