// bench_capture: the cost of turning one raw Kinect v1 depth frame (11-bit disparity,
// 640x480) into an organized cloud through the precomputed table (capture/raw_to_cloud.hpp),
// on synthetic Kinect frames; and the same through the pcd and synthetic sources' Next().
//
//   bench_capture [--frames N] [--repeats R]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/capture/raw_to_cloud.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"

namespace {

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sqgrasp;
  long scenes = 8;
  long repeats = 50;
  for (int i = 1; i + 1 < argc; i += 2) {
    long* target = std::strcmp(argv[i], "--frames") == 0    ? &scenes
                   : std::strcmp(argv[i], "--repeats") == 0 ? &repeats
                                                            : nullptr;
    const long v = target ? bench::ParseWhole(argv[i + 1], 1) : -1;
    if (v < 0) {
      std::fprintf(stderr, "usage: bench_capture [--frames N] [--repeats R]\n");
      return 2;
    }
    *target = v;
  }
  const Intrinsics k = Intrinsics::KinectV1Depth();
  capture::SyntheticSourceOptions options;
  options.frames = static_cast<int>(scenes);
  options.rate_hz = 0.0;
  SyntheticSource source(options, SceneOptions{}, SensorOptions{}, k);
  if (const Status s = source.Start(); !s.ok()) {
    std::fprintf(stderr, "bench_capture: %s\n", s.reason());
    return 1;
  }
  const capture::RawToCloudTable table(k);
  OrganizedCloud cloud(k.width, k.height, false);
  std::vector<double> convert_ms;
  long finite = 0;
  for (long r = 0; r < repeats; ++r) {
    for (const SyntheticFrame& f : source.ring()) {
      const auto t0 = std::chrono::steady_clock::now();
      finite += table.Convert(f.frame.raw_disparity.data(), cloud);
      convert_ms.push_back(Ms(t0, std::chrono::steady_clock::now()));
    }
  }
  std::vector<double> next_ms;
  OrganizedCloud rgb_cloud(k.width, k.height, true);
  capture::FrameInfo info;
  for (long r = 0; r < repeats * scenes; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    if (source.Next(rgb_cloud, info, 100) != capture::FrameStatus::kFrame) break;
    next_ms.push_back(Ms(t0, std::chrono::steady_clock::now()));
  }
  std::sort(convert_ms.begin(), convert_ms.end());
  std::printf(
      "bench_capture: raw 11-bit disparity -> organized 640x480 cloud (table lookup), "
      "%ld synthetic Kinect frames x %ld repeats\n",
      scenes, repeats);
  std::printf(
      "convert: median %.3f ms, p90 %.3f ms, max %.3f ms per frame (%.0f finite points "
      "per frame on average)\n",
      bench::Median(convert_ms), convert_ms[convert_ms.size() * 9 / 10], convert_ms.back(),
      static_cast<double>(finite) / static_cast<double>(convert_ms.size()));
  std::printf(
      "synthetic source Next() (copy of a pre-rendered frame with RGB and the finite "
      "count): median %.3f ms\n",
      bench::Median(next_ms));
  std::printf("target: convert <= 1 ms per frame (median): %s\n",
              bench::Median(convert_ms) <= 1.0 ? "met" : "NOT met");
  return 0;
}
