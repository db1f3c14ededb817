// PCD reader and writer (see pcd.hpp). The reader first parses and validates the whole
// header against the bytes that follow it, and only then allocates; the three DATA
// encodings share one field layout, differing only in where a field's values live.
#include "sqgrasp/io/pcd.hpp"

#include <lzf.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <span>

#include "sqgrasp/io/file_bytes.hpp"
#include "text_parse.hpp"

namespace sqgrasp::io {
namespace {

using internal::AppendBytes;
using internal::AppendFloatText;
using internal::IsSpace;
using internal::ParseInteger;
using internal::ParseReal;
using internal::Quote;
using internal::Tokenize;

static_assert(std::endian::native == std::endian::little,
              "PCD data are host order as PCL writes them; sqgrasp reads little-endian files");

// Bounds that no real file comes near; they keep every product below overflow
// (kMaxPcdPoints * kMaxPointBytes < 2^62) and every allocation proportional to the input.
constexpr std::size_t kMaxFields = 1024;
constexpr int kMaxCount = 1 << 16;
constexpr std::size_t kMaxPointBytes = 1 << 16;
// An LZF back-reference of 3 bytes expands to at most 264: no valid block grows more.
constexpr std::uint64_t kMaxLzfRatio = 88;

struct Field {
  std::string name;
  int size{0};
  char type{0};
  int count{1};
  std::size_t offset{0};  // from the start of a point, in the row-wise binary layout
  std::size_t bytes() const { return static_cast<std::size_t>(size) * count; }
};

struct Layout {
  std::vector<Field> fields;
  std::size_t point_bytes{0};
  std::size_t values_per_point{0};  // ascii tokens per point (sum of COUNT)
  int x{-1};
  int y{-1};
  int z{-1};
  int rgb{-1};    // rgb or rgba, whichever comes first
  int label{-1};  // label (TYPE U or I, COUNT 1)
};

struct ParsedHeader {
  PcdHeader header;
  Layout layout;
  std::size_t data_offset{0};  // first byte after the DATA line
  int data_line{0};            // 1-based line number of the DATA line
};

class HeaderParser {
 public:
  HeaderParser(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}

