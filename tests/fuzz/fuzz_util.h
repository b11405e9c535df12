// Helpers shared by the fuzz targets: the input as text, and a per-process temporary file for parsers that take a path.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace grasp::fuzz {

inline std::string as_text(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// DIR/grasp_fuzz_<tag>_<pid><suffix>, rewritten for every input and removed at exit; DIR is /dev/shm when
// there is one (memory: a disk busy with other work makes file-based targets 50x slower), else the temp
// directory. One per process, so parallel fuzzing jobs (-jobs / -fork) do not share it.
inline std::filesystem::path scratch_dir() {
  std::error_code ec;
  if (std::filesystem::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0) return "/dev/shm";
  return std::filesystem::temp_directory_path();
}

class TempFile {
 public:
  explicit TempFile(const std::string& tag, const std::string& suffix = ".txt")
      : path_(scratch_dir() / ("grasp_fuzz_" + tag + "_" + std::to_string(::getpid()) + suffix)) {}
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::filesystem::path& write(const uint8_t* data, size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
      std::fprintf(stderr, "fuzz: cannot write %s\n", path_.c_str());
      std::abort();
    }
    return path_;
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A violated property of a parser (not a grasp::Error): report and abort, so libFuzzer keeps the input.
[[noreturn]] inline void fail(const char* what, const std::string& detail = "") {
  std::fprintf(stderr, "fuzz property violated: %s %s\n", what, detail.c_str());
  std::abort();
}

}  // namespace grasp::fuzz
