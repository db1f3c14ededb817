// The kinect source in process over Debian's fakenect (ctest puts its folder first in
// LD_LIBRARY_PATH): frames as recorded, the newest complete frame taken and the one it
// replaced counted, the end of the recording as end of stream, no allocation by
// sqgrasp's code per frame. libfreenect's own allocations (fakenect reads each INDEX.txt
// line and file with malloc) are measured apart: this test interposes
// freenect_process_events_timeout and counts what happens inside it separately.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sqgrasp/capture/fakenect_recording.hpp"
#include "sqgrasp/capture/kinect.hpp"
#include "sqgrasp/capture/kinect_depth.hpp"

namespace {
std::size_t allocations_in_libfreenect = 0;
int fail_calls = 0;  // the next this many calls return LIBUSB_ERROR_NO_DEVICE (-4)
}  // namespace

// Interposes libfreenect's (here fakenect's) function: the executable's definition wins
// over the shared library's, and this calls that one.
extern "C" int freenect_process_events_timeout(void* ctx, timeval* timeout) {
  if (fail_calls > 0) {
    --fail_calls;
    return -4;
  }
  using Fn = int (*)(void*, timeval*);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "freenect_process_events_timeout"));
  const std::size_t before = sqgrasp::testing::AllocationCount();
  const int r = real(ctx, timeout);
  allocations_in_libfreenect += sqgrasp::testing::AllocationCount() - before;
  return r;
}

namespace sqgrasp::capture {
namespace {

const std::string& TempDir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/sqgrasp_kinect_test.XXXXXX";
    const char* d = mkdtemp(tmpl);
    if (d == nullptr) std::abort();
    return std::string(d);
  }();
  return dir;
}

// Frame k: raw 500 + k everywhere but a no-reading band of the first 10 rows.
std::string WriteRecording(const std::string& name, int frames) {
  const std::string dir = TempDir() + "/" + name;
  FakenectRecordingWriter writer(dir);
  std::vector<std::uint16_t> raw(640u * 480u);
  for (int k = 0; k < frames; ++k) {
    for (std::size_t i = 0; i < raw.size(); ++i)
      raw[i] = i < 6400u ? kinect::kNoReading : static_cast<std::uint16_t>(500 + k);
    writer.Add(raw.data());
  }
  writer.Finish();
  return dir;
}

TEST(KinectSource, RunsOverFakenect) {
  const std::string dir = WriteRecording("kinect_rec", 4);
  ASSERT_EQ(setenv("FAKENECT_PATH", dir.c_str(), 1), 0);
  KinectSource source(KinectOptions{});
  const Status s = source.Start();
  ASSERT_TRUE(s.ok()) << s.reason();
  ASSERT_TRUE(source.replay()) << "not running over fakenect: LD_LIBRARY_PATH";
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  EXPECT_EQ(info.frame_index, 0u);
  EXPECT_EQ(info.finite, 640u * 480u - 6400u);
  EXPECT_FLOAT_EQ(cloud.at(320, 240).z(), static_cast<float>(kinect::DepthFromRaw(500)));
  EXPECT_FALSE(IsFinite(cloud.at(3, 3)));

  // A second complete frame arriving before Next() took the first: the newest is taken,
  // the other counted as dropped.
  source.OnDepth(77);
  source.OnDepth(78);
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  EXPECT_EQ(info.dropped_total, 1u);
  EXPECT_EQ(info.device_timestamp, 78u);

  testing::AllocationScope scope;
  const std::size_t library_before = allocations_in_libfreenect;
  int frames = 0;
  FrameStatus status = FrameStatus::kFrame;
  for (int calls = 0; calls < 20 && status != FrameStatus::kEndOfStream; ++calls) {
    status = source.Next(cloud, info, 1000);
    if (status == FrameStatus::kFrame) {
      ++frames;
      EXPECT_FLOAT_EQ(cloud.at(320, 240).z(),
                      static_cast<float>(kinect::DepthFromRaw(500 + frames)));
    }
  }
  const std::size_t library = allocations_in_libfreenect - library_before;
  EXPECT_GT(library, 0u);  // fakenect's, as expected
  EXPECT_EQ(scope.count() - library, 0u) << "allocations by sqgrasp's code";
  EXPECT_EQ(frames, 3);
  EXPECT_EQ(status, FrameStatus::kEndOfStream);
  EXPECT_EQ(source.Next(cloud, info, 1000), FrameStatus::kEndOfStream);
  source.Stop();
}

TEST(KinectSource, LostDeviceIsReportedRetriedAndBack) {
  const std::string dir = WriteRecording("kinect_lost", 3);
  ASSERT_EQ(setenv("FAKENECT_PATH", dir.c_str(), 1), 0);
  KinectOptions options;
  options.reconnect_min_ms = 20;
  options.reconnect_max_ms = 40;
  KinectSource source(options);
  ASSERT_TRUE(source.Start().ok());
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  fail_calls = 1;
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kDeviceLost);
  EXPECT_NE(std::string(info.note).find("device lost"), std::string::npos) << info.note;
  // Within the backoff the call waits at most its timeout and reports the loss again.
  const double t0 = MonotonicSeconds();
  EXPECT_EQ(source.Next(cloud, info, 1), FrameStatus::kDeviceLost);
  EXPECT_LT(MonotonicSeconds() - t0, 0.015);
  FrameStatus status = FrameStatus::kDeviceLost;
  for (int calls = 0; calls < 20 && status == FrameStatus::kDeviceLost; ++calls)
    status = source.Next(cloud, info, 50);
  ASSERT_EQ(status, FrameStatus::kFrame);
  EXPECT_TRUE(info.reconnected);
  EXPECT_EQ(info.frame_index, 1u);
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  EXPECT_FALSE(info.reconnected);
  EXPECT_EQ(source.Next(cloud, info, 1000), FrameStatus::kEndOfStream);
  source.Stop();
}

TEST(KinectSource, MostlyMissingFramesArePassedOn) {
  const std::string dir = TempDir() + "/kinect_empty";
  FakenectRecordingWriter writer(dir);
  std::vector<std::uint16_t> raw(640u * 480u, kinect::kNoReading);
  writer.Add(raw.data());
  writer.Finish();
  ASSERT_EQ(setenv("FAKENECT_PATH", dir.c_str(), 1), 0);
  KinectSource source(KinectOptions{});
  ASSERT_TRUE(source.Start().ok());
  OrganizedCloud cloud(640, 480, false);
  FrameInfo info;
  ASSERT_EQ(source.Next(cloud, info, 1000), FrameStatus::kFrame);
  EXPECT_EQ(info.finite, 0u);
  EXPECT_TRUE(info.mostly_missing);
  source.Stop();
}

}  // namespace
}  // namespace sqgrasp::capture