  ParsedHeader Parse() {
    ParsedHeader out;
    std::size_t pos = 0;
    int line_no = 0;
    std::vector<std::string_view> tokens;
    while (true) {
      if (pos >= bytes_.size()) {
        Fail(line_no == 0 ? "empty file" : "header has no DATA line (not a PCD file?)");
      }
      const std::size_t nl = bytes_.find('\n', pos);
      const std::size_t end = nl == std::string_view::npos ? bytes_.size() : nl;
      // The same answer whether the whole file or only its first kMaxPcdHeaderBytes + 1
      // bytes are parsed (ReadPcdFile reads the header alone first).
      if (end > kMaxPcdHeaderBytes) {
        Fail("no DATA line in the first " + std::to_string(kMaxPcdHeaderBytes) +
             " bytes (not a PCD file?)");
      }
      const std::string_view line = bytes_.substr(pos, end - pos);
      pos = nl == std::string_view::npos ? bytes_.size() : nl + 1;
      ++line_no;
      line_ = line_no;
      Tokenize(line, tokens, kMaxFields + 1);
      if (tokens.empty() || tokens.front().front() == '#') continue;
      const std::string_view key = tokens.front();
      const std::span<const std::string_view> values(tokens.data() + 1, tokens.size() - 1);
      if (key == "DATA") {
        ReadData(values, out.header);
        out.data_offset = pos;
        out.data_line = line_no;
        break;
      }
      if (key == "VERSION") {
        Once(seen_version_, key);
        if (values.size() != 1) FailLine("VERSION needs one value");
        // PCL writes "0.7" or ".7"; older files say 0.5 or 0.6.
        const auto version = ParseReal<double>(values[0]);
        if (!version || !(*version >= 0.5 && *version <= 0.7)) {
          FailLine("VERSION " + Quote(values[0]) + " is not a PCD version (0.5 to 0.7)");
        }
      } else if (key == "FIELDS") {
        Once(seen_fields_, key);
        if (values.empty()) FailLine("FIELDS lists no field");
        if (values.size() > kMaxFields) FailLine("FIELDS lists more than 1024 fields");
        for (const auto v : values) out.header.fields.emplace_back(v);
      } else if (key == "SIZE") {
        Once(seen_size_, key);
        ReadIntList(key, values, sizes_);
      } else if (key == "TYPE") {
        Once(seen_type_, key);
        for (const auto v : values) {
          if (v.size() != 1) FailLine("TYPE " + Quote(v) + " is not one of F, I, U");
          types_.push_back(v.front());
        }
      } else if (key == "COUNT") {
        Once(seen_count_, key);
        ReadIntList(key, values, counts_);
      } else if (key == "WIDTH") {
        Once(seen_width_, key);
        width_ = ReadCount(key, values);
      } else if (key == "HEIGHT") {
        Once(seen_height_, key);
        height_ = ReadCount(key, values);
      } else if (key == "POINTS") {
        Once(seen_points_, key);
        points_ = ReadCount(key, values);
      } else if (key == "VIEWPOINT") {
        Once(seen_viewpoint_, key);
        if (values.size() != 7) FailLine("VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
        for (int i = 0; i < 7; ++i) {
          const auto v = ParseReal<double>(values[i]);
          if (!v || !std::isfinite(*v))
            FailLine("VIEWPOINT value " + Quote(values[i]) + " is not a number");
          out.header.viewpoint[i] = *v;
        }
      } else {
        FailLine("unknown header line starting " + Quote(key) + " (not a PCD file?)");
      }
    }
    Validate(out);
    return out;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const { throw FormatError(name_ + ": " + what); }
  [[noreturn]] void FailLine(const std::string& what) const {
    Fail("header line " + std::to_string(line_) + ": " + what);
  }

  void Once(bool& seen, std::string_view key) const {
    if (seen) FailLine("second " + std::string(key) + " line");
    seen = true;
  }

  void ReadIntList(std::string_view key, std::span<const std::string_view> values,
                   std::vector<int>& out) const {
    if (values.size() > kMaxFields) FailLine(std::string(key) + " has more than 1024 entries");
    for (const auto v : values) {
      const auto n = ParseInteger<int>(v);
      if (!n) FailLine(std::string(key) + " value " + Quote(v) + " is not a whole number");
      out.push_back(*n);
    }
  }

  std::size_t ReadCount(std::string_view key, std::span<const std::string_view> values) const {
    if (values.size() != 1) FailLine(std::string(key) + " needs one value");
    const auto n = ParseInteger<long long>(values[0]);
    if (!n || *n < 0) {
      FailLine(std::string(key) + " " + Quote(values[0]) + " is not a whole number >= 0");
    }
    if (static_cast<unsigned long long>(*n) > kMaxPcdPoints) {
      FailLine(std::string(key) + " " + std::to_string(*n) + " exceeds the limit of " +
               std::to_string(kMaxPcdPoints) + " points");
    }
    return static_cast<std::size_t>(*n);
  }

  void ReadData(std::span<const std::string_view> values, PcdHeader& header) const {
    if (values.size() != 1) FailLine("DATA needs one value (ascii, binary, binary_compressed)");
    if (values[0] == "ascii") {
      header.encoding = PcdEncoding::kAscii;
    } else if (values[0] == "binary") {
      header.encoding = PcdEncoding::kBinary;
    } else if (values[0] == "binary_compressed") {
      header.encoding = PcdEncoding::kBinaryCompressed;
    } else {
      FailLine("unknown DATA " + Quote(values[0]) + " (ascii, binary, binary_compressed)");
    }
  }

  void Validate(ParsedHeader& out) const {
    PcdHeader& h = out.header;
    Layout& L = out.layout;
    if (!seen_fields_) Fail("header has no FIELDS line");
    if (!seen_size_) Fail("header has no SIZE line");
    if (!seen_type_) Fail("header has no TYPE line");
    if (!seen_width_) Fail("header has no WIDTH line");
    if (!seen_height_) Fail("header has no HEIGHT line");
    const std::size_t n = h.fields.size();
    auto mismatch = [&](const char* key, std::size_t got) {
      Fail(std::string(key) + " has " + std::to_string(got) + " entries but FIELDS has " +
           std::to_string(n));
    };
    if (sizes_.size() != n) mismatch("SIZE", sizes_.size());
    if (types_.size() != n) mismatch("TYPE", types_.size());
    if (seen_count_ && counts_.size() != n) mismatch("COUNT", counts_.size());

    L.fields.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      Field& f = L.fields[i];
      f.name = h.fields[i];
      f.size = sizes_[i];
      f.type = types_[i];
      f.count = seen_count_ ? counts_[i] : 1;
      const std::string what = "field " + Quote(f.name);
      if (f.type != 'F' && f.type != 'I' && f.type != 'U') {
        Fail(what + " has unknown TYPE " + Quote(std::string_view(&f.type, 1)) + " (F, I, U)");
      }
      if (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8) {
        Fail(what + " has SIZE " + std::to_string(f.size) + " (1, 2, 4 or 8)");
      }
      if (f.type == 'F' && f.size < 4)
        Fail(what + " has TYPE F with SIZE " + std::to_string(f.size) + " (4 or 8)");
      if (f.count < 1 || f.count > kMaxCount) {
        Fail(what + " has COUNT " + std::to_string(f.count) + " (1 to 65536)");
      }
      f.offset = L.point_bytes;
      L.point_bytes += f.bytes();
      L.values_per_point += static_cast<std::size_t>(f.count);
      if (L.point_bytes > kMaxPointBytes) Fail("a point is larger than 65536 bytes");

      int* slot = nullptr;
      if (f.name == "x") slot = &L.x;
      if (f.name == "y") slot = &L.y;
      if (f.name == "z") slot = &L.z;
      if (slot != nullptr) {
        if (*slot >= 0) Fail(what + " appears twice");
        if (f.type != 'F' || f.count != 1) {
          Fail(what + " must be TYPE F SIZE 4 (or 8) COUNT 1, got " + f.type + " " +
               std::to_string(f.size) + " " + std::to_string(f.count));
        }
        *slot = static_cast<int>(i);
      } else if ((f.name == "rgb" || f.name == "rgba") && L.rgb < 0) {
        if (f.size != 4 || f.count != 1) {
          Fail(what + " must be SIZE 4 COUNT 1 (packed colour), got SIZE " +
               std::to_string(f.size) + " COUNT " + std::to_string(f.count));
        }
        L.rgb = static_cast<int>(i);
      } else if (f.name == "label" && L.label < 0) {
        if (f.type == 'F' || f.count != 1) {
          Fail(what + " must be TYPE U or I COUNT 1 (an integer per point), got TYPE " + f.type +
               " COUNT " + std::to_string(f.count));
        }
        L.label = static_cast<int>(i);
      }
    }
    if (L.x < 0) Fail("missing field 'x'");
    if (L.y < 0) Fail("missing field 'y'");
    if (L.z < 0) Fail("missing field 'z'");
    h.has_rgb = L.rgb >= 0;
    h.has_label = L.label >= 0;

    const std::uint64_t wh = static_cast<std::uint64_t>(width_) * height_;
    if (wh > kMaxPcdPoints) {
      Fail("WIDTH*HEIGHT = " + std::to_string(wh) + " exceeds the limit of " +
           std::to_string(kMaxPcdPoints) + " points");
    }
    if (seen_points_ && points_ != wh) {
      Fail("WIDTH*HEIGHT = " + std::to_string(width_) + "*" + std::to_string(height_) + " = " +
           std::to_string(wh) + " but POINTS = " + std::to_string(points_));
    }
    if (wh == 0 && (width_ != 0 || height_ > 1)) {
      Fail("WIDTH " + std::to_string(width_) + " HEIGHT " + std::to_string(height_) +
           " has no points");
    }
    h.width = static_cast<int>(width_);
    h.height = static_cast<int>(height_);
    h.points = static_cast<std::size_t>(wh);
  }

  std::string_view bytes_;
  const std::string& name_;
  int line_{0};
  bool seen_version_{false}, seen_fields_{false}, seen_size_{false}, seen_type_{false},
      seen_count_{false}, seen_width_{false}, seen_height_{false}, seen_points_{false},
      seen_viewpoint_{false};
  std::vector<int> sizes_;
  std::vector<char> types_;
  std::vector<int> counts_;
  std::size_t width_{0};
  std::size_t height_{0};
  std::size_t points_{0};
};

// What may follow the declared data, in every encoding: nothing, or padding (NUL bytes,
// as PCL's binary_compressed writer leaves, and whitespace). Anything else is refused.
bool IsPadding(std::string_view rest) {
  return std::all_of(rest.begin(), rest.end(),
                     [](char c) { return c == '\0' || c == '\n' || IsSpace(c); });
}

Rgb UnpackRgb(std::uint32_t v) {
  return Rgb{static_cast<std::uint8_t>((v >> 16) & 0xffu),
             static_cast<std::uint8_t>((v >> 8) & 0xffu), static_cast<std::uint8_t>(v & 0xffu)};
}

std::uint32_t PackRgb(const Rgb& c) {
  return (static_cast<std::uint32_t>(c.r) << 16) | (static_cast<std::uint32_t>(c.g) << 8) | c.b;
}

float LoadCoordinate(const char* p, int size) {
  if (size == 4) {
    float f;
    std::memcpy(&f, p, 4);
    return f;
  }
  double d;
  std::memcpy(&d, p, 8);
  return static_cast<float>(d);
}

// An integer label of 1, 2, 4 or 8 bytes, signed (I) or not (U); negative and larger
// values than 32 bits hold are clamped to 0 and 2^32 - 1.
std::uint32_t LoadLabel(const char* p, const Field& fd) {
  std::uint64_t u = 0;
  std::memcpy(&u, p, static_cast<std::size_t>(fd.size));  // little-endian host
  if (fd.type == 'I') {
    const int shift = 64 - 8 * fd.size;
    const std::int64_t v = static_cast<std::int64_t>(u << shift) >> shift;
    if (v < 0) return 0;
    u = static_cast<std::uint64_t>(v);
  }
  return u > 0xffffffffu ? 0xffffffffu : static_cast<std::uint32_t>(u);
}

// Binary and binary_compressed: field f of point i is at base(f) + i * stride(f); row-wise
// data have base = offset, stride = point size; column-wise data (the LZF block) have
// base = points * offset, stride = the field's own size.
void DecodeBinary(const char* data, std::size_t points, const Layout& L, bool column_wise,
                  bool fill_rgb, OrganizedCloud& cloud, std::uint32_t* labels) {
  auto base = [&](int f) {
    const Field& fd = L.fields[static_cast<std::size_t>(f)];
    return data + (column_wise ? points * fd.offset : fd.offset);
  };
  auto stride = [&](int f) {
    return column_wise ? L.fields[static_cast<std::size_t>(f)].bytes() : L.point_bytes;
  };
  const int axes[3] = {L.x, L.y, L.z};
  for (int a = 0; a < 3; ++a) {
    const char* p = base(axes[a]);
    const std::size_t s = stride(axes[a]);
    const int size = L.fields[static_cast<std::size_t>(axes[a])].size;
    for (std::size_t i = 0; i < points; ++i, p += s) cloud[i][a] = LoadCoordinate(p, size);
  }
  if (fill_rgb) {
    const char* p = base(L.rgb);
    const std::size_t s = stride(L.rgb);
    for (std::size_t i = 0; i < points; ++i, p += s) {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      cloud.rgb(i) = UnpackRgb(v);
    }
  }
  if (labels != nullptr) {
    const char* p = base(L.label);
    const std::size_t s = stride(L.label);
    const Field& fd = L.fields[static_cast<std::size_t>(L.label)];
    for (std::size_t i = 0; i < points; ++i, p += s) labels[i] = LoadLabel(p, fd);
  }
}

class AsciiDecoder {
 public:
  AsciiDecoder(const ParsedHeader& h, std::string_view data, const std::string& name)
      : h_(h), data_(data), name_(name) {}

