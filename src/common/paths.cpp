// Locating the read-only shared data folder, and the path rules of configuration files.
#include "common/paths.h"

#include <cstdlib>

#include "common/check.h"

namespace grasp {

namespace fs = std::filesystem;

fs::path shared_dir() {
  if (const char* env = std::getenv("GRASP_SHARED_DIR"); env && *env) return env;
  fs::path here = fs::current_path();
  for (int up = 0; up < 4; ++up) {
    fs::path candidate = here / "../shared";
    if (fs::exists(candidate / "README.md")) return fs::weakly_canonical(candidate);
    if (!here.has_parent_path() || here.parent_path() == here) break;
    here = here.parent_path();
  }
#ifdef GRASP_DEFAULT_SHARED_DIR
  // Beside the source tree this binary was built from (a run from any folder of a checkout).
  if (const fs::path beside = GRASP_DEFAULT_SHARED_DIR; fs::exists(beside / "README.md")) return fs::weakly_canonical(beside);
#endif
  return "../shared";
}

fs::path shared_path(const std::string& relative) { return shared_dir() / relative; }

namespace {

const char kSharedVariable[] = "GRASP_SHARED_DIR";

std::string variable_value(const std::string& name) {
  if (name == kSharedVariable) return shared_dir().string();
  const char* v = std::getenv(name.c_str());
  GRASP_CHECK(v != nullptr, "${", name, "} is not set in the environment");
  return v;
}

// Is `a` inside folder `dir` (both absolute and lexically normal)?
bool is_inside(const fs::path& a, const fs::path& dir) {
  auto ai = a.begin();
  for (auto di = dir.begin(); di != dir.end(); ++di, ++ai) {
    if (di->empty()) continue;  // a trailing separator
    if (ai == a.end() || *ai != *di) return false;
  }
  return true;
}

}  // namespace

fs::path resolve_config_path(const std::string& text, const fs::path& base) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '$' && i + 1 < text.size() && text[i + 1] == '{') {
      const size_t end = text.find('}', i + 2);
      GRASP_CHECK(end != std::string::npos, "'", text, "': expected ${NAME}, got no closing '}'");
      out += variable_value(text.substr(i + 2, end - i - 2));
      i = end;
    } else {
      out += text[i];
    }
  }
  const fs::path p(out);
  const bool from_variable = text.rfind("${", 0) == 0;
  if (out.empty() || p.is_absolute() || from_variable || base.empty()) return p.lexically_normal();
  return (base / p).lexically_normal();
}

std::string portable_config_path(const fs::path& path, const fs::path& dir) {
  if (path.empty()) return "";
  const fs::path a = fs::absolute(path).lexically_normal();
  const fs::path shared = fs::absolute(shared_dir()).lexically_normal();
  if (is_inside(a, shared)) {
    const fs::path rest = a.lexically_relative(shared);
    return rest.empty() || rest == "." ? str_cat("${", kSharedVariable, "}")
                                       : str_cat("${", kSharedVariable, "}/", rest.generic_string());
  }
  if (path.is_absolute()) return path.lexically_normal().string();
  const fs::path r = a.lexically_relative(fs::absolute(dir).lexically_normal());
  return r.empty() ? a.string() : r.generic_string();
}

}  // namespace grasp
