// PNG images through libpng: 8-bit RGB (colour images) and 16-bit grey (label images,
// depth in millimetres), and a reader for what tests and tools need to check.
//
// Deterministic bytes: no time, text or gamma chunks, a fixed zlib level and filter
// choice, and samples laid out big-endian by this code (not by the host), so the same
// pixels give the same file on any machine with the same zlib. Errors are FormatError
// lines "PATH: what is wrong"; a PNG is written or read at the edges, never per frame.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io {

// Encodes width x height pixels, row-major. Throws FormatError on a size that does not
// match (pixels.size() != width * height) or on a libpng failure.
std::string EncodePngRgb(int width, int height, const std::vector<Rgb>& pixels);
std::string EncodePngGray16(int width, int height, const std::vector<std::uint16_t>& pixels);

void WritePngRgb(const std::string& path, int width, int height, const std::vector<Rgb>& pixels);
void WritePngGray16(const std::string& path, int width, int height,
                    const std::vector<std::uint16_t>& pixels);

// An 8-bit RGB PNG encoder that allocates nothing after construction, for snapshots from a
// frame loop: libpng and zlib get a preallocated arena (png_create_write_struct_2 with this
// writer's own malloc/free), the encoded bytes go into a preallocated buffer, and the file
// is written with open/write/close. The bytes are those of EncodePngRgb for the same pixels.
class PngWriter {
 public:
  // Sized for images up to max_width x max_height.
  PngWriter(int max_width, int max_height);
  ~PngWriter();
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  // Encodes width x height row-major pixels into bytes(). kInvalidArgument for a size
  // outside the capacity, kCapacityExceeded when the arena or the buffer runs out, with
  // libpng's reason.
  Status Encode(int width, int height, const Rgb* pixels);
  // Encode, then write the bytes to `path` (created or truncated); kNotFound with the
  // system's reason when the file cannot be written, and for a symbolic link at `path`
  // (refused, never followed).
  Status WriteFile(const char* path, int width, int height, const Rgb* pixels);

  // The last Encode's bytes (valid until the next Encode).
  std::string_view bytes() const { return {reinterpret_cast<const char*>(out_), out_size_}; }
  // The most arena bytes one Encode has used, and the arena's size.
  std::size_t arena_high_water() const { return arena_high_water_; }
  std::size_t arena_capacity() const { return arena_capacity_; }

  // libpng's hooks (public for the C callbacks only).
  void* ArenaAlloc(std::size_t n);
  bool Append(const unsigned char* data, std::size_t n);

 private:
  int max_width_;
  int max_height_;
  unsigned char* arena_{nullptr};
  std::size_t arena_capacity_{0};
  std::size_t arena_used_{0};
  std::size_t arena_high_water_{0};
  unsigned char* out_{nullptr};
  std::size_t out_capacity_{0};
  std::size_t out_size_{0};
  char error_[160]{};
};

// A decoded image: `channels` samples per pixel (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA;
// palettes are expanded to RGB), each 8 or 16 bits as in the file, row-major.
struct PngImage {
  int width{0};
  int height{0};
  int channels{0};
  int bit_depth{0};
  std::vector<std::uint16_t> samples;

  std::uint16_t at(int u, int v, int channel = 0) const {
    return samples[(static_cast<std::size_t>(v) * width + u) * channels + channel];
  }
};

// Decodes PNG bytes; `name` is used in error messages. Images above 100 megapixels are
// refused.
PngImage DecodePng(std::string_view bytes, const std::string& name);
PngImage ReadPngFile(const std::string& path);

}  // namespace sqgrasp::io
