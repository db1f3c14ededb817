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