  void Decode(bool fill_rgb, OrganizedCloud& cloud, std::uint32_t* labels) {
    const Layout& L = h_.layout;
    std::vector<std::string_view> tokens;
    tokens.reserve(L.values_per_point);
    std::size_t pos = 0;
    int line_no = h_.data_line;
    for (std::size_t i = 0; i < h_.header.points; ++i) {
      // Next non-blank line.
      while (true) {
        if (pos >= data_.size()) {
          Fail("truncated ascii data: " + std::to_string(i) + " of " +
               std::to_string(h_.header.points) + " points");
        }
        const std::size_t nl = data_.find('\n', pos);
        const std::size_t end = nl == std::string_view::npos ? data_.size() : nl;
        Tokenize(data_.substr(pos, end - pos), tokens, L.values_per_point);
        pos = nl == std::string_view::npos ? data_.size() : nl + 1;
        ++line_no;
        if (!tokens.empty()) break;
      }
      line_ = line_no;
      if (tokens.size() != L.values_per_point) {
        FailAt(i,
               "expected " + std::to_string(L.values_per_point) + " values, got " +
                   (tokens.size() > L.values_per_point ? "more" : std::to_string(tokens.size())));
      }
      std::size_t t = 0;
      for (std::size_t f = 0; f < L.fields.size(); ++f) {
        const Field& fd = L.fields[f];
        const int fi = static_cast<int>(f);
        if (fi == L.x || fi == L.y || fi == L.z) {
          const int axis = fi == L.x ? 0 : (fi == L.y ? 1 : 2);
          const std::optional<float> v = fd.size == 4
                                             ? ParseReal<float>(tokens[t])
                                             : ParseAs<float>(ParseReal<double>(tokens[t]));
          if (!v) NotANumber(i, fd, tokens[t]);
          cloud[i][axis] = *v;
          ++t;
        } else if (fi == L.rgb) {
          const std::optional<std::uint32_t> bits = ParseColour(fd, tokens[t]);
          if (!bits) NotANumber(i, fd, tokens[t]);
          if (fill_rgb) cloud.rgb(i) = UnpackRgb(*bits);
          ++t;
        } else if (fi == L.label) {
          const std::optional<std::int64_t> v = ParseInteger<std::int64_t>(tokens[t]);
          if (!v) NotANumber(i, fd, tokens[t]);
          if (labels != nullptr) {
            labels[i] =
                *v < 0 ? 0u : static_cast<std::uint32_t>(std::min<std::int64_t>(*v, 0xffffffff));
          }
          ++t;
        } else {
          for (int c = 0; c < fd.count; ++c, ++t) {
            if (!ParseReal<double>(tokens[t])) NotANumber(i, fd, tokens[t]);
          }
        }
      }
    }
    if (!IsPadding(data_.substr(std::min(pos, data_.size())))) {
      Fail("ascii data has more than POINTS = " + std::to_string(h_.header.points) + " lines");
    }
  }

