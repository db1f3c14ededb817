// `sqgrasp capture`: the operator's camera check (like freenect-glview, headless). Opens
// the configured frame source (capture section), takes N frames, optionally writes them
// as PCD, and prints a JSON line per frame and a summary. Fields: docs/output.md.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "loop_source.hpp"
#include "sqgrasp/capture/kinect.hpp"
#include "sqgrasp/capture/pcd_source.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp capture [--config FILE] [--frames N] [--out DIR] [--json]\n"
    "                       [--timeout-ms MS]\n"
    "\n"
    "Opens the frame source of the configuration's capture section (kinect | pcd |\n"
    "synthetic), takes N frames and reports each (finite pixels, nearest and median depth,\n"
    "frames dropped), then a summary (frames, fps, dropped, end of stream).\n"
    "\n"
    "  --config FILE     the capture section (default: built-in, source synthetic)\n"
    "  --frames N        frames to take (default 30); a finite source may end sooner\n"
    "  --out DIR         write frame k as DIR/NNNNNN.pcd (created if missing): organized\n"
    "                    640x480 binary PCD in the camera's pixel order, metres, NaN = no\n"
    "                    depth; rgb only when the source has colour (kinect: capture.kinect.rgb)\n"
    "  --json            JSON lines (schema sqgrasp/1) instead of text\n"
    "  --timeout-ms MS   give up when no frame comes for this long (default 5000)\n"
    "stdout carries only this command's lines; whatever the camera library prints goes\n"
    "to stderr. Exit 0: N frames or a clean end of stream; 4: device missing or lost;\n"
    "2: bad flags or configuration.\n";

struct DepthStats {
  float min{0.0f};
  float median{0.0f};
};

// Nearest and median z of the finite points (median: the upper of two middles).
DepthStats Stats(const OrganizedCloud& cloud, std::vector<float>& scratch) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (IsFinite(cloud[i])) scratch[n++] = cloud[i].z();
  }
  DepthStats s;
  if (n == 0) return s;
  s.min = *std::min_element(scratch.begin(), scratch.begin() + static_cast<long>(n));
  std::nth_element(scratch.begin(), scratch.begin() + static_cast<long>(n / 2),
                   scratch.begin() + static_cast<long>(n));
  s.median = scratch[n / 2];
  return s;
}

}  // namespace

