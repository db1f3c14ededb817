// ConfigSection: typed reads with ranges over yaml-cpp, one-line errors.
#include "sqgrasp/io/config_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/SVD>
#include <cmath>
#include <sstream>

#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/io/file_bytes.hpp"

namespace sqgrasp::io {

namespace {

std::string OneLine(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) {
      AppendEscapedByte(&out, c);
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace

ConfigError::ConfigError(const std::string& what) : std::runtime_error(OneLine(what)) {}
namespace {

std::string Shown(const YAML::Node& n) {
  if (n.IsScalar()) return "\"" + n.Scalar() + "\"";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "nothing";
}

std::string Number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Parses a YAML scalar as a finite or non-finite double, strictly (no trailing text).
bool ParseDouble(const YAML::Node& n, double& out) {
  if (!n.IsScalar()) return false;
  const std::string& s = n.Scalar();
  if (s == ".nan" || s == ".NaN" || s == ".NAN" || s == "nan" || s == "NaN") {
    out = std::nan("");
    return true;
  }
  if (s == ".inf" || s == ".Inf" || s == "+.inf") {
    out = HUGE_VAL;
    return true;
  }
  if (s == "-.inf" || s == "-.Inf") {
    out = -HUGE_VAL;
    return true;
  }
  try {
    std::size_t used = 0;
    out = std::stod(s, &used);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

ConfigSection::ConfigSection(const YAML::Node& node, std::string file, std::string path)
    : node_(std::make_unique<YAML::Node>(node)), file_(std::move(file)), path_(std::move(path)) {
  if (node_->IsDefined() && !node_->IsNull() && !node_->IsMap()) {
    const int line = node_->Mark().line >= 0 ? node_->Mark().line + 1 : 0;
    throw ConfigError(file_ + ":" + std::to_string(line) + ": " +
                      (path_.empty() ? "(top)" : path_) + ": expected a mapping of keys, got " +
                      Shown(*node_));
  }
}

ConfigSection::~ConfigSection() = default;
ConfigSection::ConfigSection(ConfigSection&&) noexcept = default;

std::string ConfigSection::KeyPath(const char* key) const {
  return path_.empty() ? std::string(key) : path_ + "." + key;
}

int ConfigSection::LineOf(const char* key) const {
  if (node_->IsMap()) {
    const YAML::Node n = (*node_)[key];
    if (n.IsDefined() && n.Mark().line >= 0) return n.Mark().line + 1;
  }
  return node_->Mark().line >= 0 ? node_->Mark().line + 1 : 0;
}

void ConfigSection::Fail(const char* key, const std::string& problem) const {
  throw ConfigError(file_ + ":" + std::to_string(LineOf(key)) + ": " + KeyPath(key) + ": " +
                    problem);
}

bool ConfigSection::Has(const char* key) const {
  if (!node_->IsMap()) return false;
  const YAML::Node n = (*node_)[key];
  return n.IsDefined() && !n.IsNull();
}

const YAML::Node* ConfigSection::Get(const char* key) {
  read_.insert(key);
  if (!Has(key)) return nullptr;
  held_.push_back(std::make_unique<YAML::Node>((*node_)[key]));
  return held_.back().get();
}

ConfigSection ConfigSection::Child(const char* key) {
  const YAML::Node* n = Get(key);
  return ConfigSection(n ? *n : YAML::Node(), file_, KeyPath(key));
}

void ConfigSection::Read(const char* key, double& value, double lo, double hi) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  double v = 0.0;
  if (!ParseDouble(*n, v)) Fail(key, "expected a number, got " + Shown(*n));
  if (!std::isfinite(v)) Fail(key, "must be a finite number, got " + Shown(*n));
  if (v < lo || v > hi) {
    Fail(key, "must be in [" + Number(lo) + ", " + Number(hi) + "], got " + Number(v));
  }
  value = v;
}

void ConfigSection::Read(const char* key, float& value, float lo, float hi) {
  double v = value;
  Read(key, v, lo, hi);
  value = static_cast<float>(v);
}

void ConfigSection::Read(const char* key, int& value, int lo, int hi) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  double v = 0.0;
  if (!ParseDouble(*n, v) || !std::isfinite(v) || v != std::floor(v)) {
    Fail(key, "expected a whole number, got " + Shown(*n));
  }
  if (v < lo || v > hi) {
    Fail(key,
         "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + Number(v));
  }
  value = static_cast<int>(v);
}

void ConfigSection::Read(const char* key, bool& value) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  if (n->IsScalar()) {
    const std::string& s = n->Scalar();
    if (s == "true" || s == "True" || s == "on" || s == "yes") {
      value = true;
      return;
    }
    if (s == "false" || s == "False" || s == "off" || s == "no") {
      value = false;
      return;
    }
  }
  Fail(key, "expected true or false, got " + Shown(*n));
}

void ConfigSection::Read(const char* key, std::string& value) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  if (!n->IsScalar()) Fail(key, "expected a string, got " + Shown(*n));
  value = n->Scalar();
}

void ConfigSection::ReadChoice(const char* key, std::string& value,
                               std::initializer_list<const char*> choices) {
  std::string v = value;
  Read(key, v);
  std::string list;
  for (const char* c : choices) {
    if (v == c) {
      value = v;
      return;
    }
    list += list.empty() ? "" : ", ";
    list += c;
  }
  Fail(key, "must be one of " + list + ", got \"" + v + "\"");
}

void ConfigSection::ReadVector(const char* key, double* values, int count, double lo, double hi) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  if (!n->IsSequence() || static_cast<int>(n->size()) != count) {
    Fail(key, "expected a list of " + std::to_string(count) + " numbers, got " +
                  (n->IsSequence() ? "a list of " + std::to_string(n->size()) : Shown(*n)));
  }
  for (int i = 0; i < count; ++i) {
    double v = 0.0;
    const YAML::Node item = (*n)[i];
    if (!ParseDouble(item, v))
      Fail(key, "item " + std::to_string(i) + ": expected a number, got " + Shown(item));
    if (!std::isfinite(v))
      Fail(key, "item " + std::to_string(i) + ": must be finite, got " + Shown(item));
    if (v < lo || v > hi) {
      Fail(key, "item " + std::to_string(i) + ": must be in [" + Number(lo) + ", " + Number(hi) +
                    "], got " + Number(v));
    }
    values[i] = v;
  }
}

void ConfigSection::ReadRotation(const char* key, Eigen::Matrix3d& R) {
  const YAML::Node* n = Get(key);
  if (!n) return;
  if (!n->IsSequence() || n->size() != 3) Fail(key, "expected a list of three rows");
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    const YAML::Node row = (*n)[r];
    if (!row.IsSequence() || row.size() != 3) {
      Fail(key, "row " + std::to_string(r) + ": expected three numbers");
    }
    for (int c = 0; c < 3; ++c) {
      double v = 0.0;
      if (!ParseDouble(row[c], v) || !std::isfinite(v)) {
        Fail(key, "row " + std::to_string(r) + ": expected finite numbers, got " + Shown(row[c]));
      }
      M(r, c) = v;
    }
  }
  if (!IsRotation(M, 1e-4)) Fail(key, "is not a rotation (need R^T R = I and det R = +1 to 1e-4)");
  // Re-orthonormalise the 1e-4 slack away so downstream code sees an exact rotation.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  R = svd.matrixU() * svd.matrixV().transpose();
}

void ConfigSection::Finish() const {
  if (!node_->IsMap()) return;
  for (const auto& kv : *node_) {
    const int line = kv.first.Mark().line >= 0 ? kv.first.Mark().line + 1 : 0;
    if (!kv.first.IsScalar()) {
      throw ConfigError(file_ + ":" + std::to_string(line) + ": " +
                        (path_.empty() ? "(top)" : path_) + ": " + Shown(kv.first) +
                        " cannot be a key");
    }
    const std::string key = kv.first.Scalar();
    if (read_.count(key) == 0) {
      throw ConfigError(file_ + ":" + std::to_string(line) + ": " + KeyPath(key.c_str()) +
                        ": unknown key");
    }
  }
}

}  // namespace sqgrasp::io
