// Snapshots of the running loop (`sqgrasp run`, loop.snapshot_*): the frame's overlay
// picture (draw/overlay.hpp: plane, objects, superquadric outlines, grippers, caption with
// the frame's time) as a PNG in loop.snapshot_dir, every loop.snapshot_every perceived frames
// and on request (SIGUSR1), taken after the frame (outside its deadline) and recorded in the
// trace as the stage `snapshot`.
//
// Files are named snapshot-<frame index, 10 digits>.png; beyond loop.snapshot_max_files the
// oldest one written is deleted, so that the folder holds a bounded number of them. The
// renderer, the PNG writer's arena and buffer and every file name (a ring of fixed
// buffers) are made at start: Take allocates nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "service.hpp"
#include "sqgrasp/draw/overlay.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/runtime/loop.hpp"

namespace sqgrasp::cli {

class Snapshotter {
 public:
  // Off when loop.snapshot_dir is empty. A folder that is missing or not writable is a
  // UsageError (start-up, before any frame).
  Snapshotter(const Config& config, Logger* log);

  bool enabled() const { return enabled_; }
  // Asks for a snapshot of the next perceived frame (SIGUSR1).
  void Request() { requested_ = enabled_; }
  // After loop.Step() returned a frame: takes a snapshot when one is due (every
  // snapshot_every perceived frames, or requested) and records its span in the loop's
  // trace. True when a file was written. No allocation.
  bool AfterFrame(runtime::Loop& loop);

  int written() const { return written_; }
  int failed() const { return failed_; }
  // The last file written ("" before the first).
  const char* last_path() const { return last_ >= 0 ? names_[last_].data() : ""; }

 private:
  bool enabled_{false};
  int every_{0};
  int max_files_{1};
  bool requested_{false};
  std::uint64_t perceived_{0};
  Logger* log_;
  Intrinsics intrinsics_;
  draw::OverlayOptions overlay_;
  std::unique_ptr<draw::OverlayRenderer> renderer_;
  std::unique_ptr<io::PngWriter> png_;
  std::vector<std::vector<char>> names_;  // the ring of file names, max_files of them
  std::size_t dir_length_{0};
  int written_{0};
  int failed_{0};
  int last_{-1};
};

}  // namespace sqgrasp::cli
