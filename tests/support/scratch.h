// The one scratch-folder helper of the tests: a fresh folder per instance, removed on destruction.
#pragma once
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace grasp::testing {

// True when GRASP_KEEP_TEST_DIRS is set (to anything but "" or "0"): scratch folders are kept.
inline bool keep_test_dirs() {
  const char* v = std::getenv("GRASP_KEEP_TEST_DIRS");
  return v && *v && std::string(v) != "0";
}

// A new empty folder TMP/grasp_test_<pid>_<counter>_<tag> for one test (or one part of a test).
// pid + per-process counter make every instance's name unique, also under `ctest -j` and when a
// test makes several; any leftover of that name is wiped first, so nothing stale is ever read.
// The destructor removes the folder unless GRASP_KEEP_TEST_DIRS is set (then it prints the path).
class Scratch {
 public:
  explicit Scratch(const std::string& tag) : dir(make_name(tag)) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  ~Scratch() {
    if (keep_test_dirs()) {
      std::fprintf(stderr, "GRASP_KEEP_TEST_DIRS: kept %s\n", dir.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

  // The folder itself (also reachable as `dir`).
  const std::filesystem::path& path() const { return dir; }
  // A path inside the folder.
  std::filesystem::path operator/(const std::string& name) const { return dir / name; }

  const std::filesystem::path dir;

 private:
  static std::filesystem::path make_name(const std::string& tag) {
    static std::atomic<int> counter{0};
    return std::filesystem::temp_directory_path() /
           ("grasp_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" + tag);
  }
};

}  // namespace grasp::testing
