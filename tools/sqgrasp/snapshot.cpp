// Snapshots of the running loop (see snapshot.hpp).
#include "snapshot.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>

#include "cli.hpp"

namespace sqgrasp::cli {

namespace {
constexpr std::size_t kNameTail = 32;  // "/snapshot-0123456789.png" and the NUL
}

Snapshotter::Snapshotter(const Config& config, Logger* log)
    : log_(log), intrinsics_(config.pipeline.camera.intrinsics) {
  const runtime::LoopOptions& o = config.loop;
  if (o.snapshot_dir.empty()) return;
  struct stat st {};
  if (stat(o.snapshot_dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    throw UsageError("configuration: loop.snapshot_dir " + Quoted(o.snapshot_dir) +
                     " is not a folder");
  }
  if (access(o.snapshot_dir.c_str(), W_OK) != 0) {
    throw UsageError("configuration: loop.snapshot_dir " + Quoted(o.snapshot_dir) +
                     " is not writable");
  }
  enabled_ = true;
  every_ = o.snapshot_every;
  max_files_ = o.snapshot_max_files;
  overlay_.timing = true;
  const Capacities& c = config.pipeline.capacities;
  renderer_ = std::make_unique<draw::OverlayRenderer>(c, config.pipeline.gripper);
  png_ = std::make_unique<io::PngWriter>(c.frame_width, c.frame_height);
  dir_length_ = o.snapshot_dir.size();
  names_.resize(static_cast<std::size_t>(max_files_));
  for (std::vector<char>& n : names_) {
    n.assign(dir_length_ + kNameTail, '\0');
    std::memcpy(n.data(), o.snapshot_dir.data(), dir_length_);
  }
}

bool Snapshotter::AfterFrame(runtime::Loop& loop) {
  if (!enabled_) return false;
  const runtime::FrameReport& r = loop.report();
  if (r.paused) return false;  // no perception this frame: nothing new to draw
  ++perceived_;
  const bool due =
      requested_ || (every_ > 0 && perceived_ % static_cast<std::uint64_t>(every_) == 0);
  if (!due) return false;
  requested_ = false;
  const std::int64_t start = runtime::MonotonicNs();
  const int slot = written_ % max_files_;
  std::vector<char>& name = names_[static_cast<std::size_t>(slot)];
  if (written_ >= max_files_) unlink(name.data());  // the oldest file: the ring is full
  std::snprintf(name.data() + dir_length_, kNameTail, "/snapshot-%010" PRIu64 ".png",
                r.frame_index);
  Status s = renderer_->Render(loop.cloud(), loop.result(), intrinsics_, overlay_);
  if (s.ok()) {
    const draw::Image& image = renderer_->image();
    s = png_->WriteFile(name.data(), image.width(), image.height(), image.data());
  }
  loop.RecordSpan(runtime::TraceStage::kSnapshot, start, runtime::MonotonicNs());
  if (!s.ok()) {
    ++failed_;
    log_->Log(runtime::LogLevel::kWarning, "snapshot of frame %" PRIu64 ": %s", r.frame_index,
              s.reason());
    name[dir_length_] = '\0';
    return false;
  }
  last_ = slot;
  ++written_;
  log_->Log(runtime::LogLevel::kDebug, "snapshot: %s", name.data());
  return true;
}

}  // namespace sqgrasp::cli
