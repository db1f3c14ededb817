// A typed, validating reader over one YAML mapping, used to load the configuration.
//
// Every key a section knows is read with its type and range; keys that were never
// read are reported by Finish() as unknown. Errors are thrown as ConfigError with one
// line naming the file, the line, the dotted key and the problem, e.g.
//   config/sqgrasp.yaml:12: plane.distance_threshold: must be in [0.001, 0.1], got 0.5
// Used only at start-up, never on the per-frame path.
#pragma once

#include <Eigen/Core>
#include <initializer_list>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace YAML {
class Node;
}

namespace sqgrasp::io {

// One line whatever the input: control characters of quoted values (a YAML plain scalar
// folded over lines, a key with a newline) are written as \n, \r, \t or \xHH.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what);
};

class ConfigSection {
 public:
  // `node` must be a mapping (or null, meaning empty). `path` is the dotted prefix
  // ("" at the root), `file` the name used in messages.
  ConfigSection(const YAML::Node& node, std::string file, std::string path);
  ~ConfigSection();
  ConfigSection(ConfigSection&&) noexcept;
  ConfigSection(const ConfigSection&) = delete;
  ConfigSection& operator=(const ConfigSection&) = delete;

  bool Has(const char* key) const;
  // A nested mapping; an absent key gives an empty section (all defaults).
  ConfigSection Child(const char* key);

  // Each Read leaves `value` untouched when the key is absent (the in-class default).
  void Read(const char* key, double& value, double lo, double hi);
  void Read(const char* key, float& value, float lo, float hi);
  void Read(const char* key, int& value, int lo, int hi);
  void Read(const char* key, bool& value);
  void Read(const char* key, std::string& value);
  // A string that must be one of `choices`.
  void ReadChoice(const char* key, std::string& value, std::initializer_list<const char*> choices);
  // A fixed-length list of numbers, each in [lo, hi].
  void ReadVector(const char* key, double* values, int count, double lo, double hi);
  // A 3x3 matrix as a list of three rows, which must be a rotation.
  void ReadRotation(const char* key, Eigen::Matrix3d& R);

  // Throws if any key of this mapping was not read ("unknown key").
  void Finish() const;

  // A ConfigError for `key` of this section with `problem`, for checks that span keys.
  [[noreturn]] void Fail(const char* key, const std::string& problem) const;

 private:
  std::string KeyPath(const char* key) const;
  int LineOf(const char* key) const;
  const YAML::Node* Get(const char* key);

  std::unique_ptr<YAML::Node> node_;
  std::string file_;
  std::string path_;
  std::set<std::string> read_;
  std::vector<std::unique_ptr<YAML::Node>> held_;
};

}  // namespace sqgrasp::io
