// JsonWriter: comma and indentation bookkeeping, string escaping, fixed number format.
#include "sqgrasp/io/json.hpp"

#include <cassert>
#include <cmath>
#include <cstdio>

namespace sqgrasp::io {

std::string FormatNumber(double v) {
  if (!std::isfinite(v)) return "null";
  if (v == 0.0) return "0";  // also folds -0
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

void JsonWriter::Newline() {
  if (indent_ == 0) return;
  out_ += '\n';
  out_.append(open_.size() * static_cast<std::size_t>(indent_), ' ');
}

void JsonWriter::BeforeValue(bool starts_object) {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (open_.empty()) return;
  Open& o = open_.back();
  const bool own_line = indent_ != 0 && (!o.array || starts_object);
  if (!o.first) out_ += own_line ? "," : ", ";
  o.first = false;
  if (own_line) {
    o.broken = true;
    Newline();
  }
}

JsonWriter& JsonWriter::BeginObject() {
  BeforeValue(true);
  out_ += '{';
  open_.push_back(Open{});
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  assert(!open_.empty() && !open_.back().array);
  const bool broken = open_.back().broken;
  open_.pop_back();
  if (broken) Newline();
  out_ += '}';
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  BeforeValue();
  out_ += '[';
  open_.push_back(Open{true, true, false});
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  assert(!open_.empty() && open_.back().array);
  const bool broken = open_.back().broken;
  open_.pop_back();
  if (broken) Newline();
  out_ += ']';
  return *this;
}

JsonWriter& JsonWriter::Key(std::string_view key) {
  BeforeValue();
  WriteString(key);
  out_ += ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::Value(double v) {
  BeforeValue();
  out_ += FormatNumber(v);
  return *this;
}

JsonWriter& JsonWriter::Value(long v) {
  BeforeValue();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::Value(bool v) {
  BeforeValue();
  out_ += v ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::Value(std::string_view v) {
  BeforeValue();
  WriteString(v);
  return *this;
}

void JsonWriter::WriteString(std::string_view v) {
  out_ += '"';
  for (const char ch : v) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out_ += "\\\"";
        break;
      case '\\':
        out_ += "\\\\";
        break;
      case '\n':
        out_ += "\\n";
        break;
      case '\r':
        out_ += "\\r";
        break;
      case '\t':
        out_ += "\\t";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out_ += buf;
        } else {
          out_ += static_cast<char>(c);
        }
    }
  }
  out_ += '"';
}

JsonWriter& JsonWriter::Value(const Eigen::Vector3d& v) {
  BeginArray();
  for (int i = 0; i < 3; ++i) Value(v[i]);
  EndArray();
  return *this;
}

JsonWriter& JsonWriter::Value(const Eigen::Matrix3d& m) {
  BeginArray();
  for (int r = 0; r < 3; ++r) Value(Eigen::Vector3d(m.row(r).transpose()));
  EndArray();
  return *this;
}

JsonWriter& JsonWriter::Value(const Eigen::Isometry3d& X) {
  BeginObject();
  Field("position", Eigen::Vector3d(X.translation()));
  Field("rotation", Eigen::Matrix3d(X.linear()));
  return EndObject();
}

JsonWriter& JsonWriter::Value(const Eigen::Matrix4d& m) {
  BeginArray();
  for (int r = 0; r < 4; ++r) {
    BeginArray();
    for (int c = 0; c < 4; ++c) Value(m(r, c));
    EndArray();
  }
  EndArray();
  return *this;
}

}  // namespace sqgrasp::io
