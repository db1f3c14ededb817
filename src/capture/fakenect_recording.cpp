// The fakenect recording writer of fakenect_recording.hpp.
#include "sqgrasp/capture/fakenect_recording.hpp"

#include <bit>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "sqgrasp/capture/kinect_depth.hpp"

namespace sqgrasp::capture {
namespace {

void WriteBytes(const std::string& path, const std::string& header, const void* data,
                std::size_t size) {
  std::ofstream out(path, std::ios::binary);
  out << header;
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) throw io::FormatError(path + ": cannot write");
}

}  // namespace

FakenectRecordingWriter::FakenectRecordingWriter(std::string folder) : folder_(std::move(folder)) {
  std::error_code ec;
  std::filesystem::create_directories(folder_, ec);
  if (!std::filesystem::is_directory(folder_))
    throw io::FormatError(folder_ + ": cannot create the recording folder (" + ec.message() + ")");
}

void FakenectRecordingWriter::Add(const std::uint16_t* raw, const Rgb* rgb) {
  const double t = (frames_ + 1) * kRecordingFramePeriod;
  const unsigned timestamp = static_cast<unsigned>(frames_) * 2000000u;
  char name[96];
  const std::size_t pixels = static_cast<std::size_t>(kRecordingWidth) * kRecordingHeight;
  if (rgb != nullptr) {
    // Half a period before its depth frame: the Kinect's two cameras are not in step,
    // and a replayed depth frame finds this colour image already delivered.
    std::snprintf(name, sizeof(name), "r-%.6f-%u.ppm", t - 0.5 * kRecordingFramePeriod, timestamp);
    static_assert(sizeof(Rgb) == 3);
    WriteBytes(folder_ + "/" + name, "P6 640 480 255\n", rgb, pixels * 3);
    index_.emplace_back(name);
  }
  std::snprintf(name, sizeof(name), "d-%.6f-%u.pgm", t, timestamp);
  // Little-endian uint16, as the device buffer on every platform sqgrasp targets.
  static_assert(std::endian::native == std::endian::little);
  WriteBytes(folder_ + "/" + name, "P5 640 480 65535\n", raw, pixels * 2);
  index_.emplace_back(name);
  ++frames_;
}

void FakenectRecordingWriter::Finish() {
  const std::string path = folder_ + "/INDEX.txt";
  std::ofstream out(path, std::ios::binary);
  for (const std::string& line : index_) out << line << '\n';
  out.close();
  if (!out) throw io::FormatError(path + ": cannot write");
}

void RawFromCloud(const OrganizedCloud& cloud, std::uint16_t* raw) {
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    raw[i] = IsFinite(cloud[i]) ? kinect::RawFromDepth(cloud[i].z()) : kinect::kNoReading;
  }
}

}  // namespace sqgrasp::capture
