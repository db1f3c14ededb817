// libFuzzer target: the PCD reader (io/pcd.hpp), all three encodings, on untrusted bytes.
// Every input must either parse into a cloud of exactly the declared shape or throw one
// FormatError line; anything else (a crash, another exception, a leak, a hang, an
// allocation above libFuzzer's -malloc_limit_mb) is a finding. A parsed cloud written
// back and read again must give the same points.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>

#include "sqgrasp/io/pcd.hpp"

namespace {

// Capacity of the reader as `sqgrasp detect` uses it: one Kinect frame.
constexpr std::size_t kCapacity = 640 * 480;

void Check(bool ok) {
  if (!ok) std::abort();
}

bool SameBits(const sqgrasp::OrganizedCloud& a, const sqgrasp::OrganizedCloud& b) {
  if (a.size() != b.size() || a.width() != b.width() || a.height() != b.height()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(a[i].data(), b[i].data(), 3 * sizeof(float)) != 0) return false;
  }
  return true;
}

}  // namespace

// The seed corpus is made here, by the project's own writer, never committed: with
// SQGRASP_FUZZ_SEEDS=DIR (tools/fuzz/run_fuzz sets it) a small organized cloud with NaN
// pixels and colour is written into DIR in every encoding, and once more with padding.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  const char* dir = std::getenv("SQGRASP_FUZZ_SEEDS");
  if (dir == nullptr) return 0;
  using namespace sqgrasp::io;
  sqgrasp::OrganizedCloud cloud(4, 3, true);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float nan = std::nanf("");
    cloud[i] = i % 5 == 4 ? sqgrasp::Point3f(nan, nan, nan)
                          : sqgrasp::Point3f(0.01f * i, -0.02f * i, 0.8f + 0.001f * i);
  }
  for (PcdEncoding e :
       {PcdEncoding::kAscii, PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    std::ofstream(std::string(dir) + "/seed_" + ToString(e) + ".pcd", std::ios::binary)
        << WritePcdBuffer(cloud, e);
  }
  std::ofstream(std::string(dir) + "/seed_binary_padding.pcd", std::ios::binary)
      << WritePcdBuffer(cloud, PcdEncoding::kBinary) << std::string(4, '\0');
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sqgrasp::io;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const PcdData pcd = ReadPcdBuffer(bytes, "fuzz.pcd", kCapacity);
    Check(pcd.cloud.size() == pcd.header.points);
    Check(pcd.header.points == static_cast<std::size_t>(pcd.header.width) * pcd.header.height);
    Check(pcd.header.points <= kCapacity);
    // Round trip: what was read writes and reads back bit for bit (binary keeps NaNs).
    const std::string again = WritePcdBuffer(pcd.cloud, PcdEncoding::kBinary);
    Check(SameBits(pcd.cloud, ReadPcdBuffer(again, "again.pcd", kCapacity).cloud));
  } catch (const FormatError& e) {
    const std::string_view msg = e.what();
    Check(msg.rfind("fuzz.pcd: ", 0) == 0);
    Check(msg.find('\n') == std::string_view::npos);
  }
  return 0;
}
