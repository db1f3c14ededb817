// The pcd FrameSource: a sequence of PCD files (io/pcd.hpp) played as frames, e.g. what
// `sqgrasp capture --out` wrote.
//
// Start() resolves the list (files in the given order, a folder's *.pcd sorted by name, or
// a glob sorted by name) and, when the files' total size fits memory_budget_mb, reads and
// checks every file once into storage allocated there ("preloaded"); otherwise each file
// is read when its turn comes straight into the caller's cloud ("streamed": io's reader then holds
// the file's bytes in a temporary buffer, so streaming allocates per frame inside io and is not for
// the real-time path). A file that cannot be read, or is larger than the cloud the caller gives, is
// skipped and counted, with one line naming it in FrameInfo::note; the run goes on. Frames are
// paced at rate_hz; after the last file the source ends (kEndOfStream) or, with repeat, starts
// again.
#pragma once

#include <string>
#include <vector>

#include "sqgrasp/capture/capture_options.hpp"
#include "sqgrasp/capture/frame_source.hpp"

namespace sqgrasp::capture {

// The files of `options` in playback order (no file is opened). Fails when the folder or
// glob matches nothing, naming it.
Status ResolvePcdFiles(const PcdSourceOptions& options, std::vector<std::string>* files);

class PcdSource final : public FrameSource {
 public:
  explicit PcdSource(PcdSourceOptions options) : options_(std::move(options)) {}

  Status Start() override;
  FrameStatus Next(OrganizedCloud& cloud, FrameInfo& info, int timeout_ms) override;
  void Stop() override;
  const char* name() const override { return "pcd"; }

  const std::vector<std::string>& files() const { return files_; }
  bool preloaded() const { return preloaded_; }
  // Files found unreadable at Start() (preloaded), each "PATH: problem".
  const std::vector<std::string>& start_warnings() const { return start_warnings_; }

 private:
  PcdSourceOptions options_;
  std::vector<std::string> files_;
  bool preloaded_{false};
  std::vector<OrganizedCloud> loaded_;  // preloaded: one per file (empty when unreadable)
  std::vector<bool> usable_;
  std::vector<std::string> start_warnings_;
  std::size_t next_file_{0};
  std::uint64_t delivered_{0};
  std::uint64_t skipped_{0};
  FramePacer pacer_;
  char note_[Status::kReasonCapacity]{};
};

}  // namespace sqgrasp::capture
