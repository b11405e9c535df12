// "Did you mean": edit distance and the closest name or path.
#include "common/suggest.h"

#include <algorithm>
#include <cctype>
#include <system_error>

namespace grasp {

int edit_distance(const std::string& a, const std::string& b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  auto lower = [](char c) { return std::tolower(static_cast<unsigned char>(c)); };
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      const int cost = lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && lower(a[i - 1]) == lower(b[j - 2]) && lower(a[i - 2]) == lower(b[j - 1]))
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::string closest_name(const std::string& word, const std::vector<std::string>& candidates) {
  const int limit = word.size() <= 4 ? 1 : word.size() <= 8 ? 2 : 3;
  std::string best;
  int best_distance = limit + 1;
  for (const auto& c : candidates) {
    if (c == word) continue;
    const int dist = edit_distance(word, c);
    if (dist < best_distance) {
      best = c;
      best_distance = dist;
    }
  }
  return best;
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string c = closest_name(word, candidates);
  return c.empty() ? "" : " (did you mean '" + c + "'?)";
}

namespace {

std::vector<std::string> entries(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end; it.increment(ec))
    names.push_back(it->path().filename().string());
  std::sort(names.begin(), names.end());  // the directory's order is not stable
  return names;
}

// The closest existing path to `p`, component by component; "" when a component has no close match.
std::filesystem::path closest_path(const std::filesystem::path& p) {
  std::error_code ec;
  if (p.empty() || std::filesystem::exists(p, ec)) return p;
  const std::filesystem::path parent = p.has_parent_path() && p.parent_path() != p ? closest_path(p.parent_path()) : "";
  if (p.has_parent_path() && p.parent_path() != p && parent.empty()) return "";
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == "..") return "";
  if (std::filesystem::exists(parent / name, ec)) return parent / name;  // only a folder above was mistyped
  const std::string match = closest_name(name, entries(parent));
  return match.empty() ? std::filesystem::path() : parent / match;
}

}  // namespace

std::string did_you_mean_path(const std::filesystem::path& missing) {
  std::error_code ec;
  if (missing.empty() || std::filesystem::exists(missing, ec)) return "";
  const std::filesystem::path c = closest_path(missing);
  return c.empty() ? "" : " (did you mean '" + c.string() + "'?)";
}

}  // namespace grasp
