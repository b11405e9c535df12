// ASCII PCD parsing and the point-cloud-to-depth conversion of the reference depth script.
#include "data/pcd_depth.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <string>
#include <string_view>

#include "common/check.h"

namespace grasp::data {
namespace {

std::vector<std::string_view> split_tokens(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) tokens.push_back(line.substr(i, j - i));
    i = j;
  }
  return tokens;
}

bool parse_double(std::string_view token, double& out) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

bool parse_long(std::string_view token, long& out) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  if (ec == std::errc() && ptr == end) return true;
  double d = 0;  // some writers print the index as "25547.0"
  if (parse_double(token, d) && d == std::floor(d) && std::abs(d) < 1e15) {
    out = static_cast<long>(d);
    return true;
  }
  return false;
}

bool is_number(std::string_view token) {
  double d = 0;
  return parse_double(token, d);
}

}  // namespace

std::vector<PcdPoint> read_pcd(const std::filesystem::path& file) {
  std::ifstream in(file);
  GRASP_CHECK(in, "read_pcd: cannot open ", file.string());
  std::vector<PcdPoint> points;
  long declared_points = -1;
  int points_line = 0;
  bool in_data = false;
  std::string line;
  int line_no = 0;
  const long max_index = static_cast<long>(kCornellWidth) * kCornellHeight;
  while (std::getline(in, line)) {
    ++line_no;
    const auto tokens = split_tokens(line);
    if (tokens.empty()) continue;
    const std::string where = str_cat(file.string(), ":", line_no, ": ");
    if (tokens.size() == 5 && is_number(tokens[0])) {
      double v[4];
      for (int k = 0; k < 4; ++k)
        GRASP_CHECK(parse_double(tokens[k], v[k]), where, "expected a number in field ", k + 1,
                    " of \"x y z rgb index\", got \"", std::string(tokens[k]), "\"");
      long index = 0;
      GRASP_CHECK(parse_long(tokens[4], index), where, "expected an integer pixel index, got \"", std::string(tokens[4]), "\"");
      GRASP_CHECK(index >= 0 && index < max_index, where, "expected a pixel index in [0, ", max_index,
                  "), got ", index);
      points.push_back({static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]), index});
      continue;
    }
    GRASP_CHECK(!in_data, where, "expected a point line \"x y z rgb index\" after DATA ascii, got \"", line, "\"");
    if (tokens[0] == "POINTS" && tokens.size() == 2) {
      GRASP_CHECK(parse_long(tokens[1], declared_points) && declared_points >= 0, where,
                  "expected a point count after POINTS, got \"", std::string(tokens[1]), "\"");
      points_line = line_no;
    } else if (tokens[0] == "DATA") {
      GRASP_CHECK(tokens.size() == 2 && tokens[1] == "ascii", where, "expected \"DATA ascii\", got \"", line,
                  "\" (only ASCII point clouds are supported)");
      in_data = true;
    }
  }
  if (declared_points >= 0)
    GRASP_CHECK(static_cast<long>(points.size()) == declared_points, file.string(), ":", points_line,
                ": header declares POINTS ", declared_points, ", found ", points.size(),
                " point lines (truncated file?)");
  return points;
}

cv::Mat pcd_to_depth(const std::vector<PcdPoint>& points) {
  cv::Mat depth(kCornellHeight, kCornellWidth, CV_32F, cv::Scalar(0));  // [480, 640] metres
  for (const auto& p : points) {
    const double norm = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    depth.at<float>(static_cast<int>(p.index / kCornellWidth), static_cast<int>(p.index % kCornellWidth)) =
        static_cast<float>(norm / 1000.0);
  }
  return depth;
}

namespace {
bool is_pcd_name(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return name.size() > 7 && name.rfind("pcd", 0) == 0 && name.ends_with(".txt") &&
         std::isdigit(static_cast<unsigned char>(name[name.size() - 5]));
}
}  // namespace

std::vector<std::filesystem::path> find_pcd_files(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  GRASP_CHECK(fs::is_directory(dir), "find_pcd_files: expected a directory, got ", dir.string());
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && is_pcd_name(entry.path())) files.push_back(entry.path());
    if (!entry.is_directory()) continue;
    for (const auto& sub : fs::directory_iterator(entry.path()))
      if (sub.is_regular_file() && is_pcd_name(sub.path())) files.push_back(sub.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::filesystem::path pcd_sibling(const std::filesystem::path& pcd_file, const std::string& suffix) {
  return pcd_file.parent_path() / (pcd_file.stem().string() + suffix);
}

}  // namespace grasp::data
