// PLY writer for coloured points and triangle meshes, and the reader of the same layout
// (see ply.hpp). The reader checks every count against the bytes present before it
// allocates, like the PCD reader.
#include "sqgrasp/io/ply.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "sqgrasp/io/file_bytes.hpp"
#include "text_parse.hpp"

namespace sqgrasp::io {
namespace {

using internal::AppendBytes;
using internal::AppendFloatText;
using internal::ParseInteger;
using internal::ParseReal;
using internal::Quote;
using internal::Tokenize;

static_assert(std::endian::native == std::endian::little,
              "the binary PLY writer copies host-order values as binary_little_endian");

constexpr std::size_t kMaxVertices = 50'000'000;
constexpr std::size_t kMaxTriangles = 100'000'000;

void Validate(const PlyData& data, const std::string& name) {
  if (!data.colors.empty() && data.colors.size() != data.vertices.size()) {
    throw FormatError(name + ": " + std::to_string(data.colors.size()) + " colours for " +
                      std::to_string(data.vertices.size()) + " vertices (need none or one each)");
  }
  if (data.vertices.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw FormatError(name + ": too many vertices for int vertex indices");
  }
  for (std::size_t t = 0; t < data.triangles.size(); ++t) {
    for (const std::uint32_t v : data.triangles[t]) {
      if (v >= data.vertices.size()) {
        throw FormatError(name + ": triangle " + std::to_string(t) + " refers to vertex " +
                          std::to_string(v) + " of " + std::to_string(data.vertices.size()));
      }
    }
  }
}

std::string Write(const PlyData& data, PlyEncoding encoding, const std::string& name) {
  Validate(data, name);
  const bool rgb = !data.colors.empty();
  const std::size_t nv = data.vertices.size();
  const std::size_t nf = data.triangles.size();
  std::string out = "ply\nformat ";
  out += encoding == PlyEncoding::kAscii ? "ascii" : "binary_little_endian";
  out += " 1.0\ncomment written by sqgrasp\nelement vertex " + std::to_string(nv) +
         "\nproperty float x\nproperty float y\nproperty float z\n";
  if (rgb) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (nf > 0)
    out += "element face " + std::to_string(nf) + "\nproperty list uchar int vertex_indices\n";
  out += "end_header\n";
  if (encoding == PlyEncoding::kAscii) {
    out.reserve(out.size() + nv * 40 + nf * 24);
    for (std::size_t i = 0; i < nv; ++i) {
      const Eigen::Vector3f& p = data.vertices[i];
      for (int a = 0; a < 3; ++a) {
        if (a > 0) out += ' ';
        AppendFloatText(out, p[a]);
      }
      if (rgb) {
        const Rgb& c = data.colors[i];
        out += ' ' + std::to_string(c.r) + ' ' + std::to_string(c.g) + ' ' + std::to_string(c.b);
      }
      out += '\n';
    }
    for (const auto& t : data.triangles) {
      out += "3 " + std::to_string(t[0]) + ' ' + std::to_string(t[1]) + ' ' + std::to_string(t[2]) +
             '\n';
    }
  } else {
    out.reserve(out.size() + nv * (rgb ? 15 : 12) + nf * 13);
    for (std::size_t i = 0; i < nv; ++i) {
      for (int a = 0; a < 3; ++a) AppendBytes(out, data.vertices[i][a]);
      if (rgb) {
        const Rgb& c = data.colors[i];
        out += static_cast<char>(c.r);
        out += static_cast<char>(c.g);
        out += static_cast<char>(c.b);
      }
    }
    for (const auto& t : data.triangles) {
      out += static_cast<char>(3);
      for (const std::uint32_t v : t) AppendBytes(out, static_cast<std::int32_t>(v));
    }
  }
  return out;
}

// PLY type names and their sizes; the PLY spec's two spellings of each.
int TypeSize(std::string_view t, bool* is_float, bool* is_signed) {
  *is_float = false;
  *is_signed = false;
  if (t == "float" || t == "float32") return *is_float = true, 4;
  if (t == "uchar" || t == "uint8") return 1;
  if (t == "int" || t == "int32") return *is_signed = true, 4;
  if (t == "uint" || t == "uint32") return 4;
  return 0;
}

class PlyReader {
 public:
  PlyReader(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}

