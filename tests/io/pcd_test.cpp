// PCD reader and writer: round trips in every encoding, the real clouds of ../shared/data,
// files laid out as PCL writes them (extra fields, padding, rgb/rgba, doubles), every kind
// of malformed header or data, and truncated or corrupted real files.
#include "sqgrasp/io/pcd.hpp"

#include <gtest/gtest.h>
#include <lzf.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

#include "shared_data.hpp"
#include "sqgrasp/core/random.hpp"
#include "sqgrasp/io/file_bytes.hpp"

namespace sqgrasp::io {
namespace {

std::string MilkPcd() { return testing::SharedData("milk_cartoon_all_small_clorox.pcd"); }
std::string MugPcd() { return testing::SharedData("table_scene_mug_stereo_textured.pcd"); }
std::string SegmentedPcd() { return testing::SharedData("segmented_objects.pcd"); }

constexpr PcdEncoding kEncodings[] = {PcdEncoding::kAscii, PcdEncoding::kBinary,
                                      PcdEncoding::kBinaryCompressed};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (the real clouds of ../shared/data)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/sqgrasp_pcd_test.XXXXXX";
    const char* d = mkdtemp(tmpl);
    return std::string(d ? d : "/tmp");
  }();
  return dir;
}

// A cloud with awkward floats: NaN holes, signed zero, subnormals, extremes, infinities,
// values that need all 9 significant digits.
OrganizedCloud MakeCloud(int width, int height, bool rgb, std::uint64_t seed) {
  OrganizedCloud c(width, height, rgb);
  SplitMix64 g{seed};
  const float special[] = {0.0f,
                           -0.0f,
                           std::numeric_limits<float>::denorm_min(),
                           -1.17549435e-38f,
                           std::numeric_limits<float>::max(),
                           std::numeric_limits<float>::lowest(),
                           std::numeric_limits<float>::infinity(),
                           0.1f,
                           1.0f / 3.0f,
                           123456.789f};
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i % 7 == 3) {
      c[i] = NanPoint();
    } else if (i < 10) {
      c[i] = Point3f(special[i], special[(i + 3) % 10], special[(i + 7) % 10]);
    } else {
      for (int a = 0; a < 3; ++a) {
        c[i][a] = (static_cast<float>(g.Next() >> 40) / 16777216.0f - 0.5f) * 4.0f;
      }
    }
    if (rgb) {
      const std::uint64_t v = g.Next();
      c.rgb(i) = Rgb{static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
                     static_cast<std::uint8_t>(v >> 16)};
    }
  }
  return c;
}

void ExpectSameCloud(const OrganizedCloud& a, const OrganizedCloud& b) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  ASSERT_EQ(a.has_rgb(), b.has_rgb());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (std::isnan(a[i][k])) {
        EXPECT_TRUE(std::isnan(b[i][k])) << "point " << i;
      } else {
        EXPECT_EQ(std::bit_cast<std::uint32_t>(a[i][k]), std::bit_cast<std::uint32_t>(b[i][k]))
            << "point " << i << " axis " << k << ": " << a[i][k] << " vs " << b[i][k];
      }
    }
    if (a.has_rgb()) {
      EXPECT_EQ(a.rgb(i), b.rgb(i)) << "point " << i;
    }
  }
}

// A header as PCL writes one.
std::string Header(const std::string& fields, const std::string& size, const std::string& type,
                   const std::string& count, int width, int height, const std::string& data,
                   long points = -1) {
  std::string h = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields +
                  "\nSIZE " + size + "\nTYPE " + type + "\n";
  if (!count.empty()) h += "COUNT " + count + "\n";
  h += "WIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) +
       "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
       std::to_string(points < 0 ? static_cast<long>(width) * height : points) + "\nDATA " + data +
       "\n";
  return h;
}

template <typename T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

std::string Lzf(const std::string& raw) {
  std::string out(raw.size() + raw.size() / 16 + 64, '\0');
  const unsigned n = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), out.data(),
                                  static_cast<unsigned>(out.size()));
  out.resize(n);
  return out;
}

std::string CompressedBlock(const std::string& raw) {
  const std::string packed = Lzf(raw);
  std::string out;
  Put(out, static_cast<std::uint32_t>(packed.size()));
  Put(out, static_cast<std::uint32_t>(raw.size()));
  return out + packed;
}

