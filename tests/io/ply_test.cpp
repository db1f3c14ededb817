// PLY writer and reader: coloured points and triangle meshes round-trip bit-exactly in ascii
// and binary; the header is the standard layout viewers read; inconsistent data and
// malformed or truncated files are one-line FormatErrors, never a crash.
#include "sqgrasp/io/ply.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

namespace sqgrasp::io {
namespace {

constexpr PlyEncoding kEncodings[] = {PlyEncoding::kAscii, PlyEncoding::kBinary};

PlyData MakePoints(int n, bool colours) {
  PlyData d;
  std::uint64_t s = 12345;
  for (int i = 0; i < n; ++i) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    const float a = static_cast<float>(s >> 40) / 16777216.0f;
    d.vertices.emplace_back(a - 0.5f, 1.0f / (i + 3.0f), -1e-7f * i);
    if (colours) {
      d.colors.push_back(Rgb{static_cast<std::uint8_t>(s >> 8), static_cast<std::uint8_t>(i),
                             static_cast<std::uint8_t>(255 - i)});
    }
  }
  d.vertices[0] = Eigen::Vector3f(std::numeric_limits<float>::denorm_min(), -0.0f,
                                  std::numeric_limits<float>::max());
  return d;
}

// An octahedron: 6 vertices, 8 triangles.
PlyData MakeMesh() {
  PlyData d;
  d.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  d.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return d;
}

void ExpectSame(const PlyData& a, const PlyData& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::bit_cast<std::uint32_t>(a.vertices[i][k]),
                std::bit_cast<std::uint32_t>(b.vertices[i][k]))
          << "vertex " << i;
    }
  }
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.triangles, b.triangles);
}