 private:
  template <typename T>
  static std::optional<T> ParseAs(std::optional<double> d) {
    if (!d) return std::nullopt;
    return static_cast<T>(*d);
  }

  // PCL writes a float-packed rgb as the decimal integer of its bits (the float itself is
  // a subnormal or NaN); other writers print the float. U and I fields are integers.
  static std::optional<std::uint32_t> ParseColour(const Field& fd, std::string_view s) {
    const bool all_digits =
        !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
    if (fd.type == 'F' && !all_digits) {
      const auto f = ParseReal<float>(s);
      if (!f) return std::nullopt;
      return std::bit_cast<std::uint32_t>(*f);
    }
    if (fd.type == 'I' && !all_digits) {
      const auto v = ParseInteger<std::int32_t>(s);
      if (!v) return std::nullopt;
      return static_cast<std::uint32_t>(*v);
    }
    return ParseInteger<std::uint32_t>(s);
  }

  [[noreturn]] void Fail(const std::string& what) const { throw FormatError(name_ + ": " + what); }
  [[noreturn]] void FailAt(std::size_t i, const std::string& what) const {
    Fail("point " + std::to_string(i) + " (line " + std::to_string(line_) + "): " + what);
  }
  [[noreturn]] void NotANumber(std::size_t i, const Field& fd, std::string_view token) const {
    FailAt(i, Quote(token) + " is not a number (field " + Quote(fd.name) + ")");
  }