// Expects a FormatError whose one-line message starts with the name and contains `what`.
void ExpectFormatError(const std::string& bytes, const std::string& what) {
  const std::string name = "case.pcd";
  try {
    ReadPcdBuffer(bytes, name);
    ADD_FAILURE() << "no error, expected '" << what << "'";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(name + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << "message: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\r'), std::string::npos) << msg;
  }
}

// --- round trips --------------------------------------------------------------------

TEST(PcdTest, RoundTripOrganizedWithRgbInEveryEncoding) {
  const OrganizedCloud cloud = MakeCloud(23, 17, true, 1);
  for (const PcdEncoding e : kEncodings) {
    SCOPED_TRACE(ToString(e));
    const PcdData back = ReadPcdBuffer(WritePcdBuffer(cloud, e), "mem.pcd");
    EXPECT_EQ(back.header.encoding, e);
    EXPECT_EQ(back.header.width, 23);
    EXPECT_EQ(back.header.height, 17);
    EXPECT_EQ(back.header.points, 23u * 17u);
    EXPECT_TRUE(back.header.has_rgb);
    EXPECT_EQ(back.header.fields, (std::vector<std::string>{"x", "y", "z", "rgb"}));
    EXPECT_TRUE(back.cloud.organized());
    EXPECT_EQ(back.cloud.capacity(), 23u * 17u);
    ExpectSameCloud(cloud, back.cloud);
  }
}

TEST(PcdTest, RoundTripUnorganizedWithoutRgbInEveryEncoding) {
  const OrganizedCloud cloud = MakeCloud(1001, 1, false, 2);
  for (const PcdEncoding e : kEncodings) {
    SCOPED_TRACE(ToString(e));
    const PcdData back = ReadPcdBuffer(WritePcdBuffer(cloud, e), "mem.pcd");
    EXPECT_EQ(back.header.fields, (std::vector<std::string>{"x", "y", "z"}));
    EXPECT_FALSE(back.header.has_rgb);
    EXPECT_FALSE(back.cloud.organized());
    ExpectSameCloud(cloud, back.cloud);
  }
}

TEST(PcdTest, BinaryEncodingsKeepNanBitsAndEmptyCloudsRoundTrip) {
  OrganizedCloud cloud(2, 2, false);
  cloud[1] = Point3f(std::bit_cast<float>(0x7fc00001u), 1.0f, std::bit_cast<float>(0xffc00000u));
  for (const PcdEncoding e : {PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    const PcdData back = ReadPcdBuffer(WritePcdBuffer(cloud, e), "mem.pcd");
    EXPECT_EQ(std::bit_cast<std::uint32_t>(back.cloud[1].x()), 0x7fc00001u);
    EXPECT_EQ(std::bit_cast<std::uint32_t>(back.cloud[1].z()), 0xffc00000u);
  }
  for (const PcdEncoding e : kEncodings) {
    const PcdData back = ReadPcdBuffer(WritePcdBuffer(OrganizedCloud(0, 1, true), e), "e.pcd");
    EXPECT_EQ(back.header.points, 0u);
    EXPECT_EQ(back.cloud.size(), 0u);
  }
}

TEST(PcdTest, WriterHeaderIsWhatPclWrites) {
  const std::string b = WritePcdBuffer(MakeCloud(4, 3, true, 3), PcdEncoding::kBinary);
  EXPECT_NE(b.find("FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 4\n"
                   "HEIGHT 3\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 12\nDATA binary\n"),
            std::string::npos)
      << b.substr(0, 200);
  // Float-packed rgb: the float's bits are 0x00RRGGBB.
  OrganizedCloud one(1, 1, true);
  one[0] = Point3f(1, 2, 3);
  one.rgb(0) = Rgb{0x12, 0x34, 0x56};
  const std::string bin = WritePcdBuffer(one, PcdEncoding::kBinary);
  std::uint32_t bits = 0;
  std::memcpy(&bits, bin.data() + bin.size() - 4, 4);
  EXPECT_EQ(bits, 0x00123456u);
  // In ascii the same bits are a decimal integer of TYPE U.
  const std::string asc = WritePcdBuffer(one, PcdEncoding::kAscii);
  EXPECT_NE(asc.find("TYPE F F F U\n"), std::string::npos);
  EXPECT_NE(asc.find("\n1 2 3 1193046\n"), std::string::npos) << asc;
}

TEST(PcdTest, FilesAndPreallocatedStorage) {
  const std::string path = TempDir() + "/cloud.pcd";
  const OrganizedCloud cloud = MakeCloud(32, 24, true, 4);
  WritePcdFile(path, cloud, PcdEncoding::kBinaryCompressed);
  ExpectSameCloud(cloud, ReadPcdFile(path).cloud);

  // Into storage sized once, larger than the file: reshaped, never reallocated.
  OrganizedCloud storage(64, 48, true);
  const Point3f* before = storage.data();
  const PcdHeader h = ReadPcdFileInto(path, storage);
  EXPECT_EQ(h.points, 32u * 24u);
  EXPECT_EQ(storage.data(), before);
  EXPECT_EQ(storage.capacity(), 64u * 48u);
  ExpectSameCloud(cloud, storage);

  // A cloud without colours takes the points and ignores the file's colours.
  OrganizedCloud no_rgb(32, 24, false);
  ReadPcdFileInto(path, no_rgb);
  EXPECT_EQ(no_rgb.CountFinite(), cloud.CountFinite());

  OrganizedCloud small(10, 10, true);
  try {
    ReadPcdFileInto(path, small);
    ADD_FAILURE() << "no capacity error";
  } catch (const FormatError& e) {
    EXPECT_NE(
        std::string(e.what()).find(path + ": the header declares 768 points (32x24), more than " +
                                   "the capacity of 100"),
        std::string::npos)
        << e.what();
  }
}

TEST(PcdTest, MissingFileAndUnwritablePathNameTheFile) {
  try {
    ReadPcdFile(TempDir() + "/nope.pcd");
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.pcd: cannot open (No such file or directory)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ReadPcdFile(TempDir()), FormatError);  // a directory
  EXPECT_THROW(WritePcdFile(TempDir() + "/no/such/dir.pcd", OrganizedCloud(1, 1, false),
                            PcdEncoding::kBinary),
               FormatError);
}

// --- issue 18: what an outside probe found ---------------------------------------------

// The message of the FormatError that reading `path` with `max_points` throws ("" if none).
std::string FileErrorOf(const std::string& path, std::size_t max_points = kMaxPcdPoints) {
  try {
    ReadPcdFile(path, max_points);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

long PeakRssKb() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_maxrss;
}

TEST(PcdTest, HeaderIsCheckedAgainstTheCapacityBeforeTheDataAreRead) {
  // The probe's file: 50 M points in a 6.8 MB binary_compressed file (the LZF ratio allows
  // it), which detect and fit used to inflate to 600 MB before their capacity check.
  const std::string path = TempDir() + "/fifty_million.pcd";
  std::string block;
  Put(block, std::uint32_t{6'900'000});
  Put(block, std::uint32_t{600'000'000});
  internal::WriteFileBytes(
      path, Header("x y z", "4 4 4", "F F F", "", 50'000'000, 1, "binary_compressed") + block +
                std::string(6'900'000, 'a'));
  const long before = PeakRssKb();
  const std::string e = FileErrorOf(path, 640 * 480);
  EXPECT_NE(e.find(path + ": the header declares 50000000 points (50000000x1), more than the "
                          "capacity of 307200"),
            std::string::npos)
      << e;
  // Neither the 6.9 MB of the file nor the 600 MB it declares were read or allocated.
  EXPECT_LT(PeakRssKb() - before, 4 * 1024) << "kB of peak memory grew";
  OrganizedCloud storage(640, 480, true);
  EXPECT_THROW(ReadPcdFileInto(path, storage), FormatError);
  EXPECT_EQ(ReadPcdHeaderFile(path).points, 50'000'000u);
}

TEST(PcdTest, DeclaredDataAboveTheLimitAreRefusedWhateverTheCapacity) {
  // The probe's 4.26 GB block: 1 M points of 4260 bytes (x y z and 4248 pad bytes).
  std::string block;
  Put(block, std::uint32_t{60'000'000});
  Put(block, std::uint32_t{4'260'000'000u});
  ExpectFormatError(
      Header("x y z pad", "4 4 4 1", "F F F U", "1 1 1 4248", 1'000'000, 1, "binary_compressed") +
          block,
      "the header declares 4260000000 bytes of point data, more than the limit of "
      "1073741824");
}

TEST(PcdTest, VersionMustBeAPcdVersion) {
  const std::string rest =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n";
  ExpectFormatError("VERSION banana\n" + rest,
                    "header line 1: VERSION 'banana' is not a PCD version (0.5 to 0.7)");
  ExpectFormatError("VERSION 7\n" + rest, "is not a PCD version");
  ExpectFormatError("VERSION nan\n" + rest, "is not a PCD version");
  for (const char* v : {"0.7", ".7", "0.6", "0.5"}) {
    EXPECT_EQ(ReadPcdBuffer(std::string("VERSION ") + v + "\n" + rest, "v.pcd").header.points, 1u)
        << v;
  }
}

TEST(PcdTest, OneRuleForBytesAfterTheDataInEveryEncoding) {
  OrganizedCloud cloud(3, 2, false);
  for (std::size_t i = 0; i < cloud.size(); ++i) cloud[i] = Point3f(1.0f * i, 2.0f, 3.0f);
  for (const PcdEncoding enc : kEncodings) {
    const std::string bytes = WritePcdBuffer(cloud, enc);
    SCOPED_TRACE(ToString(enc));
    // Padding (NUL bytes, as PCL leaves after binary_compressed blocks, and whitespace) is
    // accepted after every encoding...
    ExpectSameCloud(cloud, ReadPcdBuffer(bytes + std::string(4096, '\0'), "pad.pcd").cloud);
    ExpectSameCloud(cloud, ReadPcdBuffer(bytes + "\n \t\r\n", "pad.pcd").cloud);
    // ...and anything else is refused by every encoding.
    try {
      ReadPcdBuffer(bytes + "junk", "junk.pcd");
      ADD_FAILURE() << "trailing data accepted";
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("junk.pcd: ", 0), 0u) << msg;
      EXPECT_TRUE(msg.find("after the 6 points the header declares") != std::string::npos ||
                  msg.find("ascii data has more than POINTS = 6 lines") != std::string::npos)
          << msg;
    }
  }
}

TEST(PcdTest, OnlyRegularFilesAreRead) {
  EXPECT_NE(FileErrorOf(TempDir()).find(": a directory, not a regular file"), std::string::npos);
  EXPECT_NE(FileErrorOf("/dev/zero").find("/dev/zero: a character device, not a regular file"),
            std::string::npos);
  const std::string fifo = TempDir() + "/fifo.pcd";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // Refused without waiting for a writer.
  EXPECT_NE(FileErrorOf(fifo).find("a FIFO, not a regular file"), std::string::npos);
  EXPECT_NE(FileErrorOf("/proc/self/mem").find("/proc/self/mem: "), std::string::npos);
}

TEST(PcdTest, PathsAreQuotedSoThatEveryErrorIsOneLine) {
  const std::string e = FileErrorOf(TempDir() + "/two\nlines 'x'.pcd");
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_NE(e.find("/two\\nlines \\'x\\'.pcd': cannot open (No such file or directory)"),
            std::string::npos)
      << e;
  EXPECT_EQ(ShownPath("plain/path.pcd"), "plain/path.pcd");
  EXPECT_EQ(ShownPath("a b"), "'a b'");
  EXPECT_EQ(ShownPath(std::string("\x01\xff", 2)), "'\\x01\\xff'");
  EXPECT_EQ(ShownPath(""), "''");
}

// --- the real clouds ------------------------------------------------------------------

TEST(PcdTest, ReadsRealMilkCloud) {
  const PcdData d = ReadPcdFile(MilkPcd());
  EXPECT_EQ(d.header.encoding, PcdEncoding::kBinaryCompressed);
  EXPECT_EQ(d.header.fields, (std::vector<std::string>{"x", "y", "z", "rgba"}));
  EXPECT_EQ(d.cloud.width(), 640);
  EXPECT_EQ(d.cloud.height(), 480);
  EXPECT_TRUE(d.header.has_rgb);
  EXPECT_EQ(d.cloud.CountFinite(), 241407u);
  // The README's intrinsics reproduce the points: a finite pixel projects back onto itself.
  const Intrinsics K{525.0, 525.0, 319.5, 239.5, 640, 480};
  int checked = 0;
  for (int v = 0; v < 480; v += 37) {
    for (int u = 0; u < 640; u += 41) {
      const Point3f& p = d.cloud.at(u, v);
      if (!IsFinite(p)) continue;
      const Eigen::Vector2d px = K.Project(p.cast<double>());
      EXPECT_NEAR(px.x(), u, 0.01);
      EXPECT_NEAR(px.y(), v, 0.01);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(PcdTest, ReadsRealMugCloud) {
  const PcdData d = ReadPcdFile(MugPcd());
  EXPECT_EQ(d.cloud.width(), 640);
  EXPECT_EQ(d.cloud.height(), 480);
  EXPECT_EQ(d.cloud.CountFinite(), 209280u);
  EXPECT_EQ(d.header.viewpoint[4], 1.0);  // VIEWPOINT 0 0 0 0 1 0 0, kept as read
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u <= 137; ++u) ASSERT_FALSE(IsFinite(d.cloud.at(u, v))) << u << "," << v;
  }
}

TEST(PcdTest, ReadsRealSegmentedObjectsWithTheirSevenLabelColours) {
  const PcdData d = ReadPcdFile(SegmentedPcd());
  EXPECT_EQ(d.header.encoding, PcdEncoding::kAscii);
  EXPECT_EQ(d.cloud.width(), 18884);
  EXPECT_EQ(d.cloud.height(), 1);
  EXPECT_FALSE(d.cloud.organized());
  EXPECT_EQ(d.cloud.CountFinite(), 18884u);
  std::map<std::uint32_t, int> counts;
  for (std::size_t i = 0; i < d.cloud.size(); ++i) {
    const Rgb c = d.cloud.rgb(i);
    ++counts[(std::uint32_t{c.r} << 16) | (std::uint32_t{c.g} << 8) | c.b];
  }
  const std::map<std::uint32_t, int> expected{{0xd664c7, 8644}, {0x55c346, 3980}, {0x8d79a0, 3350},
                                              {0x249a04, 1245}, {0xcbe832, 943},  {0x5d82f2, 467},
                                              {0xe9a2b6, 255}};
  EXPECT_EQ(counts, expected);
  // The first line of the file: -0.12618667 -0.24565333 0.78400004 4292240583.
  EXPECT_EQ(d.cloud[0].x(), -0.12618667f);
  EXPECT_EQ(d.cloud[0].z(), 0.78400004f);
}

TEST(PcdTest, RealCloudRewrittenInEveryEncodingReadsBackTheSame) {
  const PcdData mug = ReadPcdFile(MugPcd());
  for (const PcdEncoding e : {PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    ExpectSameCloud(mug.cloud, ReadPcdBuffer(WritePcdBuffer(mug.cloud, e), "mug").cloud);
  }
  const PcdData seg = ReadPcdFile(SegmentedPcd());
  ExpectSameCloud(seg.cloud,
                  ReadPcdBuffer(WritePcdBuffer(seg.cloud, PcdEncoding::kAscii), "s").cloud);
}

// --- layouts other writers produce ----------------------------------------------------

TEST(PcdTest, SkipsExtraFieldsAndPaddingInEveryEncoding) {
  // PointXYZRGBNormal-like: x y z, padding, rgb (float-packed), normals, curvature, a label,
  // a 3-vector of int16 and a double.
  const std::string fields = "x y z _ rgb normal_x normal_y normal_z curvature label v d";
  const std::string size = "4 4 4 1 4 4 4 4 4 4 2 8";
  const std::string type = "F F F U F F F F F U I F";
  const std::string count = "1 1 1 4 1 1 1 1 1 1 3 1";
  const int n = 5;
  auto x = [](int i) { return 0.5f * i - 1.0f; };
  auto colour = [](int i) { return static_cast<std::uint32_t>(0xff000000u | (i * 0x102030u)); };
  // Row-wise binary.
  std::string bin;
  for (int i = 0; i < n; ++i) {
    Put(bin, x(i));
    Put(bin, 2.0f * i);
    Put(bin, 3.0f + i);
    bin.append(4, '\x7f');
    Put(bin, std::bit_cast<float>(colour(i)));
    for (int k = 0; k < 4; ++k) Put(bin, 9.0f);
    Put(bin, std::uint32_t{77});
    for (int k = 0; k < 3; ++k) Put(bin, std::int16_t{-3});
    Put(bin, 1e300);
  }
  // Column-wise for binary_compressed.
  std::string cols;
  for (int i = 0; i < n; ++i) Put(cols, x(i));
  for (int i = 0; i < n; ++i) Put(cols, 2.0f * i);
  for (int i = 0; i < n; ++i) Put(cols, 3.0f + i);
  for (int i = 0; i < n; ++i) cols.append(4, '\x7f');
  for (int i = 0; i < n; ++i) Put(cols, std::bit_cast<float>(colour(i)));
  for (int k = 0; k < 4; ++k) {
    for (int i = 0; i < n; ++i) Put(cols, 9.0f);
  }
  for (int i = 0; i < n; ++i) Put(cols, std::uint32_t{77});
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) Put(cols, std::int16_t{-3});
  }
  for (int i = 0; i < n; ++i) Put(cols, 1e300);
  // ascii: PCL prints a float rgb as the integer of its bits; accept the float text too.
  std::string asc;
  for (int i = 0; i < n; ++i) {
    std::ostringstream s;
    s.precision(9);
    s << x(i) << ' ' << 2.0f * i << ' ' << 3.0f + i << " 127 127 127 127 ";
    if (i % 2 == 0) {
      s << colour(i);
    } else {
      s << std::bit_cast<float>(colour(i));
    }
    s << " 9 9 9 9 77 -3 -3 -3 1e300\r\n";
    asc += s.str();
  }
  const std::string files[] = {
      Header(fields, size, type, count, n, 1, "binary") + bin,
      Header(fields, size, type, count, n, 1, "binary_compressed") + CompressedBlock(cols),
      Header(fields, size, type, count, n, 1, "ascii") + asc};
  for (const std::string& f : files) {
    const PcdData d = ReadPcdBuffer(f, "extra.pcd");
    ASSERT_EQ(d.cloud.size(), 5u);
    ASSERT_TRUE(d.cloud.has_rgb());
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(d.cloud[i], Point3f(x(i), 2.0f * i, 3.0f + i));
      const std::uint32_t c = colour(i);
      EXPECT_EQ(d.cloud.rgb(i),
                (Rgb{static_cast<std::uint8_t>(c >> 16), static_cast<std::uint8_t>(c >> 8),
                     static_cast<std::uint8_t>(c)}))
          << i;
    }
    ASSERT_TRUE(d.header.has_label);
    EXPECT_EQ(d.labels, std::vector<std::uint32_t>(n, 77u));
  }
}

TEST(PcdTest, KeepsLabelFieldsOfEveryIntegerTypeAndRefusesFloatLabels) {
  // label as int16 (negative reads 0) in row-wise binary and ascii; a uint8 label column
  // in binary_compressed.
  std::string bin;
  for (int i = 0; i < 3; ++i) {
    Put(bin, std::int16_t(i == 1 ? -5 : 300 + i));
    Put(bin, 1.0f * i);
    Put(bin, 0.0f);
    Put(bin, 1.0f);
  }
  const PcdData b =
      ReadPcdBuffer(Header("label x y z", "2 4 4 4", "I F F F", "", 3, 1, "binary") + bin, "l.pcd");
  EXPECT_EQ(b.labels, (std::vector<std::uint32_t>{300u, 0u, 302u}));
  const PcdData a = ReadPcdBuffer(
      Header("x y z label", "4 4 4 2", "F F F I", "", 2, 1, "ascii") + "0 0 1 -2\n1 0 1 7\n",
      "l.pcd");
  EXPECT_EQ(a.labels, (std::vector<std::uint32_t>{0u, 7u}));
  std::string cols;
  for (int i = 0; i < 2; ++i) Put(cols, 0.5f * i);
  for (int i = 0; i < 2; ++i) Put(cols, 0.0f);
  for (int i = 0; i < 2; ++i) Put(cols, 2.0f);
  cols.push_back('\x05');
  cols.push_back('\xff');
  const PcdData c =
      ReadPcdBuffer(Header("x y z label", "4 4 4 1", "F F F U", "", 2, 1, "binary_compressed") +
                        CompressedBlock(cols),
                    "l.pcd");
  EXPECT_EQ(c.labels, (std::vector<std::uint32_t>{5u, 255u}));
  // Without a label field there are none.
  EXPECT_TRUE(
      ReadPcdBuffer(Header("x y z", "4 4 4", "F F F", "", 1, 1, "ascii") + "0 0 1\n", "n.pcd")
          .labels.empty());
  try {
    ReadPcdBuffer(Header("x y z label", "4 4 4 4", "F F F F", "", 1, 1, "ascii") + "0 0 1 2\n",
                  "f.pcd");
    FAIL() << "a float label was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("f.pcd: field 'label' must be TYPE U or I"),
              std::string::npos)
        << e.what();
  }
}

TEST(PcdTest, ReadsTheLabelsOfARealMosdScene) {
  // mOSD learn0: label 0 = none, 1-9 = the table, 10k + j = object k - 1 (data README).
  const PcdData d = ReadPcdFile(testing::SharedData("mosd/learn0.pcd"));
  ASSERT_TRUE(d.header.has_label);
  ASSERT_EQ(d.labels.size(), 640u * 480u);
  std::map<std::uint32_t, int> objects;
  int table = 0;
  for (std::size_t i = 0; i < d.labels.size(); ++i) {
    const std::uint32_t l = d.labels[i];
    if (l >= 1 && l <= 9) ++table;
    if (l >= 20) ++objects[l / 10];
    if (l != 0) {
      EXPECT_TRUE(IsFinite(d.cloud[i])) << i;
    }
  }
  EXPECT_GT(table, 50000);
  EXPECT_EQ(objects.size(), 2u);
  for (const auto& [object, pixels] : objects) EXPECT_GT(pixels, 1000) << object;
}

TEST(PcdTest, AcceptsDoublesRgbaNoCountAndComments) {
  std::string bin;
  for (int i = 0; i < 4; ++i) {
    Put(bin, 0.25 * i);
    Put(bin, -0.5);
    Put(bin, 1.0 + 1e-12);
    Put(bin, std::uint32_t{0x80ff0010u});
  }
  std::string h = Header("x y z rgba", "8 8 8 4", "F F F U", "", 2, 2, "binary");
  h.insert(0, "# a comment\n\n");
  const PcdData d = ReadPcdBuffer(h + bin, "doubles.pcd");
  EXPECT_TRUE(d.cloud.organized());
  EXPECT_EQ(d.cloud[3], Point3f(0.75f, -0.5f, 1.0f));
  EXPECT_EQ(d.cloud.rgb(2), (Rgb{0xff, 0x00, 0x10}));
}

TEST(PcdTest, AsciiTakesSubnormalsAndFloatTextOfPackedRgb) {
  // Writers that print a float-packed rgb as a float (Open3D, printf "%.9g") produce a
  // subnormal for every colour below 0x800000; its bits must survive the parse.
  const std::uint32_t bits = 0x00123456u;
  char rgb_text[32];
  std::snprintf(rgb_text, sizeof(rgb_text), "%.9g", std::bit_cast<float>(bits));
  const std::string f = Header("x y z rgb", "4 4 4 4", "F F F F", "", 2, 1, "ascii") +
                        "1e-40 -1e-45 1e-50 " + rgb_text + "\n1e39 -1e39 -nan 0\n";
  const PcdData d = ReadPcdBuffer(f, "subnormal.pcd");
  EXPECT_EQ(d.cloud[0].x(), 1e-40f);
  EXPECT_EQ(d.cloud[0].y(), -std::numeric_limits<float>::denorm_min());
  EXPECT_EQ(d.cloud[0].z(), 0.0f);
  EXPECT_EQ(d.cloud.rgb(0), (Rgb{0x12, 0x34, 0x56})) << rgb_text;
  EXPECT_EQ(d.cloud[1].x(), std::numeric_limits<float>::infinity());
  EXPECT_EQ(d.cloud[1].y(), -std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(d.cloud[1].z()));
  EXPECT_EQ(d.cloud.CountFinite(), 1u);
}

// --- malformed input: one line naming the file and the problem -------------------------

TEST(PcdTest, MalformedHeadersAreOneLineErrors) {
  const std::string xyz4 = std::string(12 * 4, '\0');
  const std::string ok = Header("x y z", "4 4 4", "F F F", "1 1 1", 4, 1, "binary");
  ASSERT_NO_THROW(ReadPcdBuffer(ok + xyz4, "case.pcd"));

  ExpectFormatError("", "empty file");
  ExpectFormatError("VERSION 0.7\nFIELDS x y z\n", "no DATA line");
  ExpectFormatError(std::string("\x89PNG\r\n\x1a\n\0\0garbage", 17),
                    "unknown header line starting '?PNG'");
  ExpectFormatError(Header("x y z", "4 4", "F F F", "1 1 1", 4, 1, "binary") + xyz4,
                    "SIZE has 2 entries but FIELDS has 3");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F F", "1 1 1", 4, 1, "binary") + xyz4,
                    "TYPE has 4 entries but FIELDS has 3");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "1 1", 4, 1, "binary") + xyz4,
                    "COUNT has 2 entries but FIELDS has 3");
  ExpectFormatError(Header("x y z w", "4 4 4 4", "F F F X", "", 4, 1, "binary") + xyz4,
                    "field 'w' has unknown TYPE 'X'");
  ExpectFormatError(Header("x y z w", "4 4 4 3", "F F F U", "", 4, 1, "binary") + xyz4,
                    "field 'w' has SIZE 3");
  ExpectFormatError(Header("x y z w", "4 4 4 2", "F F F F", "", 4, 1, "binary") + xyz4,
                    "field 'w' has TYPE F with SIZE 2");
  ExpectFormatError(Header("x y z w", "4 4 4 4", "F F F F", "1 1 1 0", 4, 1, "binary") + xyz4,
                    "field 'w' has COUNT 0");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", 4, 2, "binary", 7) + xyz4,
                    "WIDTH*HEIGHT = 4*2 = 8 but POINTS = 7");
  ExpectFormatError(Header("x y", "4 4", "F F", "", 4, 1, "binary") + xyz4, "missing field 'z'");
  ExpectFormatError(Header("y z", "4 4", "F F", "", 4, 1, "binary") + xyz4, "missing field 'x'");
  ExpectFormatError(Header("x y z x", "4 4 4 4", "F F F F", "", 4, 1, "binary") + xyz4,
                    "field 'x' appears twice");
  ExpectFormatError(Header("x y z", "4 4 4", "U F F", "", 4, 1, "binary") + xyz4,
                    "field 'x' must be TYPE F SIZE 4 (or 8) COUNT 1, got U 4 1");
  ExpectFormatError(Header("x y z rgb", "4 4 4 2", "F F F U", "", 4, 1, "binary") + xyz4,
                    "field 'rgb' must be SIZE 4 COUNT 1");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", 4, 1, "lzma") + xyz4,
                    "unknown DATA 'lzma'");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", -4, 1, "binary") + xyz4,
                    "WIDTH '-4' is not a whole number >= 0");
  ExpectFormatError(Header("x y z", "4 four 4", "F F F", "", 4, 1, "binary") + xyz4,
                    "SIZE value 'four' is not a whole number");
  ExpectFormatError(
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nWIDTH 1\nHEIGHT 1\nDATA binary\n",
      "header line 5: second WIDTH line");
  ExpectFormatError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nHEIGHT 1\nDATA binary\n",
                    "no WIDTH line");
  ExpectFormatError(
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1\nDATA ascii\n",
      "VIEWPOINT needs 7 numbers");
}

