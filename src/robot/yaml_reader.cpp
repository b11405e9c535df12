// Checked YAML access with file/key/line in every error message.
#include "robot/yaml_reader.h"

#include <cmath>
#include <filesystem>

#include "common/check.h"

namespace grasp::robot {

std::string join_key(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

YamlReader YamlReader::from_file(const std::string& path) {
  GRASP_CHECK(std::filesystem::exists(path), path, ": expected a YAML file, got no such file");
  try {
    return YamlReader(YAML::LoadFile(path), path);
  } catch (const YAML::Exception& e) {
    GRASP_FAIL(path, ": expected valid YAML, got a parse error at line ", e.mark.line + 1, ": ", e.msg);
  }
}

YamlReader YamlReader::from_string(const std::string& text, const std::string& source) {
  try {
    return YamlReader(YAML::Load(text), source);
  } catch (const YAML::Exception& e) {
    GRASP_FAIL(source, ": expected valid YAML, got a parse error at line ", e.mark.line + 1, ": ", e.msg);
  }
}

std::string YamlReader::at(const YAML::Node& node, const std::string& where) const {
  const YAML::Mark mark = node.Mark();
  if (mark.line >= 0) return str_cat(source_, ": key '", where, "' (line ", mark.line + 1, "): ");
  return str_cat(source_, ": key '", where, "': ");
}

bool YamlReader::has(const YAML::Node& node, const std::string& key) const {
  return node.IsMap() && node[key].IsDefined() && !node[key].IsNull();
}

YAML::Node YamlReader::required(const YAML::Node& node, const std::string& where, const std::string& key) const {
  const std::string path = join_key(where, key);
  GRASP_CHECK(node.IsMap(), at(node, where.empty() ? "<root>" : where), "expected a map with key '", key,
              "', got ", node.IsSequence() ? "a sequence" : node.IsScalar() ? "a scalar" : "nothing");
  const YAML::Node child = node[key];
  GRASP_CHECK(child.IsDefined() && !child.IsNull(), source_, ": key '", path, "': expected it to be present, got missing");
  return child;
}

double YamlReader::number(const YAML::Node& node, const std::string& where) const {
  GRASP_CHECK(node.IsScalar(), at(node, where), "expected a number, got ", node.IsSequence() ? "a sequence" : "a map");
  double v = 0;
  try {
    v = node.as<double>();
  } catch (const YAML::Exception&) {
    GRASP_FAIL(at(node, where), "expected a number, got '", node.Scalar(), "'");
  }
  GRASP_CHECK(std::isfinite(v), at(node, where), "expected a finite number, got ", node.Scalar());
  return v;
}

int YamlReader::integer(const YAML::Node& node, const std::string& where) const {
  GRASP_CHECK(node.IsScalar(), at(node, where), "expected an integer, got a non-scalar");
  try {
    return node.as<int>();
  } catch (const YAML::Exception&) {
    GRASP_FAIL(at(node, where), "expected an integer, got '", node.Scalar(), "'");
  }
}

std::string YamlReader::text(const YAML::Node& node, const std::string& where) const {
  GRASP_CHECK(node.IsScalar(), at(node, where), "expected a string, got a non-scalar");
  return node.Scalar();
}

void YamlReader::expect_sequence(const YAML::Node& node, const std::string& where) const {
  GRASP_CHECK(node.IsSequence(), at(node, where), "expected a sequence, got ", node.IsMap() ? "a map" : "a scalar");
}

std::vector<double> YamlReader::numbers(const YAML::Node& node, const std::string& where, size_t n) const {
  expect_sequence(node, where);
  GRASP_CHECK(node.size() == n, at(node, where), "expected ", n, " numbers, got ", node.size());
  std::vector<double> out;
  for (size_t i = 0; i < n; ++i) out.push_back(number(node[i], str_cat(where, "[", i, "]")));
  return out;
}

Eigen::Vector3d YamlReader::vector3(const YAML::Node& node, const std::string& where) const {
  const std::vector<double> v = numbers(node, where, 3);
  return {v[0], v[1], v[2]};
}

}  // namespace grasp::robot
