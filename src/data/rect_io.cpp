// Label-file parsers with line-accurate error messages.
#include "data/rect_io.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "common/check.h"

namespace grasp::data {
namespace {

std::vector<std::string> read_lines(const std::filesystem::path& file, const char* what, bool empty_ok = false) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_regular_file(file, ec), what, ": expected a label file ", file.string(),
              ", got a missing path");
  std::ifstream in(file);
  GRASP_CHECK(in.good(), what, ": cannot open ", file.string());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  // Trailing blank lines are not content.
  while (!lines.empty() && lines.back().find_first_not_of(" \t") == std::string::npos) lines.pop_back();
  GRASP_CHECK(empty_ok || !lines.empty(), what, ": ", file.string(), ": expected at least one label line, got an empty file");
  return lines;
}

// Parses a whole token as a double (accepts "NaN", "inf"); false when it is not a number.
bool parse_number(const std::string& token, double& value) {
  if (token.empty()) return false;
  errno = 0;
  char* end = nullptr;
  value = std::strtod(token.c_str(), &end);
  return end == token.c_str() + token.size();
}

std::vector<std::string> split_on(const std::string& line, bool (*is_sep)(char)) {
  std::vector<std::string> tokens;
  std::string cur;
  bool in_token = false;
  for (char ch : line) {
    if (is_sep(ch)) {
      if (in_token) tokens.push_back(cur);
      cur.clear();
      in_token = false;
    } else {
      cur += ch;
      in_token = true;
    }
  }
  if (in_token) tokens.push_back(cur);
  return tokens;
}

bool is_space(char ch) { return ch == ' ' || ch == '\t'; }

// One rectangle of a Cornell file: its corners as written, the line of its first corner, and whether
// every coordinate is finite (a NaN/inf rectangle's corners are left at 0).
struct CornellRow {
  GraspRect rect;
  size_t line = 0;
  bool finite = true;
};

std::vector<CornellRow> parse_cornell(const std::vector<std::string>& lines, const std::filesystem::path& file) {
  GRASP_CHECK(lines.size() % 4 == 0, "read cornell rectangles: ", file.string(), ":", lines.size() - lines.size() % 4 + 1,
              ": expected 4 vertex lines per rectangle, got ", lines.size() % 4, " trailing line(s)");
  std::vector<CornellRow> rows;
  for (size_t first = 0; first < lines.size(); first += 4) {
    CornellRow row;
    row.line = first + 1;
    for (size_t k = 0; k < 4; ++k) {
      const std::string& line = lines[first + k];
      const auto tokens = split_on(line, is_space);
      double x = 0, y = 0;
      GRASP_CHECK(tokens.size() == 2 && parse_number(tokens[0], x) && parse_number(tokens[1], y),
                  "read cornell rectangles: ", file.string(), ":", first + k + 1,
                  ": expected a vertex \"x y\" (two numbers), got \"", line, "\"");
      if (!std::isfinite(x) || !std::isfinite(y)) row.finite = false;
      else row.rect.pts[k] = {y, x};
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

std::string implausible_rect(const GraspRect& r, const ImageDims* image) {
  double twice_area = 0;  // shoelace
  for (int k = 0; k < 4; ++k) {
    const PointRC& a = r.pts[k];
    const PointRC& b = r.pts[(k + 1) % 4];
    twice_area += a.c * b.r - b.c * a.r;
  }
  if (std::abs(twice_area) < 2.0) return str_cat("a rectangle of area ", std::abs(twice_area) / 2, " px^2 (below 1)");
  if (!image) return "";
  const double w = double(image->width), h = double(image->height);
  for (const PointRC& p : r.pts)
    if (p.c < -w || p.c > 2 * w || p.r < -h || p.r > 2 * h)
      return str_cat("a vertex at x ", p.c, ", y ", p.r, ", more than an image side outside the ", image->width, " x ",
                     image->height, " image");
  return "";
}

std::vector<GraspRect> read_cornell_rects(const std::filesystem::path& file, RectReport* report, const ImageDims* image) {
  std::vector<GraspRect> rects;
  for (CornellRow& row : parse_cornell(read_lines(file, "read cornell rectangles"), file)) {
    if (!row.finite) {
      if (report) ++report->nonfinite;
      continue;
    }
    for (PointRC& p : row.rect.pts) p = {std::nearbyint(p.r), std::nearbyint(p.c)};  // half to even, like Python's round
    const std::string why = implausible_rect(row.rect, image);
    if (why.empty()) rects.push_back(row.rect);
    else if (report) report->dropped.push_back(str_cat(file.string(), ":", row.line, ": ", why));
  }
  return rects;
}

std::vector<GraspRect> read_cornell_corners(const std::filesystem::path& file, size_t* nonfinite) {
  std::vector<GraspRect> rects;
  for (const CornellRow& row : parse_cornell(read_lines(file, "read cornell rectangles", true), file)) {
    if (row.finite) rects.push_back(row.rect);
    else if (nonfinite) ++*nonfinite;
  }
  return rects;
}

std::string format_cornell_rects(const std::vector<GraspRect>& rects, int decimals) {
  GRASP_CHECK(decimals >= 0 && decimals <= 9, "format_cornell_rects: expected 0 to 9 decimals, got ", decimals);
  std::string text;
  char line[128];
  for (const auto& rect : rects)
    for (const auto& p : rect.pts) {
      const int n = std::snprintf(line, sizeof line, "%.*f %.*f\n", decimals, p.c, decimals, p.r);
      GRASP_CHECK(n > 0 && size_t(n) < sizeof line, "format_cornell_rects: a corner too large to write: x ", p.c, ", y ", p.r);
      text += line;
    }
  return text;
}

std::vector<GraspRect> read_jacquard_rects(const std::filesystem::path& file, RectReport* report, const ImageDims* image) {
  const std::vector<std::string> lines = read_lines(file, "read jacquard grasps");
  std::vector<GraspRect> rects;
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto tokens = split_on(lines[i], [](char ch) { return ch == ';'; });
    double v[5] = {};
    bool ok = tokens.size() == 5;
    for (size_t k = 0; ok && k < 5; ++k) {
      std::string t = tokens[k];
      const size_t a = t.find_first_not_of(" \t"), b = t.find_last_not_of(" \t");
      t = a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
      ok = parse_number(t, v[k]) && std::isfinite(v[k]);
    }
    GRASP_CHECK(ok, "read jacquard grasps: ", file.string(), ":", i + 1,
                ": expected \"x;y;theta;w;h\" (five finite numbers), got \"", lines[i], "\"");
    Grasp g;
    g.center = {v[1], v[0]};
    g.angle = -v[2] / 180.0 * M_PI;
    g.length = v[3];
    g.width = v[4];
    const GraspRect rect = g.to_rect();
    const std::string why = implausible_rect(rect, image);
    if (why.empty()) rects.push_back(rect);
    else if (report) report->dropped.push_back(str_cat(file.string(), ":", i + 1, ": ", why));
  }
  return rects;
}

}  // namespace grasp::data
