// The trace ring, nearest-rank statistics and the trace file's lines.
#include "sqgrasp/runtime/trace.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sqgrasp::runtime {
namespace {

constexpr const char* kStageNames[kTraceStageCount] = {
    "capture", "plane", "normals", "segment",  "outliers", "pose",
    "mirror",  "fit",   "grasp",   "decision", "frame",    "snapshot"};

}  // namespace

const char* ToString(TraceStage stage) {
  const auto i = static_cast<int>(stage);
  return i >= 0 && i < kTraceStageCount ? kStageNames[i] : "?";
}

bool ParseTraceStage(const char* name, TraceStage* stage) {
  for (int i = 0; i < kTraceStageCount; ++i) {
    if (std::strcmp(name, kStageNames[i]) == 0) {
      *stage = static_cast<TraceStage>(i);
      return true;
    }
  }
  return false;
}

TraceRing::TraceRing(std::size_t capacity) : records_(std::max<std::size_t>(capacity, 1)) {}

void TraceRing::Push(const TraceRecord& record) {
  records_[written_ % records_.size()] = record;
  ++written_;
}

std::size_t TraceRing::Read(std::uint64_t* cursor, TraceRecord* out, std::size_t max) const {
  if (*cursor < overwritten()) *cursor = overwritten();
  std::size_t n = 0;
  while (*cursor < written_ && n < max) {
    out[n++] = records_[*cursor % records_.size()];
    ++*cursor;
  }
  return n;
}

double NearestRank(const double* sorted, std::size_t n, double p) {
  auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(n)));
  rank = std::clamp<std::size_t>(rank, 1, n);
  return sorted[rank - 1];
}

LatencyStats Summarize(double* values, std::size_t n) {
  LatencyStats s;
  s.count = n;
  if (n == 0) return s;
  std::sort(values, values + n);
  s.min = values[0];
  s.median = NearestRank(values, n, 50.0);
  s.p90 = NearestRank(values, n, 90.0);
  s.p99 = NearestRank(values, n, 99.0);
  s.max = values[n - 1];
  return s;
}

std::size_t FormatTraceLine(const TraceRecord& r, char* out, std::size_t capacity) {
  const int n = std::snprintf(out, capacity, "%" PRIu64 ",%s,%d,%.3f,%.3f,%.3f\n", r.frame,
                              ToString(r.stage), static_cast<int>(r.object), r.start_ns * 1e-3,
                              r.end_ns * 1e-3, r.capture_timestamp_s * 1e6);
  if (n < 0) return 0;
  return std::min<std::size_t>(static_cast<std::size_t>(n), capacity > 0 ? capacity - 1 : 0);
}

bool ParseTraceLine(const char* line, TraceRecord* record) {
  char* end = nullptr;
  const unsigned long long frame = std::strtoull(line, &end, 10);
  if (end == line || *end != ',') return false;
  const char* stage_begin = end + 1;
  const char* comma = std::strchr(stage_begin, ',');
  if (comma == nullptr || comma - stage_begin >= 16) return false;
  char stage_name[16];
  std::memcpy(stage_name, stage_begin, static_cast<std::size_t>(comma - stage_begin));
  stage_name[comma - stage_begin] = '\0';
  TraceStage stage;
  if (!ParseTraceStage(stage_name, &stage)) return false;
  const char* p = comma + 1;
  const long object = std::strtol(p, &end, 10);
  if (end == p || *end != ',' || object < -1 || object > 32767) return false;
  double v[3];
  for (double& x : v) {
    p = end + 1;
    x = std::strtod(p, &end);
    if (end == p || !std::isfinite(x)) return false;
    if (&x != &v[2] && *end != ',') return false;
  }
  while (*end == ' ' || *end == '\r' || *end == '\n') ++end;
  if (*end != '\0') return false;
  if (v[1] < v[0]) return false;
  record->frame = frame;
  record->stage = stage;
  record->object = static_cast<std::int16_t>(object);
  record->start_ns = std::llround(v[0] * 1e3);
  record->end_ns = std::llround(v[1] * 1e3);
  record->capture_timestamp_s = v[2] * 1e-6;
  return true;
}

}  // namespace sqgrasp::runtime
