// Test helpers for running the `grasp` binary in a Scratch folder: captured stdout/stderr/exit code.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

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

}  // namespace grasp::testing