  PlyData Read() {
    ReadHeader();
    PlyData out;
    const std::string_view body = bytes_.substr(pos_);
    const std::size_t vertex_bytes = has_rgb_ ? 15 : 12;
    if (binary_) {
      // Each face is at least a count byte and three 1-byte indices.
      const std::uint64_t min = static_cast<std::uint64_t>(nv_) * vertex_bytes +
                                static_cast<std::uint64_t>(nf_) * (1 + 3 * index_size_);
      if (body.size() < min) {
        Fail("truncated binary data: " + std::to_string(nv_) + " vertices and " +
             std::to_string(nf_) + " faces need " + std::to_string(min) + " bytes, " +
             std::to_string(body.size()) + " after the header");
      }
    } else {
      const std::uint64_t tokens = static_cast<std::uint64_t>(nv_) * (has_rgb_ ? 6 : 3) +
                                   static_cast<std::uint64_t>(nf_) * 4;
      if (tokens > 0 && body.size() < 2 * tokens - 1) {
        Fail("truncated ascii data: " + std::to_string(tokens) + " values need at least " +
             std::to_string(2 * tokens - 1) + " bytes, " + std::to_string(body.size()) +
             " after the header");
      }
    }
    out.vertices.resize(nv_);
    if (has_rgb_) out.colors.resize(nv_);
    out.triangles.resize(nf_);
    if (binary_) {
      ReadBinary(body, out);
    } else {
      ReadAscii(body, out);
    }
    return out;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const { throw FormatError(name_ + ": " + what); }
  [[noreturn]] void FailLine(const std::string& what) const {
    Fail("header line " + std::to_string(line_) + ": " + what);
  }

  std::string_view NextLine() {
    if (pos_ >= bytes_.size()) Fail("header has no end_header line");
    const std::size_t nl = bytes_.find('\n', pos_);
    const std::size_t end = nl == std::string_view::npos ? bytes_.size() : nl;
    const std::string_view line = bytes_.substr(pos_, end - pos_);
    pos_ = nl == std::string_view::npos ? bytes_.size() : nl + 1;
    ++line_;
    return line;
  }

  std::size_t ReadCount(std::string_view v, std::size_t max) const {
    const auto n = ParseInteger<unsigned long long>(v);
    if (!n) FailLine("element count " + Quote(v) + " is not a whole number");
    if (*n > max)
      FailLine("element count " + std::to_string(*n) + " exceeds the limit " + std::to_string(max));
    return static_cast<std::size_t>(*n);
  }

  void ReadHeader() {
    std::vector<std::string_view> t;
    if (bytes_.substr(0, 3) != "ply") Fail("not a PLY file (first line is not 'ply')");
    Tokenize(NextLine(), t);
    if (t.size() != 1 || t[0] != "ply") Fail("not a PLY file (first line is not 'ply')");
    enum class Element { kNone, kVertex, kFace } element = Element::kNone;
    int vertex_props = 0;  // properties seen so far of the vertex element
    bool seen_format = false;
    bool seen_vertex = false;
    bool seen_face = false;
    bool face_list = false;
    static constexpr const char* kVertexProps[6] = {"x", "y", "z", "red", "green", "blue"};
    while (true) {
      Tokenize(NextLine(), t);
      if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
      if (t[0] == "end_header") break;
      if (t[0] == "format") {
        if (seen_format) FailLine("second format line");
        seen_format = true;
        if (t.size() != 3 || t[2] != "1.0") FailLine("format needs a type and version 1.0");
        if (t[1] == "ascii") {
          binary_ = false;
        } else if (t[1] == "binary_little_endian") {
          binary_ = true;
        } else {
          FailLine("unsupported format " + Quote(t[1]) + " (ascii, binary_little_endian)");
        }
      } else if (t[0] == "element") {
        if (t.size() != 3) FailLine("element needs a name and a count");
        if (t[1] == "vertex" && !seen_vertex && !seen_face) {
          seen_vertex = true;
          element = Element::kVertex;
          nv_ = ReadCount(t[2], kMaxVertices);
        } else if (t[1] == "face" && !seen_face) {
          seen_face = true;
          element = Element::kFace;
          nf_ = ReadCount(t[2], kMaxTriangles);
        } else {
          FailLine("unsupported element " + Quote(t[1]) + " (vertex, then face)");
        }
      } else if (t[0] == "property") {
        bool is_float = false;
        bool is_signed = false;
        if (element == Element::kVertex) {
          if (t.size() != 3 || vertex_props >= 6) FailLine("unsupported vertex property");
          const int size = TypeSize(t[1], &is_float, &is_signed);
          const bool want_float = vertex_props < 3;
          if (t[2] != kVertexProps[vertex_props] ||
              (want_float ? !is_float : size != 1 || is_float)) {
            FailLine("expected vertex property '" + std::string(want_float ? "float " : "uchar ") +
                     kVertexProps[vertex_props] + "', got " + Quote(t[1]) + " " + Quote(t[2]));
          }
          ++vertex_props;
        } else if (element == Element::kFace) {
          if (face_list) FailLine("face has more than one property");
          if (t.size() != 5 || t[1] != "list" || t[4] != "vertex_indices") {
            FailLine("expected face property 'list uchar int vertex_indices'");
          }
          const int count_size = TypeSize(t[2], &is_float, &is_signed);
          if (count_size != 1) FailLine("face list count must be uchar, got " + Quote(t[2]));
          index_size_ = TypeSize(t[3], &is_float, &is_signed);
          if (index_size_ == 0 || is_float)
            FailLine("face indices must be an integer type, got " + Quote(t[3]));
          index_signed_ = is_signed;
          face_list = true;
        } else {
          FailLine("property before any element");
        }
      } else {
        FailLine("unknown header line starting " + Quote(t[0]));
      }
    }
    if (!seen_format) Fail("header has no format line");
    if (!seen_vertex) Fail("header has no vertex element");
    if (vertex_props != 3 && vertex_props != 6) {
      Fail("vertex element needs x y z and optionally red green blue, got " +
           std::to_string(vertex_props) + " properties");
    }
    if (seen_face && !face_list) Fail("face element has no vertex_indices property");
    has_rgb_ = vertex_props == 6;
  }

  std::uint32_t CheckIndex(std::size_t face, long long v) const {
    if (v < 0 || static_cast<std::size_t>(v) >= nv_) {
      Fail("face " + std::to_string(face) + " refers to vertex " + std::to_string(v) + " of " +
           std::to_string(nv_));
    }
    return static_cast<std::uint32_t>(v);
  }

  void ReadBinary(std::string_view body, PlyData& out) const {
    const char* p = body.data();
    for (std::size_t i = 0; i < nv_; ++i) {
      for (int a = 0; a < 3; ++a, p += 4) std::memcpy(&out.vertices[i][a], p, 4);
      if (has_rgb_) {
        out.colors[i] = Rgb{static_cast<std::uint8_t>(p[0]), static_cast<std::uint8_t>(p[1]),
                            static_cast<std::uint8_t>(p[2])};
        p += 3;
      }
    }
    const char* end = body.data() + body.size();
    for (std::size_t f = 0; f < nf_; ++f) {
      if (end - p < 1) Fail("truncated binary data in face " + std::to_string(f));
      const int n = static_cast<unsigned char>(*p++);
      if (n != 3)
        Fail("face " + std::to_string(f) + " has " + std::to_string(n) +
             " vertices (only triangles)");
      if (end - p < 3 * index_size_) Fail("truncated binary data in face " + std::to_string(f));
      for (int k = 0; k < 3; ++k, p += index_size_) {
        long long v = 0;
        if (index_size_ == 1) {
          v = static_cast<unsigned char>(*p);
        } else {
          std::uint32_t u = 0;
          std::memcpy(&u, p, 4);
          v = index_signed_ ? static_cast<long long>(static_cast<std::int32_t>(u)) : u;
        }
        out.triangles[f][static_cast<std::size_t>(k)] = CheckIndex(f, v);
      }
    }
  }

  // Value by value, regardless of line breaks (PLY ascii is a token stream).
  class Tokens {
   public:
    Tokens(std::string_view s, const PlyReader& r) : s_(s), r_(r) {}
    std::string_view Next(const char* what) {
      while (i_ < s_.size() && (internal::IsSpace(s_[i_]) || s_[i_] == '\n')) ++i_;
      if (i_ >= s_.size()) r_.Fail(std::string("truncated ascii data at ") + what);
      const std::size_t start = i_;
      while (i_ < s_.size() && !internal::IsSpace(s_[i_]) && s_[i_] != '\n') ++i_;
      return s_.substr(start, i_ - start);
    }
    bool AtEnd() {
      while (i_ < s_.size() && (internal::IsSpace(s_[i_]) || s_[i_] == '\n')) ++i_;
      return i_ >= s_.size();
    }

   private:
    std::string_view s_;
    const PlyReader& r_;
    std::size_t i_{0};
  };

  void ReadAscii(std::string_view body, PlyData& out) const {
    Tokens tok(body, *this);
    for (std::size_t i = 0; i < nv_; ++i) {
      const std::string what = "vertex " + std::to_string(i);
      for (int a = 0; a < 3; ++a) {
        const std::string_view s = tok.Next(what.c_str());
        const auto v = ParseReal<float>(s);
        if (!v) Fail(what + ": " + Quote(s) + " is not a number");
        out.vertices[i][a] = *v;
      }
      if (has_rgb_) {
        std::uint8_t c[3];
        for (int k = 0; k < 3; ++k) {
          const std::string_view s = tok.Next(what.c_str());
          const auto v = ParseInteger<std::uint8_t>(s);
          if (!v) Fail(what + ": " + Quote(s) + " is not a colour value 0 to 255");
          c[k] = *v;
        }
        out.colors[i] = Rgb{c[0], c[1], c[2]};
      }
    }
    for (std::size_t f = 0; f < nf_; ++f) {
      const std::string what = "face " + std::to_string(f);
      const std::string_view s = tok.Next(what.c_str());
      const auto n = ParseInteger<int>(s);
      if (!n) Fail(what + ": " + Quote(s) + " is not a vertex count");
      if (*n != 3) Fail(what + " has " + std::to_string(*n) + " vertices (only triangles)");
      for (std::size_t k = 0; k < 3; ++k) {
        const std::string_view sv = tok.Next(what.c_str());
        const auto v = ParseInteger<long long>(sv);
        if (!v) Fail(what + ": " + Quote(sv) + " is not a vertex index");
        out.triangles[f][k] = CheckIndex(f, *v);
      }
    }
    if (!tok.AtEnd()) Fail("ascii data has more values than the header declares");
  }

  std::string_view bytes_;
  const std::string& name_;
  std::size_t pos_{0};
  int line_{0};
  bool binary_{false};
  bool has_rgb_{false};
  std::size_t nv_{0};
  std::size_t nf_{0};
  int index_size_{4};
  bool index_signed_{true};
};

}  // namespace

std::string WritePlyBuffer(const PlyData& data, PlyEncoding encoding) {
  return Write(data, encoding, "PLY");
}

void WritePlyFile(const std::string& path, const PlyData& data, PlyEncoding encoding) {
  internal::WriteFileBytes(path, Write(data, encoding, path));
}

PlyData ReadPlyBuffer(std::string_view bytes, const std::string& name) {
  return PlyReader(bytes, name).Read();
}

}  // namespace sqgrasp::io