  const ParsedHeader& h_;
  std::string_view data_;
  const std::string& name_;
  int line_{0};
};

// Refuses a header that declares more than `max_points` points, or more decoded data than
// kMaxPcdDataBytes, before anything is allocated or decoded.
void CheckCapacity(const ParsedHeader& h, std::size_t max_points, const std::string& name) {
  const std::size_t points = h.header.points;
  if (points > max_points) {
    throw FormatError(name + ": the header declares " + std::to_string(points) + " points (" +
                      std::to_string(h.header.width) + "x" + std::to_string(h.header.height) +
                      "), more than the capacity of " + std::to_string(max_points));
  }
  const std::uint64_t need = static_cast<std::uint64_t>(points) * h.layout.point_bytes;
  if (need > kMaxPcdDataBytes) {
    throw FormatError(name + ": the header declares " + std::to_string(need) +
                      " bytes of point data, more than the limit of " +
                      std::to_string(kMaxPcdDataBytes));
  }
}

// Checks that the bytes after the header can hold the points, before anything is allocated,
// and for binary_compressed inflates the LZF block into `inflated`. Returns the bytes to decode.
std::string_view CheckData(const ParsedHeader& h, std::string_view bytes, const std::string& name,
                           std::string& inflated) {
  auto fail = [&](const std::string& what) { throw FormatError(name + ": " + what); };
  const std::string_view data = bytes.substr(std::min(h.data_offset, bytes.size()));
  const std::size_t points = h.header.points;
  const std::uint64_t need = static_cast<std::uint64_t>(points) * h.layout.point_bytes;
  auto check_trailing = [&](std::string_view rest) {
    if (!IsPadding(rest)) {
      fail(std::string(ToString(h.header.encoding)) + " data: " + std::to_string(rest.size()) +
           " bytes after the " + std::to_string(points) +
           " points the header declares (only NUL or whitespace padding may follow)");
    }
  };
  switch (h.header.encoding) {
    case PcdEncoding::kAscii: {
      // Each value takes at least one character and one separator.
      const std::uint64_t min_chars = points == 0 ? 0 : 2 * points * h.layout.values_per_point - 1;
      if (data.size() < min_chars) {
        fail("truncated ascii data: " + std::to_string(points) + " points of " +
             std::to_string(h.layout.values_per_point) + " values need at least " +
             std::to_string(min_chars) + " bytes, " + std::to_string(data.size()) +
             " after the header");
      }
      return data;
    }
    case PcdEncoding::kBinary:
      if (data.size() < need) {
        fail("truncated binary data: " + std::to_string(points) + " points need " +
             std::to_string(need) + " bytes, " + std::to_string(data.size()) + " after the header");
      }
      check_trailing(data.substr(need));
      return data;
    case PcdEncoding::kBinaryCompressed: {
      if (data.size() < 8) {
        fail("truncated binary_compressed data: " + std::to_string(data.size()) +
             " bytes after the header, need 8 for the block sizes");
      }
      std::uint32_t compressed = 0;
      std::uint32_t uncompressed = 0;
      std::memcpy(&compressed, data.data(), 4);
      std::memcpy(&uncompressed, data.data() + 4, 4);
      if (uncompressed != need) {
        fail("binary_compressed block says " + std::to_string(uncompressed) +
             " uncompressed bytes, but " + std::to_string(points) + " points of " +
             std::to_string(h.layout.point_bytes) + " bytes need " + std::to_string(need));
      }
      if (compressed > data.size() - 8) {
        fail("truncated binary_compressed data: LZF block of " + std::to_string(compressed) +
             " bytes, " + std::to_string(data.size() - 8) + " present");
      }
      check_trailing(data.substr(8 + compressed));
      if (need == 0) return {};
      if (need > kMaxLzfRatio * compressed) {
        fail("binary_compressed block of " + std::to_string(compressed) + " bytes cannot hold " +
             std::to_string(need) + " bytes of LZF data");
      }
      inflated.resize(need);
      errno = 0;
      const unsigned int got = lzf_decompress(data.data() + 8, compressed, inflated.data(),
                                              static_cast<unsigned int>(need));
      if (got == 0) {
        fail(errno == E2BIG ? "bad LZF stream: it inflates to more than the " +
                                  std::to_string(need) + " bytes declared"
                            : std::string("bad LZF stream: corrupt compressed data"));
      }
      if (got != need) {
        fail("bad LZF stream: it inflates to " + std::to_string(got) + " bytes, " +
             std::to_string(need) + " declared");
      }
      return inflated;
    }
  }
  return data;
}

void DecodeData(const ParsedHeader& h, std::string_view data, const std::string& name,
                bool fill_rgb, OrganizedCloud& cloud, std::uint32_t* labels = nullptr) {
  switch (h.header.encoding) {
    case PcdEncoding::kAscii:
      AsciiDecoder(h, data, name).Decode(fill_rgb, cloud, labels);
      return;
    case PcdEncoding::kBinary:
      DecodeBinary(data.data(), h.header.points, h.layout, false, fill_rgb, cloud, labels);
      return;
    case PcdEncoding::kBinaryCompressed:
      DecodeBinary(data.data(), h.header.points, h.layout, true, fill_rgb, cloud, labels);
      return;
  }
}

}  // namespace

const char* ToString(PcdEncoding encoding) {
  switch (encoding) {
    case PcdEncoding::kAscii:
      return "ascii";
    case PcdEncoding::kBinary:
      return "binary";
    case PcdEncoding::kBinaryCompressed:
      return "binary_compressed";
  }
  return "unknown";
}

PcdData ReadPcdBuffer(std::string_view bytes, const std::string& name, std::size_t max_points) {
  const ParsedHeader h = HeaderParser(bytes, name).Parse();
  CheckCapacity(h, max_points, name);
  std::string inflated;
  const std::string_view data = CheckData(h, bytes, name, inflated);
  PcdData out{h.header,
              OrganizedCloud(h.header.width, h.header.height, h.header.has_rgb, h.header.points),
              {}};
  if (h.header.has_label) out.labels.assign(h.header.points, 0);
  DecodeData(h, data, name, h.header.has_rgb, out.cloud,
             h.header.has_label ? out.labels.data() : nullptr);
  return out;
}

PcdHeader ReadPcdHeaderFile(const std::string& path) {
  const std::string name = ShownPath(path);
  return HeaderParser(internal::ReadFilePrefix(path, kMaxPcdHeaderBytes + 1), name).Parse().header;
}

PcdData ReadPcdFile(const std::string& path, std::size_t max_points) {
  const std::string name = ShownPath(path);
  // The header alone first: a file that declares more than it may hold is refused before
  // its bytes are read.
  CheckCapacity(HeaderParser(internal::ReadFilePrefix(path, kMaxPcdHeaderBytes + 1), name).Parse(),
                max_points, name);
  return ReadPcdBuffer(internal::ReadFileBytes(path, kMaxPcdFileBytes, "PCD file"), name,
                       max_points);
}

PcdHeader ReadPcdFileInto(const std::string& path, OrganizedCloud& cloud) {
  const std::string name = ShownPath(path);
  CheckCapacity(HeaderParser(internal::ReadFilePrefix(path, kMaxPcdHeaderBytes + 1), name).Parse(),
                cloud.capacity(), name);
  const std::string bytes = internal::ReadFileBytes(path, kMaxPcdFileBytes, "PCD file");
  const ParsedHeader h = HeaderParser(bytes, name).Parse();
  CheckCapacity(h, cloud.capacity(), name);
  std::string inflated;
  const std::string_view data = CheckData(h, bytes, name, inflated);
  if (!cloud.Reset(h.header.width, h.header.height)) {
    throw FormatError(name + ": cannot shape the cloud as " + std::to_string(h.header.width) + "x" +
                      std::to_string(h.header.height));
  }
  DecodeData(h, data, name, h.header.has_rgb && cloud.has_rgb(), cloud);
  return h.header;
}

std::string WritePcdBuffer(const OrganizedCloud& cloud, PcdEncoding encoding) {
  const bool rgb = cloud.has_rgb();
  const std::size_t n = cloud.size();
  const char* rgb_type = encoding == PcdEncoding::kAscii ? "U" : "F";
  std::string out;
  out += "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n";
  out += rgb ? "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F " + std::string(rgb_type) +
                   "\nCOUNT 1 1 1 1\n"
             : std::string("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n");
  out += "WIDTH " + std::to_string(cloud.width()) + "\nHEIGHT " + std::to_string(cloud.height()) +
         "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA " + ToString(encoding) +
         "\n";
  const std::size_t point_bytes = rgb ? 16 : 12;
  switch (encoding) {
    case PcdEncoding::kAscii:
      out.reserve(out.size() + n * (rgb ? 48 : 36));
      for (std::size_t i = 0; i < n; ++i) {
        const Point3f& p = cloud[i];
        AppendFloatText(out, p.x());
        out += ' ';
        AppendFloatText(out, p.y());
        out += ' ';
        AppendFloatText(out, p.z());
        if (rgb) {
          out += ' ';
          out += std::to_string(PackRgb(cloud.rgb(i)));
        }
        out += '\n';
      }
      break;
    case PcdEncoding::kBinary:
      out.reserve(out.size() + n * point_bytes);
      for (std::size_t i = 0; i < n; ++i) {
        const Point3f& p = cloud[i];
        AppendBytes(out, p.x());
        AppendBytes(out, p.y());
        AppendBytes(out, p.z());
        if (rgb) AppendBytes(out, PackRgb(cloud.rgb(i)));
      }
      break;
    case PcdEncoding::kBinaryCompressed: {
      const std::uint64_t raw_size = static_cast<std::uint64_t>(n) * point_bytes;
      if (raw_size > std::numeric_limits<std::uint32_t>::max()) {
        throw FormatError("binary_compressed: " + std::to_string(n) +
                          " points exceed the format's 4 GiB block");
      }
      std::string raw;
      raw.reserve(raw_size);
      for (int a = 0; a < 3; ++a) {
        for (std::size_t i = 0; i < n; ++i) AppendBytes(raw, cloud[i][a]);
      }
      if (rgb) {
        for (std::size_t i = 0; i < n; ++i) AppendBytes(raw, PackRgb(cloud.rgb(i)));
      }
      // LZF grows incompressible input by at most one byte in 32.
      std::string packed(raw.size() + raw.size() / 16 + 64, '\0');
      std::uint32_t compressed = 0;
      if (!raw.empty()) {
        compressed = lzf_compress(raw.data(), static_cast<unsigned int>(raw.size()), packed.data(),
                                  static_cast<unsigned int>(packed.size()));
        if (compressed == 0) throw FormatError("binary_compressed: LZF compression failed");
      }
      AppendBytes(out, compressed);
      AppendBytes(out, static_cast<std::uint32_t>(raw.size()));
      out.append(packed.data(), compressed);
      break;
    }
  }
  return out;
}

void WritePcdFile(const std::string& path, const OrganizedCloud& cloud, PcdEncoding encoding) {
  std::string bytes;
  try {
    bytes = WritePcdBuffer(cloud, encoding);
  } catch (const FormatError& e) {
    throw FormatError(ShownPath(path) + ": " + e.what());
  }
  internal::WriteFileBytes(path, bytes);
}

}  // namespace sqgrasp::io
