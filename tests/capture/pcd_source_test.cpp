// The pcd FrameSource: order, repeat, end of stream, bad files skipped and counted,
// preloaded and streamed storage, no allocation per preloaded frame.
#include "sqgrasp/capture/pcd_source.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "alloc_counter.hpp"
#include "cli_runner.hpp"
#include "sqgrasp/io/pcd.hpp"

namespace sqgrasp::capture {
namespace {

namespace fs = std::filesystem;

// A folder of `count` 64x48 clouds; cloud k has z = 1 + k / 10 everywhere but pixel 0.
std::string MakeFolder(const std::string& name, int count) {
  const std::string dir = sqgrasp::testing::TempDir() + "/" + name;
  fs::create_directories(dir);
  for (int k = 0; k < count; ++k) {
    OrganizedCloud c(64, 48, false);
    for (std::size_t i = 1; i < c.size(); ++i) c[i] = Point3f(0.0f, 0.0f, 1.0f + 0.1f * k);
    char file[64];
    std::snprintf(file, sizeof(file), "/f-%02d.pcd", k);
    io::WritePcdFile(dir + file, c, io::PcdEncoding::kBinary);
  }
  return dir;
}

TEST(PcdSource, PlaysAFolderInNameOrderThenEnds) {
  PcdSourceOptions o;
  o.folder = MakeFolder("plain", 3);
  PcdSource source(o);
  ASSERT_TRUE(source.Start().ok());
  EXPECT_TRUE(source.preloaded());
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(source.Next(cloud, info, 100), FrameStatus::kFrame);
    EXPECT_EQ(info.frame_index, static_cast<std::uint64_t>(k));
    EXPECT_EQ(info.source_index, static_cast<std::size_t>(k));
    EXPECT_EQ(cloud.width(), 64);
    EXPECT_FLOAT_EQ(cloud[5].z(), 1.0f + 0.1f * k);
    EXPECT_EQ(info.finite, 64u * 48u - 1u);
  }
  EXPECT_EQ(source.Next(cloud, info, 100), FrameStatus::kEndOfStream);
  EXPECT_EQ(source.Next(cloud, info, 100), FrameStatus::kEndOfStream);
}

TEST(PcdSource, RepeatGoesRoundAndAllocatesNothing) {
  PcdSourceOptions o;
  o.folder = MakeFolder("repeat", 2);
  o.repeat = true;
  PcdSource source(o);
  ASSERT_TRUE(source.Start().ok());
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  testing::AllocationScope scope;
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(source.Next(cloud, info, 100), FrameStatus::kFrame);
    ASSERT_EQ(info.source_index, static_cast<std::size_t>(k % 2));
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST(PcdSource, BadFileIsSkippedCountedAndNamed) {
  const std::string dir = MakeFolder("bad", 3);
  std::ofstream(dir + "/f-01.pcd") << "not a pcd\n";
  for (const int budget : {512, 0}) {  // preloaded, then streamed
    PcdSourceOptions o;
    o.glob = dir + "/f-*.pcd";
    o.memory_budget_mb = budget;
    PcdSource source(o);
    ASSERT_TRUE(source.Start().ok());
    EXPECT_EQ(source.preloaded(), budget > 0);
    OrganizedCloud cloud(640, 480, false);
    FrameInfo info;
    ASSERT_EQ(source.Next(cloud, info, 100), FrameStatus::kFrame);
    EXPECT_EQ(info.source_index, 0u);
    ASSERT_EQ(source.Next(cloud, info, 100), FrameStatus::kFrame);
    EXPECT_EQ(info.source_index, 2u);
    EXPECT_EQ(info.skipped_total, 1u);
    if (budget > 0) {
      ASSERT_EQ(source.start_warnings().size(), 1u);
      EXPECT_NE(source.start_warnings()[0].find("f-01.pcd"), std::string::npos);
    } else {
      EXPECT_NE(std::string(info.note).find("f-01.pcd"), std::string::npos) << info.note;
    }
    EXPECT_EQ(source.Next(cloud, info, 100), FrameStatus::kEndOfStream);
  }
}

TEST(PcdSource, RateIsKeptAndWaitsAreBounded) {
  PcdSourceOptions o;
  o.folder = MakeFolder("rate", 2);
  o.rate_hz = 5.0;  // 200 ms apart
  o.repeat = true;
  PcdSource source(o);
  // The pacing starts with Start(): frame 0 is due at once, frame 1 200 ms later, however
  // long delivering frame 0 took (a slow machine, a sanitizer build).
  const double started = MonotonicSeconds();
  ASSERT_TRUE(source.Start().ok());
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  ASSERT_EQ(source.Next(cloud, info, 10), FrameStatus::kFrame);
  const double t0 = MonotonicSeconds();
  if (t0 - started < 0.15) {  // frame 1 is not due yet: a short wait times out
    EXPECT_EQ(source.Next(cloud, info, 10), FrameStatus::kNoFrameYet);
    EXPECT_LT(MonotonicSeconds() - t0, 0.15);
  }
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  EXPECT_GT(MonotonicSeconds() - started, 0.19);
}

TEST(PcdSource, NothingToPlayIsAnError) {
  PcdSourceOptions o;
  o.glob = sqgrasp::testing::TempDir() + "/none-*.pcd";
  PcdSource source(o);
  const Status s = source.Start();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.reason()).find("none-*.pcd"), std::string::npos) << s.reason();
  PcdSourceOptions two;
  two.folder = "/tmp";
  two.glob = "/tmp/*.pcd";
  EXPECT_FALSE(two.Validate().ok());
}

}  // namespace
}  // namespace sqgrasp::capture