TEST(PcdTest, AbsurdSizesAreRefusedBeforeAllocating) {
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  ExpectFormatError(
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000\nHEIGHT 100000\nDATA binary\n",
      "WIDTH*HEIGHT = 10000000000 exceeds the limit of 50000000 points");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", 1, 1, "binary", 999999999999),
                    "POINTS 999999999999 exceeds the limit");
  // Within the cap, but the bytes present cannot hold the points: refused up front.
  ExpectFormatError(
      Header("x y z", "4 4 4", "F F F", "", 50000000, 1, "binary") + "abc",
      "truncated binary data: 50000000 points need 600000000 bytes, 3 after the header");
  ExpectFormatError(
      Header("x y z", "4 4 4", "F F F", "", 50000000, 1, "ascii") + "1 2 3\n",
      "truncated ascii data: 50000000 points of 3 values need at least 299999999 bytes");
  std::string block;
  Put(block, std::uint32_t{16});
  Put(block, std::uint32_t{600000000});
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", 50000000, 1, "binary_compressed") +
                        block + std::string(16, 'a'),
                    "binary_compressed block of 16 bytes cannot hold 600000000 bytes");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "1 1 65537", 1, 1, "binary"),
                    "field 'z' has COUNT 65537");
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  // A 50-million-point cloud would be 600 MB of touched memory.
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 100 * 1024) << "kB of peak memory grew";
}

