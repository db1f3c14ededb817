// libFuzzer target: the readers of recorded frames under capture/. The input is a folder
// of PCD files (split at the line "--next--") that the pcd frame source
// (capture/pcd_source.hpp) plays, preloaded or streamed, twice round with repeat; and
// raw Kinect disparities (capture/raw_to_cloud.hpp) from the input's bytes. Unreadable
// files must be skipped or reported, never crash, hang or allocate without bound.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "sqgrasp/capture/pcd_source.hpp"
#include "sqgrasp/capture/raw_to_cloud.hpp"
#include "sqgrasp/core/cloud.hpp"

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

const std::string& Folder() {
  static const std::string folder = [] {
    char tmpl[] = "/tmp/sqgrasp_fuzz_capture.XXXXXX";
    const char* d = mkdtemp(tmpl);
    Check(d != nullptr);
    return std::string(d);
  }();
  return folder;
}

void Write(const std::string& path, std::string_view bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  Check(f != nullptr);
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

void PlayPcdFolder(std::string_view input, bool preload) {
  namespace fs = std::filesystem;
  for (const auto& e : fs::directory_iterator(Folder())) fs::remove(e.path());
  int files = 0;
  constexpr std::string_view kSplit = "\n--next--\n";
  while (files < 4) {
    const std::size_t at = input.find(kSplit);
    char name[32];
    std::snprintf(name, sizeof(name), "/%06d.pcd", files);
    Write(Folder() + name, input.substr(0, at));
    ++files;
    if (at == std::string_view::npos) break;
    input.remove_prefix(at + kSplit.size());
  }
  sqgrasp::capture::PcdSourceOptions options;
  options.folder = Folder();
  options.repeat = true;
  options.memory_budget_mb = preload ? 64 : 0;
  sqgrasp::capture::PcdSource source(options);
  if (!source.Start().ok()) return;
  sqgrasp::OrganizedCloud cloud(640, 480, true);
  sqgrasp::capture::FrameInfo info;
  for (int k = 0; k < 2 * files; ++k) {
    const sqgrasp::capture::FrameStatus s = source.Next(cloud, info, 0);
    if (s == sqgrasp::capture::FrameStatus::kFrame) {
      Check(cloud.size() <= cloud.capacity());
      Check(info.source_index < static_cast<std::size_t>(files));
    }
  }
  source.Stop();
}

void ConvertRaw(const std::uint8_t* data, std::size_t size) {
  static const sqgrasp::capture::RawToCloudTable table(sqgrasp::Intrinsics::KinectV1Depth(), 0.3,
                                                       6.0);
  static std::vector<std::uint16_t> raw(640 * 480);
  static sqgrasp::OrganizedCloud cloud(640, 480, false);
  const std::size_t n = std::min(size / 2, raw.size());
  std::memcpy(raw.data(), data, 2 * n);
  for (std::size_t i = n; i < raw.size(); ++i) raw[i] = raw[i % (n == 0 ? 1 : n)];
  const long finite = table.Convert(raw.data(), cloud);
  Check(finite >= 0 && finite <= 640 * 480);
  Check(static_cast<std::size_t>(finite) == cloud.CountFinite());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view input(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      PlayPcdFolder(input, true);
      break;
    case 1:
      PlayPcdFolder(input, false);
      break;
    default:
      ConvertRaw(data + 1, size - 1);
      break;
  }
  return 0;
}
