// bench_pcd: how long reading and writing PCD files takes, for replay capture at 30 Hz
// (33 ms a frame) and for tools that save clouds. Prints medians of N runs per file:
// ReadPcdFile (allocates the cloud), ReadPcdFileInto (reuses one preallocated 640x480
// cloud, the replay path), and WritePcdBuffer + ReadPcdBuffer per encoding with the size.
//
//   bench_pcd [--runs N] [FILE.pcd ...]     (default: the real clouds of ../shared/data)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "sqgrasp/io/pcd.hpp"

namespace {

using Clock = std::chrono::steady_clock;

template <typename F>
double MedianMs(int runs, F&& f) {
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sqgrasp;
  int runs = 15;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--help" || a == "-h") {
      std::puts("usage: bench_pcd [--runs N] [FILE.pcd ...]");
      return 0;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) {
    const std::string dir = SQGRASP_DATA_DIR;
    files = {dir + "/milk_cartoon_all_small_clorox.pcd",
             dir + "/table_scene_mug_stereo_textured.pcd", dir + "/segmented_objects.pcd"};
  }
  try {
    for (const std::string& path : files) {
      const io::PcdData first = io::ReadPcdFile(path);
      OrganizedCloud storage(640, 480, true, std::max<std::size_t>(first.header.points, 640 * 480));
      std::printf("%s: %dx%d %s, %d runs\n", path.c_str(), first.header.width, first.header.height,
                  io::ToString(first.header.encoding), runs);
      std::printf("  ReadPcdFile      median %7.2f ms\n",
                  MedianMs(runs, [&] { (void)io::ReadPcdFile(path); }));
      std::printf("  ReadPcdFileInto  median %7.2f ms\n",
                  MedianMs(runs, [&] { (void)io::ReadPcdFileInto(path, storage); }));
      for (const io::PcdEncoding e : {io::PcdEncoding::kAscii, io::PcdEncoding::kBinary,
                                      io::PcdEncoding::kBinaryCompressed}) {
        std::string bytes;
        const double write = MedianMs(runs, [&] { bytes = io::WritePcdBuffer(first.cloud, e); });
        const double read = MedianMs(runs, [&] { (void)io::ReadPcdBuffer(bytes, "buffer"); });
        std::printf("  %-17s write median %7.2f ms, read median %7.2f ms, %9zu bytes\n",
                    io::ToString(e), write, read, bytes.size());
      }
    }
  } catch (const io::FormatError& e) {
    std::fprintf(stderr, "bench_pcd: %s\n", e.what());
    return 2;
  }
  return 0;
}