int RunCapture(Args& args) {
  if (!args.Parse({"--config", "--frames", "--out", "--timeout-ms"}, {"--json"})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const Config config = LoadConfigOrDefault(args);
  const long frames_wanted = args.GetInt("--frames", 30, 1, 100000000);
  const long timeout_ms = args.GetInt("--timeout-ms", 5000, 1, 3600000);
  const bool json = args.Has("--json");
  const auto out = args.Get("--out");
  const capture::CaptureOptions& options = config.capture;
  if (const Status s = options.Validate(); !s.ok())
    throw UsageError(std::string("capture.") + s.reason());
  if (out) {
    std::error_code ec;
    std::filesystem::create_directories(*out, ec);
    if (!std::filesystem::is_directory(*out))
      throw InputError(*out + ": cannot create the output folder (" + ec.message() + ")");
  }

  // Our lines keep the real stdout; anything a camera library prints (fakenect writes
  // "Warning: No more lines ..." with printf) goes to stderr.
  std::fflush(stdout);
  const int report_fd = dup(STDOUT_FILENO);
  std::FILE* report = report_fd >= 0 ? fdopen(report_fd, "w") : nullptr;
  if (report == nullptr) throw InputError("stdout: cannot duplicate");
  dup2(STDERR_FILENO, STDOUT_FILENO);

  const Intrinsics& intrinsics = config.pipeline.camera.intrinsics;
  std::unique_ptr<capture::FrameSource> source = MakeFrameSource(config);
  const bool with_rgb = options.source != capture::SourceKind::kKinect || options.kinect.rgb;
  if (const Status s = source->Start(); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.reason());
    // Only a camera that is missing or failing is a hardware fault; a source that cannot
    // start from its files or options is bad input.
    const bool hardware =
        options.source == capture::SourceKind::kKinect && s.code() != StatusCode::kInvalidArgument;
    return hardware ? kExitFault : kExitUsage;
  }
  std::string storage;
  if (const auto* pcd = dynamic_cast<const capture::PcdSource*>(source.get())) {
    storage = pcd->preloaded() ? "preloaded" : "streamed";
    for (const std::string& w : pcd->start_warnings())
      std::fprintf(stderr, "skipped %s\n", w.c_str());
  }

  const auto& caps = config.pipeline.capacities;
  OrganizedCloud cloud(intrinsics.width, intrinsics.height, with_rgb,
                       static_cast<std::size_t>(caps.frame_width) * caps.frame_height);
  std::vector<float> scratch(cloud.capacity());
  capture::FrameInfo info;
  long frames = 0;
  bool end_of_stream = false;
  bool device_lost = false;
  double first_s = 0.0;
  double last_s = 0.0;
  double waiting_since = capture::MonotonicSeconds();
  while (frames < frames_wanted) {
    const capture::FrameStatus status = source->Next(cloud, info, 200);
    if (info.note[0] != '\0') std::fprintf(stderr, "%s\n", info.note);
    if (status == capture::FrameStatus::kEndOfStream) {
      end_of_stream = true;
      break;
    }
    if (status == capture::FrameStatus::kDeviceLost) {
      device_lost = true;
      break;
    }
    if (status == capture::FrameStatus::kNoFrameYet) {
      if (capture::MonotonicSeconds() - waiting_since > 1e-3 * timeout_ms) {
        std::fprintf(stderr, "%s: no frame for %ld ms\n", source->name(), timeout_ms);
        device_lost = true;
        break;
      }
      continue;
    }
    waiting_since = capture::MonotonicSeconds();
    if (frames == 0) first_s = info.timestamp_s;
    last_s = info.timestamp_s;
    const DepthStats stats = Stats(cloud, scratch);
    std::string file;
    if (out) {
      char name[32];
      std::snprintf(name, sizeof(name), "/%06ld.pcd", frames);
      file = *out + name;
      try {
        io::WritePcdFile(file, cloud, io::PcdEncoding::kBinary);
      } catch (const io::FormatError& e) {
        throw InputError(e.what());
      }
    }
    if (json) {
      io::JsonWriter j;
      j.BeginObject().Field("schema", io::kSchema).Field("type", "frame");
      j.Field("frame_index", info.frame_index).Field("timestamp", info.timestamp_s);
      j.Field("device_timestamp", info.device_timestamp).Field("source_index", info.source_index);
      j.Field("finite", info.finite).Field("mostly_missing", info.mostly_missing);
      j.Field("depth_min", stats.min).Field("depth_median", stats.median);
      j.Field("dropped", info.dropped_total).Field("skipped", info.skipped_total);
      j.Field("rgb", info.has_rgb).Field("reconnected", info.reconnected);
      if (!file.empty()) j.Field("file", file);
      j.EndObject();
      std::fprintf(report, "%s\n", j.str().c_str());
    } else {
      std::fprintf(report,
                   "frame %6llu  t %.3f s  finite %6zu%s  depth min %.3f median %.3f m  "
                   "dropped %llu\n",
                   static_cast<unsigned long long>(info.frame_index), info.timestamp_s, info.finite,
                   info.mostly_missing ? " (mostly missing)" : "", stats.min, stats.median,
                   static_cast<unsigned long long>(info.dropped_total));
    }
    std::fflush(report);
    ++frames;
  }
  source->Stop();
  const double fps = frames > 1 && last_s > first_s ? (frames - 1) / (last_s - first_s) : 0.0;
  if (json) {
    io::JsonWriter j;
    j.BeginObject().Field("schema", io::kSchema).Field("type", "summary");
    j.Field("frames", frames).Field("fps", fps).Field("dropped", info.dropped_total);
    j.Field("skipped", info.skipped_total).Field("end_of_stream", end_of_stream);
    j.Field("device_lost", device_lost).Field("source", source->name());
    if (!storage.empty()) j.Field("storage", storage);
    if (out) j.Field("out", *out);
    j.EndObject();
    std::fprintf(report, "%s\n", j.str().c_str());
  } else {
    std::fprintf(report, "%s: %ld frames, %.1f fps, %llu dropped%s%s\n", source->name(), frames,
                 fps, static_cast<unsigned long long>(info.dropped_total),
                 end_of_stream ? ", end of stream" : "", device_lost ? ", device lost" : "");
  }
  std::fclose(report);
  return device_lost ? kExitFault : kExitOk;
}

}  // namespace sqgrasp::cli