TEST(PcdTest, MalformedDataAreOneLineErrors) {
  const std::string h3 = Header("x y z", "4 4 4", "F F F", "", 3, 1, "ascii");
  ExpectFormatError(h3 + "1 2 3\n4 5 6\n", "truncated ascii data");
  ExpectFormatError(h3 + "1 2 3\n4 5\n7 8 99\n", "point 1 (line 12): expected 3 values, got 2");
  ExpectFormatError(h3 + "1 2 3\n4 abc 6\n7 8 9\n",
                    "point 1 (line 12): 'abc' is not a number (field 'y')");
  ExpectFormatError(h3 + "1 2 3\n4 1e5x 6\n7 8 9\n", "'1e5x' is not a number");
  ExpectFormatError(h3 + "1 2 3\n4 5 6 7 8 9 10\n7 8 9\n",
                    "point 1 (line 12): expected 3 values, got more");
  ExpectFormatError(h3 + "1 2 3\n4 5 6\n7 8 9\n10 11 12\n",
                    "ascii data has more than POINTS = 3 lines");
  ExpectFormatError(Header("x y z rgb", "4 4 4 4", "F F F U", "", 1, 1, "ascii") + "1 2 3 -5\n",
                    "'-5' is not a number (field 'rgb')");
  ExpectFormatError(Header("x y z", "4 4 4", "F F F", "", 2, 1, "binary") + std::string(23, '\0'),
                    "truncated binary data: 2 points need 24 bytes, 23 after the header");

  const std::string hc = Header("x y z", "4 4 4", "F F F", "", 64, 1, "binary_compressed");
  std::string raw;
  for (int i = 0; i < 64 * 3; ++i) Put(raw, static_cast<float>(i % 5));
  const std::string good = CompressedBlock(raw);
  ASSERT_NO_THROW(ReadPcdBuffer(hc + good, "case.pcd"));
  ExpectFormatError(hc + good.substr(0, 5), "need 8 for the block sizes");
  ExpectFormatError(hc + good.substr(0, good.size() - 1),
                    "truncated binary_compressed data: LZF block of");
  std::string wrong_size = good;
  const std::uint32_t bad = 64 * 12 + 4;
  std::memcpy(wrong_size.data() + 4, &bad, 4);
  ExpectFormatError(hc + wrong_size,
                    "block says 772 uncompressed bytes, but 64 points of 12 bytes need 768");
  // A back-reference before the start of the output.
  std::string garbage = good.substr(0, 8) + std::string(good.size() - 8, '\xff');
  ExpectFormatError(hc + garbage, "bad LZF stream");
  // A stream that decodes to less than declared: one literal run of 32 bytes.
  std::string short_block;
  Put(short_block, std::uint32_t{33});
  Put(short_block, std::uint32_t{64 * 12});
  short_block += '\x1f' + std::string(32, 'a');
  ExpectFormatError(hc + short_block, "bad LZF stream: it inflates to 32 bytes, 768 declared");
}

