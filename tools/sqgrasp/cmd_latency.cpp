// `sqgrasp latency`: per-stage latency of the per-frame loop, run here for N frames or read
// from a trace a running service wrote (`sqgrasp run --trace FILE`): min, median, p90, p99,
// max (nearest rank) and deadline misses, as text or one JSON object; a CSV of the per-frame
// durations and a PNG plot. Fields: docs/output.md, "The loop".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "loop_source.hpp"
#include "run_arm.hpp"
#include "service.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/runtime/loop.hpp"
#include "sqgrasp/runtime/trace.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp latency --config FILE --frames N [--json] [--csv FILE] [--plot FILE.png]\n"
    "       sqgrasp latency --trace FILE [--config FILE] [--json] [--csv FILE] [--plot FILE.png]\n"
    "\n"
    "Runs the per-frame loop of the configuration for N perceived frames after its warm-up\n"
    "(as `sqgrasp run`), or reads a trace written by `sqgrasp run --trace FILE`, and reports per\n"
    "stage and for the frame's total (end of capture to end of decision): min, median, p90,\n"
    "p99, max in ms (nearest rank) and the frames over loop.deadline_ms.\n"
    "\n"
    "  --json          exactly one JSON object on stdout instead of the table\n"
    "  --csv FILE      per-frame durations: frame,<stage>...,total (ms)\n"
    "  --plot FILE     PNG: a histogram of the total (top; the deadline in red, a tick every\n"
    "                  10 ms) and each frame's stages stacked (bottom; colours: README)\n";

constexpr int kStages = runtime::kFrameStageCount;  // a snapshot's span is not the frame's
constexpr int kTotal = static_cast<int>(runtime::TraceStage::kFrame);

struct Series {
  std::vector<std::uint64_t> frame;
  std::vector<runtime::StageMs> ms;
};

Series FromTrace(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the trace");
  std::string text;
  std::getline(in, text);
  if (text + "\n" != runtime::kTraceHeader) {
    throw InputError(path + ":1: not a trace (expected the header " +
                     std::string(runtime::kTraceHeader, 45) + ")");
  }
  std::map<std::uint64_t, runtime::StageMs> frames;
  std::map<std::uint64_t, bool> complete;
  long line_number = 1;
  while (std::getline(in, text)) {
    ++line_number;
    if (text.empty()) continue;
    runtime::TraceRecord r;
    if (!runtime::ParseTraceLine(text.c_str(), &r)) {
      throw InputError(path + ":" + std::to_string(line_number) + ": malformed trace line");
    }
    if (static_cast<int>(r.stage) >= kStages) continue;  // after the frame (a snapshot)
    runtime::StageMs& s = frames[r.frame];
    s[static_cast<int>(r.stage)] += (r.end_ns - r.start_ns) * 1e-6;
    if (r.stage == runtime::TraceStage::kFrame) complete[r.frame] = true;
  }
  Series out;
  for (const auto& [frame, ms] : frames) {
    if (!complete.count(frame)) continue;  // cut off by the ring or the end of the file
    out.frame.push_back(frame);
    out.ms.push_back(ms);
  }
  return out;
}

Series FromLoop(const Config& config, long frames) {
  Logger log(config.log.level);
  std::unique_ptr<capture::FrameSource> source = StartFrameSource(config, log);
  std::unique_ptr<PickActuator> arm;
  if (config.loop.arm != runtime::ArmKind::kNone) {
    arm = std::make_unique<PickActuator>(
        config, config.loop.arm,
        config.arm.base_on_plane || config.capture.source == capture::SourceKind::kSynthetic, &log);
  }
  std::unique_ptr<runtime::Loop> loop;
  try {
    loop = std::make_unique<runtime::Loop>(config.loop, config.pipeline, source.get(), arm.get());
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("configuration: ") + e.what());
  }
  Series out;
  out.frame.reserve(static_cast<std::size_t>(frames));
  out.ms.reserve(static_cast<std::size_t>(frames));
  int warm = 0;
  double waiting_since = capture::MonotonicSeconds();
  while (static_cast<long>(out.ms.size()) < frames) {
    const capture::FrameStatus status = loop->Step();
    if (status == capture::FrameStatus::kEndOfStream) break;
    if (status == capture::FrameStatus::kDeviceLost ||
        (status == capture::FrameStatus::kNoFrameYet &&
         capture::MonotonicSeconds() - waiting_since > 1e-3 * config.loop.no_frame_timeout_ms)) {
      throw HardwareError(std::string(source->name()) + ": no frame");
    }
    if (status != capture::FrameStatus::kFrame) continue;
    waiting_since = capture::MonotonicSeconds();
    if (warm < config.loop.warmup_frames) {
      ++warm;
      continue;
    }
    if (loop->report().paused) continue;  // the arm moving: no perception to time
    out.frame.push_back(loop->report().frame_index);
    out.ms.push_back(loop->report().stage_ms);
  }
  loop->StopArm("latency: done", 3.0);
  source->Stop();
  return out;
}

