// JsonWriter: separators, nesting, escaping, fixed number format.
#include "sqgrasp/io/json.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace sqgrasp::io {
namespace {

TEST(JsonTest, CompactObject) {
  JsonWriter w;
  w.BeginObject().Field("schema", kSchema).Field("n", 3).Field("x", 0.5);
  w.Key("v").Value(Eigen::Vector3d(1, 2, 3));
  w.Key("list").BeginArray().Value(true).Null().EndArray();
  w.Key("empty").BeginObject().EndObject();
  w.EndObject();
  EXPECT_EQ(
      w.str(),
      R"({"schema": "sqgrasp/1", "n": 3, "x": 0.5, "v": [1, 2, 3], "list": [true, null], "empty": {}})");
}

TEST(JsonTest, PrettyNested) {
  JsonWriter w(2);
  w.BeginObject().Field("a", 1).Key("r").Value(Eigen::Matrix3d::Identity().eval()).EndObject();
  EXPECT_EQ(w.str(), "{\n  \"a\": 1,\n  \"r\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n}");
}

TEST(JsonTest, EscapesAndNonFinite) {
  JsonWriter w;
  w.BeginArray()
      .Value("a\"b\\c\n\x01")
      .Value(std::numeric_limits<double>::quiet_NaN())
      .Value(-0.0)
      .EndArray();
  EXPECT_EQ(w.str(), R"(["a\"b\\c\n\u0001", null, 0])");
}

TEST(JsonTest, NumberFormatIsFixed) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(1.0 / 3.0), "0.333333333");
  EXPECT_EQ(FormatNumber(241407), "241407");
  EXPECT_EQ(FormatNumber(1e-12), "1e-12");
}

}  // namespace
}  // namespace sqgrasp::io

namespace sqgrasp::io {
namespace {

TEST(JsonTest, PoseIsPositionAndRotationRows) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.5, -1, 2);
  X.linear() << 0, -1, 0, 1, 0, 0, 0, 0, 1;  // columns: the posed frame's axes
  JsonWriter w;
  w.BeginObject().Field("pose", X).EndObject();
  EXPECT_EQ(
      w.str(),
      R"({"pose": {"position": [0.5, -1, 2], "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}})");
}

}  // namespace
}  // namespace sqgrasp::io
