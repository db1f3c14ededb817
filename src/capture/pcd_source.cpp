// The pcd FrameSource of pcd_source.hpp.
#include "sqgrasp/capture/pcd_source.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "sqgrasp/io/pcd.hpp"

namespace sqgrasp::capture {
namespace {

namespace fs = std::filesystem;

// Shell-style match of `*` and `?` (no character classes).
bool GlobMatch(const char* pattern, const char* text) {
  if (*pattern == '\0') return *text == '\0';
  if (*pattern == '*') {
    for (const char* t = text;; ++t) {
      if (GlobMatch(pattern + 1, t)) return true;
      if (*t == '\0') return false;
    }
  }
  if (*text == '\0') return false;
  return (*pattern == '?' || *pattern == *text) && GlobMatch(pattern + 1, text + 1);
}

Status ListFolder(const fs::path& folder, const std::string& pattern, const std::string& what,
                  std::vector<std::string>* files) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    return Status::Error(StatusCode::kInvalidArgument, "%s: not a folder", folder.c_str());
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = entry.path().filename().string();
    if (GlobMatch(pattern.c_str(), name.c_str())) files->push_back(entry.path().string());
  }
  if (ec)
    return Status::Error(StatusCode::kInvalidArgument, "%s: %s", folder.c_str(),
                         ec.message().c_str());
  std::sort(files->begin(), files->end());
  if (files->empty())
    return Status::Error(StatusCode::kInvalidArgument, "%s: no file matches", what.c_str());
  return Status::Ok();
}

void CopyCloud(const OrganizedCloud& from, OrganizedCloud& to) {
  if (to.width() != from.width() || to.height() != from.height()) {
    if (!to.Reset(from.width(), from.height())) return;
  }
  std::copy_n(from.data(), from.size(), to.data());
  if (to.has_rgb()) {
    for (std::size_t i = 0; i < from.size(); ++i) to.rgb(i) = from.has_rgb() ? from.rgb(i) : Rgb{};
  }
}

}  // namespace

Status ResolvePcdFiles(const PcdSourceOptions& options, std::vector<std::string>* files) {
  files->clear();
  if (const Status s = options.Validate(); !s.ok()) return s;
  if (!options.files.empty()) {
    *files = options.files;
    return Status::Ok();
  }
  if (!options.folder.empty()) return ListFolder(options.folder, "*.pcd", options.folder, files);
  const fs::path glob(options.glob);
  const fs::path folder = glob.has_parent_path() ? glob.parent_path() : fs::path(".");
  return ListFolder(folder, glob.filename().string(), options.glob, files);
}

Status PcdSource::Start() {
  if (const Status s = ResolvePcdFiles(options_, &files_); !s.ok()) return s;
  std::uintmax_t total_bytes = 0;
  for (const std::string& f : files_) {
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(f, ec);
    if (!ec) total_bytes += size;
  }
  preloaded_ = total_bytes <= static_cast<std::uintmax_t>(options_.memory_budget_mb) << 20;
  loaded_.clear();
  usable_.assign(files_.size(), true);
  start_warnings_.clear();
  if (preloaded_) {
    loaded_.resize(files_.size());
    std::size_t usable = 0;
    for (std::size_t i = 0; i < files_.size(); ++i) {
      try {
        io::PcdData data = io::ReadPcdFile(files_[i]);
        loaded_[i] = std::move(data.cloud);
        ++usable;
      } catch (const io::FormatError& e) {
        usable_[i] = false;
        start_warnings_.push_back(e.what());
        ++skipped_;
      }
    }
    if (usable == 0)
      return Status::Error(StatusCode::kInvalidArgument, "pcd: none of the %zu files is readable",
                           files_.size());
  }
  next_file_ = 0;
  delivered_ = 0;
  pacer_.Start(options_.rate_hz);
  return Status::Ok();
}

FrameStatus PcdSource::Next(OrganizedCloud& cloud, FrameInfo& info, int timeout_ms) {
  note_[0] = '\0';
  info.note = note_;
  if (next_file_ >= files_.size() && !options_.repeat) return FrameStatus::kEndOfStream;
  if (!pacer_.WaitDue(timeout_ms)) return FrameStatus::kNoFrameYet;
  // At most one pass over the list per call: a list of unreadable files cannot spin.
  bool file_has_rgb = false;
  for (std::size_t tries = 0; tries < files_.size(); ++tries) {
    if (next_file_ >= files_.size()) {
      if (!options_.repeat) return FrameStatus::kEndOfStream;
      next_file_ = 0;
    }
    const std::size_t index = next_file_;
    if (!usable_[index]) {
      ++next_file_;
      continue;
    }
    if (preloaded_) {
      if (loaded_[index].size() > cloud.capacity()) {
        std::snprintf(note_, sizeof(note_), "%s: %dx%d points do not fit the frame (capacity %zu)",
                      files_[index].c_str(), loaded_[index].width(), loaded_[index].height(),
                      cloud.capacity());
        usable_[index] = false;
        ++skipped_;
        ++next_file_;
        continue;
      }
      CopyCloud(loaded_[index], cloud);
      file_has_rgb = loaded_[index].has_rgb();
    } else {
      try {
        file_has_rgb = io::ReadPcdFileInto(files_[index], cloud).has_rgb;
      } catch (const io::FormatError& e) {
        std::snprintf(note_, sizeof(note_), "%s", e.what());
        usable_[index] = false;
        ++skipped_;
        ++next_file_;
        continue;
      }
    }
    ++next_file_;
    info.frame_index = delivered_++;
    info.timestamp_s = MonotonicSeconds();
    info.device_timestamp = 0;
    info.source_index = index;
    info.dropped_total = 0;
    info.skipped_total = skipped_;
    info.has_rgb = cloud.has_rgb() && file_has_rgb;
    info.reconnected = false;
    CountFinite(cloud, info);
    return FrameStatus::kFrame;
  }
  info.skipped_total = skipped_;
  return FrameStatus::kEndOfStream;
}

void PcdSource::Stop() {}

}  // namespace sqgrasp::capture
