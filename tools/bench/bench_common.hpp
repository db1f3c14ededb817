// Small pieces every benchmark under tools/ uses: the median they report, the parsing of
// their whole-number and list flags, the shared real clouds they run on. Header-only
// (target sqgrasp_bench_common).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace sqgrasp::bench {

// The median (the mean of the two middle values for an even count); NaN when empty.
inline double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A whole number >= lo written in full ("12", not "12x"), or -1.
inline long ParseWhole(const char* s, long lo) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  return end != s && *end == '\0' && v >= lo ? v : -1;
}

// Calls `take` on each item of a comma-separated list ("lying,stacked"; an empty item is
// passed as ""); stops at the first item `take` refuses and returns it, else "" (all taken).
template <typename Take>
std::string ForEachListItem(const std::string& list, Take take) {
  std::size_t from = 0;
  while (from <= list.size()) {
    const std::size_t comma = std::min(list.find(',', from), list.size());
    std::string item = list.substr(from, comma - from);
    if (!take(item)) return item.empty() ? std::string("(empty)") : item;
    from = comma + 1;
  }
  return "";
}

// The shared real clouds of the data folder `dir` (../shared/data; its README): the milk and
// mug scenes, then every mOSD scene of dir/mosd in name order. *mosd_count: how many mOSD
// scenes were found (0 when the folder is missing or holds no .pcd file).
inline std::vector<std::string> SharedRealClouds(const std::string& dir,
                                                 int* mosd_count = nullptr) {
  std::vector<std::string> files = {dir + "/milk_cartoon_all_small_clorox.pcd",
                                    dir + "/table_scene_mug_stereo_textured.pcd"};
  std::vector<std::string> mosd;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/mosd", ec)) {
    if (e.path().extension() == ".pcd") mosd.push_back(e.path().string());
  }
  std::sort(mosd.begin(), mosd.end());
  files.insert(files.end(), mosd.begin(), mosd.end());
  if (mosd_count != nullptr) *mosd_count = static_cast<int>(mosd.size());
  return files;
}

}  // namespace sqgrasp::bench
