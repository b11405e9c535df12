// Test helpers for running the `grasp` binary in a Scratch folder: captured stdout/stderr/exit code.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "support/scratch.h"

namespace grasp::testing {

struct CliRun {
  int code = -1;  // exit status (-1 when the process did not exit normally)
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs the shell command `command` with stdout and stderr captured in `s`.
inline CliRun run_command(const Scratch& s, const std::string& command) {
  const auto out = s.dir / "stdout.txt", err = s.dir / "stderr.txt";
  const std::string cmd = command + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// Runs `grasp ARGS` (the binary of this build) with stdout and stderr captured in `s`.
inline CliRun run_grasp(const Scratch& s, const std::string& args) {
  return run_command(s, std::string(GRASP_BINARY) + " " + args);
}

// Lines of `text` (a last line without '\n' counts).
inline size_t count_lines(const std::string& text) {
  size_t n = 0;
  for (char c : text) n += c == '\n';
  return n + (!text.empty() && text.back() != '\n');
}

// The one error idiom seen from outside: exit `code` (2, bad input) and one "grasp: error: ..." line
// on stderr that contains `must_contain`.
inline void expect_one_line_error(const CliRun& r, const std::string& must_contain, int code = 2) {
  EXPECT_EQ(r.code, code) << r.err;
  EXPECT_EQ(count_lines(r.err), 1u) << r.err;
  EXPECT_EQ(r.err.rfind("grasp: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(must_contain), std::string::npos) << r.err;
}

}  // namespace grasp::testing
