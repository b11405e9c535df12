// Checked access to YAML config files: every error names the file, the key path and the line.
#pragma once
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace grasp::robot {

// Wraps a parsed YAML document with the file name, so that errors read
// "<file>: key 'joints[2].lower' (line 14): expected a number, got 'abc'".
class YamlReader {
 public:
  // Parses `path`; throws grasp::Error naming the file when it is missing or not valid YAML.
  static YamlReader from_file(const std::string& path);
  // Parses `text`; `source` names it in errors.
  static YamlReader from_string(const std::string& text, const std::string& source);

  const YAML::Node& root() const { return root_; }
  const std::string& source() const { return source_; }

  // The child `key` of the map `node` (whose path is `where`); throws when absent.
  YAML::Node required(const YAML::Node& node, const std::string& where, const std::string& key) const;
  bool has(const YAML::Node& node, const std::string& key) const;

  double number(const YAML::Node& node, const std::string& where) const;
  int integer(const YAML::Node& node, const std::string& where) const;
  std::string text(const YAML::Node& node, const std::string& where) const;
  // A sequence of exactly `n` numbers.
  std::vector<double> numbers(const YAML::Node& node, const std::string& where, size_t n) const;
  Eigen::Vector3d vector3(const YAML::Node& node, const std::string& where) const;
  // A sequence (any length >= 1); throws when `node` is not a sequence.
  void expect_sequence(const YAML::Node& node, const std::string& where) const;

  // "<file>: key '<where>' (line L): " — the prefix of every message about that key.
  std::string at(const YAML::Node& node, const std::string& where) const;

 private:
  YamlReader(YAML::Node root, std::string source) : root_(std::move(root)), source_(std::move(source)) {}
  YAML::Node root_;
  std::string source_;
};

// Joins a key path: join_key("joints[2]", "lower") == "joints[2].lower".
std::string join_key(const std::string& where, const std::string& key);

}  // namespace grasp::robot