// --- truncated and corrupted real files never crash -----------------------------------

TEST(PcdTest, TruncatedRealFileIsAlwaysAFormatError) {
  const std::string bytes = ReadAll(MilkPcd());
  ASSERT_GT(bytes.size(), 1000000u);
  const std::size_t header_end = bytes.find("DATA binary_compressed\n") + 23;
  // PCL pads the file after the LZF block (to a page); cutting the padding is harmless.
  std::uint32_t compressed = 0;
  std::memcpy(&compressed, bytes.data() + header_end, 4);
  const std::size_t block_end = header_end + 8 + compressed;
  ASSERT_LT(block_end, bytes.size());
  EXPECT_EQ(ReadPcdBuffer(std::string_view(bytes).substr(0, block_end), "m").cloud.CountFinite(),
            241407u);
  std::vector<std::size_t> cuts;
  for (std::size_t i = 0; i <= header_end + 16; ++i) cuts.push_back(i);
  for (std::size_t i = 1; i < 200; ++i) cuts.push_back(block_end * i / 200);
  cuts.push_back(block_end - 1);
  for (const std::size_t cut : cuts) {
    try {
      ReadPcdBuffer(std::string_view(bytes).substr(0, cut), "milk.pcd");
      ADD_FAILURE() << "truncation at " << cut << " was accepted";
    } catch (const FormatError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("milk.pcd: ", 0), 0u) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
}

// Flips bytes and parses; each result is a FormatError or a cloud of the declared shape.
void CorruptAndParse(const std::string& original, std::size_t lo, std::size_t hi, int trials,
                     int flips, std::uint64_t seed, int* errors) {
  SplitMix64 g{seed};
  for (int t = 0; t < trials; ++t) {
    std::string b = original;
    for (int f = 0; f < flips; ++f) b[lo + g.Below(hi - lo)] = static_cast<char>(g.Next());
    try {
      const PcdData d = ReadPcdBuffer(b, "corrupt.pcd");
      EXPECT_EQ(d.cloud.size(), d.header.points);
    } catch (const FormatError& e) {
      ++*errors;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  }
}

TEST(PcdTest, CorruptedBytesNeverCrash) {
  int errors = 0;
  // The real binary_compressed file: its header, then its LZF stream.
  const std::string milk = ReadAll(MilkPcd());
  const std::size_t milk_header = milk.find("DATA binary_compressed\n") + 23;
  CorruptAndParse(milk, 0, milk_header + 8, 30, 1, 11, &errors);
  CorruptAndParse(milk, milk_header + 8, milk.size(), 8, 20, 12, &errors);
  // A small synthetic one of each encoding, many times.
  const OrganizedCloud c = MakeCloud(40, 30, true, 5);
  for (const PcdEncoding e : kEncodings) {
    const std::string b = WritePcdBuffer(c, e);
    CorruptAndParse(b, 0, b.size(), 300, 3, 13 + static_cast<int>(e), &errors);
  }
  // The real ascii file.
  const std::string seg = ReadAll(SegmentedPcd());
  CorruptAndParse(seg, 0, seg.size(), 10, 5, 17, &errors);
  EXPECT_GT(errors, 100);  // the corruption did reach the checks
}

}  // namespace
}  // namespace sqgrasp::io
