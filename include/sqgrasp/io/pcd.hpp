// PCD (Point Cloud Library's point-cloud file format, v0.7) reader and writer.
//
// Reads DATA ascii, binary and binary_compressed (PCL's layout: uint32 compressed size,
// uint32 uncompressed size, then one LZF block holding the fields column-wise: every x,
// then every y, ...). Keeps x y z (TYPE F, SIZE 4, or SIZE 8 converted to float) and,
// when present, rgb or rgba as PCL packs them (the 32 bits are 0x00RRGGBB or 0xAARRGGBB,
// whether TYPE is F, U or I) and label (TYPE U or I, COUNT 1: a per-point integer such as
// a ground-truth segment id; ReadPcdFile/ReadPcdBuffer keep it in PcdData::labels, negative
// values read as 0); every other field is skipped by its SIZE and COUNT.
// Organized clouds (HEIGHT > 1) keep their grid; unorganized ones have height 1.
//
// Input is untrusted: every size is checked against the bytes actually present before
// anything is allocated, points are capped at kMaxPcdPoints, and every problem is one
// FormatError line "NAME: what is wrong". Nothing here crashes, hangs or allocates without
// bound on a malformed file. Data are read in the host's byte order, as PCL writes them
// (little-endian on every platform sqgrasp targets).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io {

// Larger than any depth camera frame by two orders of magnitude; a header claiming more is
// garbage, not a cloud.
inline constexpr std::size_t kMaxPcdPoints = 50'000'000;
// The header must end (its DATA line) within this many bytes.
inline constexpr std::size_t kMaxPcdHeaderBytes = 64 * 1024;
// Decoded point data (POINTS x the bytes of one point) and whole files are refused above
// these, whatever the capacity: 1 GiB holds 200 Kinect frames.
inline constexpr std::size_t kMaxPcdDataBytes = std::size_t{1} << 30;
inline constexpr std::size_t kMaxPcdFileBytes = std::size_t{1} << 30;

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };

// "ascii" | "binary" | "binary_compressed", as in the DATA line.
const char* ToString(PcdEncoding encoding);

struct PcdHeader {
  std::vector<std::string> fields;  // FIELDS, in file order
  int width{0};
  int height{0};
  std::size_t points{0};  // == width * height
  PcdEncoding encoding{PcdEncoding::kBinary};
  bool has_rgb{false};    // the file has an rgb or rgba field
  bool has_label{false};  // the file has a label field
  // VIEWPOINT: translation tx ty tz, then quaternion qw qx qy qz. Kept for information only;
  // the x y z data are never transformed by it.
  double viewpoint[7]{0, 0, 0, 1, 0, 0, 0};
};

struct PcdData {
  PcdHeader header;
  OrganizedCloud cloud;  // width x height, capacity == points, colours when has_rgb
  // The label field per point (same order as the cloud), when header.has_label; else empty.
  std::vector<std::uint32_t> labels;
};

// Reads a file; throws FormatError "PATH: problem" (also when it cannot be opened; PATH as
// ShownPath() shows it). The header is read and checked first: a file that declares more
// than `max_points` points (the caller's capacity) or kMaxPcdDataBytes of data is refused
// before the rest is read or anything is allocated for it. Only a regular file is read.
//
// After the data the header declares, nothing may follow but padding (NUL bytes and
// whitespace, as PCL's writer leaves at the end of binary_compressed files); other bytes
// are refused in all three encodings.
PcdData ReadPcdFile(const std::string& path, std::size_t max_points = kMaxPcdPoints);
// Parses PCD bytes the same way; `name` is used in error messages as it is.
PcdData ReadPcdBuffer(std::string_view bytes, const std::string& name,
                      std::size_t max_points = kMaxPcdPoints);
// The header of a file only (its first kMaxPcdHeaderBytes are read).
PcdHeader ReadPcdHeaderFile(const std::string& path);

// Reads a file into storage sized beforehand (a replay capture loop reuses one cloud):
// the cloud is reshaped with Reset() and never reallocated. Throws FormatError when the
// file has more points than cloud.capacity(). Colours are filled only when both the file
// and the cloud have them (otherwise the cloud's colours stay black). On any FormatError
// the cloud's contents are unspecified. The file bytes themselves are read into a
// temporary buffer, so this is a start-up/replay call, not a per-frame one. The header is
// checked against the capacity before the file is read whole.
PcdHeader ReadPcdFileInto(const std::string& path, OrganizedCloud& cloud);

// Writes x y z (float32) and, when cloud.has_rgb(), rgb: WIDTH x HEIGHT as the cloud is
// shaped (organized when height > 1), VIEWPOINT 0 0 0 1 0 0 0. In binary encodings rgb is
// TYPE F float-packed (0x00RRGGBB bits), as PCL writes PointXYZRGB. In ascii it is written
// as TYPE U, the same 32 bits as a decimal integer: a float-packed colour is a subnormal
// float, which many text parsers (iostream among them) reject.
// Throws FormatError "PATH: ..." when the file cannot be written.
void WritePcdFile(const std::string& path, const OrganizedCloud& cloud, PcdEncoding encoding);
std::string WritePcdBuffer(const OrganizedCloud& cloud, PcdEncoding encoding);

}  // namespace sqgrasp::io