void ExpectFormatError(const std::string& bytes, const std::string& what) {
  try {
    ReadPlyBuffer(bytes, "case.ply");
    ADD_FAILURE() << "no error, expected '" << what << "'";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("case.ply: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(PlyTest, ColouredPointsRoundTripInBothEncodings) {
  const PlyData d = MakePoints(500, true);
  for (const PlyEncoding e : kEncodings) {
    ExpectSame(d, ReadPlyBuffer(WritePlyBuffer(d, e), "p.ply"));
  }
}

TEST(PlyTest, MeshRoundTripsInBothEncodings) {
  const PlyData d = MakeMesh();
  for (const PlyEncoding e : kEncodings) {
    ExpectSame(d, ReadPlyBuffer(WritePlyBuffer(d, e), "m.ply"));
  }
  PlyData coloured = MakeMesh();
  coloured.colors.assign(6, Rgb{10, 200, 30});
  ExpectSame(coloured, ReadPlyBuffer(WritePlyBuffer(coloured, PlyEncoding::kBinary), "c.ply"));
}

TEST(PlyTest, HeaderIsTheStandardLayout) {
  PlyData mesh = MakeMesh();
  mesh.colors.assign(6, Rgb{1, 2, 3});
  const std::string b = WritePlyBuffer(mesh, PlyEncoding::kBinary);
  EXPECT_EQ(b.rfind("ply\nformat binary_little_endian 1.0\ncomment written by sqgrasp\n"
                    "element vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                    "element face 8\nproperty list uchar int vertex_indices\nend_header\n",
                    0),
            0u);
  const std::size_t header = b.find("end_header\n") + 11;
  EXPECT_EQ(b.size() - header, 6u * 15u + 8u * 13u);
  const std::string a = WritePlyBuffer(MakeMesh(), PlyEncoding::kAscii);
  EXPECT_NE(a.find("format ascii 1.0\n"), std::string::npos);
  EXPECT_NE(a.find("end_header\n1 0 0\n"), std::string::npos) << a;
  EXPECT_NE(a.find("\n3 0 2 4\n"), std::string::npos) << a;
  // Points only: no face element at all.
  EXPECT_EQ(WritePlyBuffer(MakePoints(3, false), PlyEncoding::kAscii).find("face"),
            std::string::npos);
}

TEST(PlyTest, WritesFiles) {
  char tmpl[] = "/tmp/sqgrasp_ply_test.XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string path = std::string(tmpl) + "/mesh.ply";
  WritePlyFile(path, MakeMesh(), PlyEncoding::kBinary);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  ExpectSame(MakeMesh(), ReadPlyBuffer(s.str(), path));
  EXPECT_THROW(WritePlyFile(std::string(tmpl) + "/no/dir.ply", MakeMesh(), PlyEncoding::kAscii),
               FormatError);
}

TEST(PlyTest, InconsistentDataAreRefusedByTheWriter) {
  PlyData d = MakePoints(4, true);
  d.colors.pop_back();
  try {
    WritePlyBuffer(d, PlyEncoding::kAscii);
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_STREQ(e.what(), "PLY: 3 colours for 4 vertices (need none or one each)");
  }
  PlyData m = MakeMesh();
  m.triangles[5][1] = 6;
  try {
    WritePlyFile("/tmp/never_written.ply", m, PlyEncoding::kBinary);
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_STREQ(e.what(), "/tmp/never_written.ply: triangle 5 refers to vertex 6 of 6");
  }
}

TEST(PlyTest, MalformedFilesAreOneLineErrors) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\n";
  ExpectFormatError("", "not a PLY file");
  ExpectFormatError("solid cube\n", "not a PLY file");
  ExpectFormatError(head, "no end_header");
  ExpectFormatError(head + "end_header\n0 0 0\n1 1\n", "truncated ascii data");
  ExpectFormatError(head + "end_header\n0 0 0\n1 x 1\n", "vertex 1: 'x' is not a number");
  ExpectFormatError(head + "end_header\n0 0 0\n1 1 1\n2 2 2\n", "more values than the header");
  ExpectFormatError(
      "ply\nformat binary_big_endian 1.0\nelement vertex 0\nproperty float x\nend_header\n",
      "unsupported format 'binary_big_endian'");
  ExpectFormatError(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n",
      "expected vertex property 'float x'");
  ExpectFormatError(head + "element edge 1\nend_header\n", "unsupported element 'edge'");
  ExpectFormatError(head +
                        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 1 1\n4 0 1 0 1\n",
                    "face 0 has 4 vertices (only triangles)");
  ExpectFormatError(head +
                        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 1 1\n3 0 1 2\n",
                    "face 0 refers to vertex 2 of 2");
  ExpectFormatError(
      "ply\nformat binary_little_endian 1.0\nelement vertex 40000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\nabc",
      "truncated binary data: 40000000 vertices and 0 faces need 480000000 bytes, 3 after");
  ExpectFormatError("ply\nformat ascii 1.0\nelement vertex 99999999999\n",
                    "element count 99999999999 exceeds the limit");
}

TEST(PlyTest, TruncatedAndCorruptedFilesNeverCrash) {
  PlyData mesh = MakeMesh();
  mesh.colors.assign(6, Rgb{9, 8, 7});
  for (const PlyEncoding e : kEncodings) {
    const std::string b = WritePlyBuffer(mesh, e);
    for (std::size_t cut = 0; cut < b.size(); ++cut) {
      try {
        const PlyData d = ReadPlyBuffer(std::string_view(b).substr(0, cut), "cut.ply");
        // ascii may lose only a final newline or the last digit of an index.
        EXPECT_EQ(e, PlyEncoding::kAscii) << "binary cut at " << cut << " accepted";
        EXPECT_GE(cut, b.size() - 2);
        EXPECT_EQ(d.vertices.size(), 6u);
      } catch (const FormatError& err) {
        EXPECT_EQ(std::string(err.what()).find('\n'), std::string::npos);
      }
    }
    std::uint64_t s = 99;
    for (int t = 0; t < 2000; ++t) {
      std::string c = b;
      for (int k = 0; k < 3; ++k) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        c[(s >> 33) % c.size()] = static_cast<char>(s >> 20);
      }
      try {
        const PlyData d = ReadPlyBuffer(c, "bad.ply");
        for (const auto& tri : d.triangles) {
          for (const std::uint32_t v : tri) EXPECT_LT(v, d.vertices.size());
        }
      } catch (const FormatError&) {
      }
    }
  }
}

}  // namespace
}  // namespace sqgrasp::io