runtime::LatencyStats StageStats(const Series& s, int stage) {
  std::vector<double> v(s.ms.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = s.ms[i][stage];
  return runtime::Summarize(v.data(), v.size());
}

const char* StageName(int i) {
  return i == kTotal ? "total" : runtime::ToString(static_cast<runtime::TraceStage>(i));
}

// The stage colours of the plot, in TraceStage order (kFrame unused).
constexpr Rgb kColours[kStages] = {{160, 160, 160}, {31, 119, 180},  {255, 127, 14},
                                   {44, 160, 44},   {214, 39, 40},   {148, 103, 189},
                                   {140, 86, 75},   {227, 119, 194}, {188, 189, 34},
                                   {23, 190, 207},  {0, 0, 0}};

void WritePlot(const std::string& path, const Series& s, double deadline_ms) {
  constexpr int W = 800, H = 600, kMargin = 30, kTopH = 240, kGap = 30;
  std::vector<Rgb> px(static_cast<std::size_t>(W) * H, Rgb{255, 255, 255});
  auto put = [&](int x, int y, Rgb c) {
    if (x >= 0 && x < W && y >= 0 && y < H) px[static_cast<std::size_t>(y) * W + x] = c;
  };
  auto fill = [&](int x0, int y0, int x1, int y1, Rgb c) {
    for (int y = std::max(0, y0); y < std::min(H, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(W, x1); ++x) put(x, y, c);
  };
  const Rgb axis{0, 0, 0}, red{220, 0, 0}, grid{225, 225, 225};
  double max_total = deadline_ms;
  for (const auto& m : s.ms) max_total = std::max(max_total, m[kTotal]);
  max_total = std::ceil(max_total / 10.0) * 10.0 + 10.0;
  const int plot_w = W - 2 * kMargin;

  // Top: histogram of the total, 1 ms bins over [0, max_total).
  const int bins = static_cast<int>(max_total);
  std::vector<int> counts(static_cast<std::size_t>(bins), 0);
  for (const auto& m : s.ms) {
    counts[static_cast<std::size_t>(std::clamp(static_cast<int>(m[kTotal]), 0, bins - 1))]++;
  }
  const int top_max = std::max(1, *std::max_element(counts.begin(), counts.end()));
  const int top_y1 = kMargin + kTopH;
  for (int b = 0; b < bins; ++b) {
    const int x0 = kMargin + b * plot_w / bins;
    const int x1 = kMargin + (b + 1) * plot_w / bins - 1;
    const int h = counts[static_cast<std::size_t>(b)] * kTopH / top_max;
    fill(x0, top_y1 - h, x1, top_y1, kColours[1]);
  }
  for (double t = 0; t <= max_total; t += 10.0) {  // a tick every 10 ms
    const int x = kMargin + static_cast<int>(t / max_total * plot_w);
    fill(x, top_y1, x + 1, top_y1 + 6, axis);
  }
  fill(kMargin, top_y1, W - kMargin, top_y1 + 1, axis);
  if (deadline_ms > 0) {
    const int x = kMargin + static_cast<int>(deadline_ms / max_total * plot_w);
    fill(x, kMargin, x + 2, top_y1, red);
  }

  // Bottom: each frame's stages stacked (capture excluded), a tick every 10 ms.
  const int bot_y0 = top_y1 + kGap, bot_y1 = H - kMargin, bot_h = bot_y1 - bot_y0;
  for (double t = 10.0; t < max_total; t += 10.0) {
    const int y = bot_y1 - static_cast<int>(t / max_total * bot_h);
    fill(kMargin, y, W - kMargin, y + 1, grid);
    fill(kMargin - 6, y, kMargin, y + 1, axis);
  }
  const std::size_t n = s.ms.size();
  for (std::size_t i = 0; i < n; ++i) {
    const int x0 = kMargin + static_cast<int>(i * plot_w / std::max<std::size_t>(n, 1));
    const int x1 = std::max(x0 + 1, kMargin + static_cast<int>((i + 1) * plot_w / n));
    double acc = 0.0;
    for (int st = 1; st < kTotal; ++st) {
      const double v = s.ms[i][st];
      const int ya = bot_y1 - static_cast<int>(acc / max_total * bot_h);
      const int yb = bot_y1 - static_cast<int>((acc + v) / max_total * bot_h);
      fill(x0, yb, x1, ya, kColours[st]);
      acc += v;
    }
  }
  fill(kMargin, bot_y1, W - kMargin, bot_y1 + 1, axis);
  fill(kMargin, bot_y0, kMargin + 1, bot_y1, axis);
  if (deadline_ms > 0) {
    const int y = bot_y1 - static_cast<int>(deadline_ms / max_total * bot_h);
    fill(kMargin, y, W - kMargin, y + 2, red);
  }
  try {
    io::WritePngRgb(path, W, H, px);
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }
}

}  // namespace

int RunLatency(Args& args) {
  if (!args.Parse({"--config", "--frames", "--trace", "--csv", "--plot"}, {"--json"})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const bool from_trace = args.Has("--trace");
  if (!from_trace && (!args.Has("--config") || !args.Has("--frames"))) {
    throw UsageError("give --config FILE --frames N, or --trace FILE");
  }
  if (from_trace && args.Has("--frames")) throw UsageError("--frames: not with --trace");
  const Config config = LoadConfigOrDefault(args);
  Series series;
  if (from_trace) {
    series = FromTrace(args.Require("--trace"));
  } else {
    const long frames = args.GetInt("--frames", 100, 1, 10000000);
    if (!ApplyRealtime(config.loop, *std::make_unique<Logger>(config.log.level)) &&
        config.loop.realtime_required) {
      return kExitUsage;
    }
    try {
      series = FromLoop(config, frames);
    } catch (const HardwareError& e) {
      std::fprintf(stderr, "sqgrasp latency: %s\n", e.what());
      return kExitFault;
    }
  }
  const double deadline_ms = config.loop.deadline_ms;
  long misses = 0;
  for (const auto& m : series.ms) misses += deadline_ms > 0 && m[kTotal] > deadline_ms ? 1 : 0;

  if (const auto csv = args.Get("--csv")) {
    std::string text = "frame";
    for (int st = 0; st < kStages; ++st) text += std::string(",") + StageName(st);
    text += "\n";
    char cell[32];
    for (std::size_t i = 0; i < series.ms.size(); ++i) {
      text += std::to_string(series.frame[i]);
      for (int st = 0; st < kStages; ++st) {
        std::snprintf(cell, sizeof(cell), ",%.3f", series.ms[i][st]);
        text += cell;
      }
      text += "\n";
    }
    WriteFile(*csv, text);
  }
  if (const auto plot = args.Get("--plot")) WritePlot(*plot, series, deadline_ms);

  if (args.Has("--json")) {
    io::JsonWriter w(0);
    w.BeginObject().Field("schema", io::kSchema);
    w.Field("frames", static_cast<long>(series.ms.size())).Field("deadline_ms", deadline_ms);
    w.Field("deadline_misses", misses);
    w.Key("stages").BeginObject();
    for (int st = 0; st < kTotal; ++st) {
      const runtime::LatencyStats s = StageStats(series, st);
      w.Key(StageName(st)).BeginObject();
      w.Field("min", s.min).Field("median", s.median).Field("p90", s.p90);
      w.Field("p99", s.p99).Field("max", s.max).EndObject();
    }
    w.EndObject();
    const runtime::LatencyStats t = StageStats(series, kTotal);
    w.Key("total").BeginObject();
    w.Field("min", t.min).Field("median", t.median).Field("p90", t.p90);
    w.Field("p99", t.p99).Field("max", t.max).EndObject();
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf("%-10s %9s %9s %9s %9s %9s   (ms, %zu frames)\n", "stage", "min", "median", "p90",
                "p99", "max", series.ms.size());
    for (int st = 0; st < kStages; ++st) {
      const runtime::LatencyStats s = StageStats(series, st);
      std::printf("%-10s %9.3f %9.3f %9.3f %9.3f %9.3f\n", StageName(st), s.min, s.median, s.p90,
                  s.p99, s.max);
    }
    std::printf("deadline %.1f ms: %ld misses of %zu frames\n", deadline_ms, misses,
                series.ms.size());
  }
  return kExitOk;
}

}  // namespace sqgrasp::cli
