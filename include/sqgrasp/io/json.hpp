// A small streaming JSON writer for the command's output (schema "sqgrasp/1").
//
// Numbers are printed with a fixed format so that the same values give the same bytes
// on any machine; non-finite numbers are written as null (JSON has no NaN). Used at the
// edges only (command output, ground-truth files), never on the per-frame path.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace sqgrasp::io {

inline constexpr const char* kSchema = "sqgrasp/1";

class JsonWriter {
 public:
  // `indent` 0 writes one line; otherwise pretty-printed with that many spaces.
  explicit JsonWriter(int indent = 0) : indent_(indent) {}

  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);

  JsonWriter& Value(double v);
  JsonWriter& Value(float v) { return Value(static_cast<double>(v)); }
  JsonWriter& Value(int v) { return Value(static_cast<long>(v)); }
  JsonWriter& Value(long long v) { return Value(static_cast<long>(v)); }
  JsonWriter& Value(unsigned v) { return Value(static_cast<long>(v)); }
  JsonWriter& Value(unsigned long v) { return Value(static_cast<long>(v)); }
  JsonWriter& Value(unsigned long long v) { return Value(static_cast<long>(v)); }
  JsonWriter& Value(long v);
  JsonWriter& Value(bool v);
  JsonWriter& Value(std::string_view v);
  JsonWriter& Value(const char* v) { return Value(std::string_view(v)); }
  JsonWriter& Null();

  // [x, y, z]
  JsonWriter& Value(const Eigen::Vector3d& v);
  JsonWriter& Value(const Eigen::Vector3f& v) { return Value(Eigen::Vector3d(v.cast<double>())); }
  // A matrix as a list of rows (R[row][col]).
  JsonWriter& Value(const Eigen::Matrix3d& m);
  JsonWriter& Value(const Eigen::Matrix4d& m);
  // A pose as the output schema writes it: {"position": [3], "rotation": [3 rows]}.
  JsonWriter& Value(const Eigen::Isometry3d& X);

  template <typename T>
  JsonWriter& Field(std::string_view key, const T& v) {
    Key(key);
    return Value(v);
  }
  JsonWriter& NullField(std::string_view key) {
    Key(key);
    return Null();
  }

  const std::string& str() const { return out_; }

 private:
  struct Open {
    bool first{true};  // no element written yet
    bool array{false};
    bool broken{false};  // elements went on their own lines
  };
  // In pretty mode objects put each member on its own line; arrays stay on one line
  // unless they hold objects, so vectors and matrices read as rows.
  void BeforeValue(bool starts_object = false);
  void Newline();
  void WriteString(std::string_view v);

  std::string out_;
  std::vector<Open> open_;
  bool after_key_{false};
  int indent_{0};
};

// Formats a double as the writer does (shortest round-trip-safe %.17g is noisy; %.9g
// keeps float32 data exact and doubles to about 1e-9 relative).
std::string FormatNumber(double v);

}  // namespace sqgrasp::io
