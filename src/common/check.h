// The one error idiom: GRASP_CHECK(cond, "op", "expected ..., got ", x) throws with the message.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace grasp {

// Thrown for invalid arguments: shapes, options, malformed input files (exit code 2).
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown when valid work fails while it runs: an I/O error, a non-finite training, an unreachable
// target where an exit was asked for (exit code 3). An Error, so every catch of Error still sees it.
struct RuntimeFailure : Error {
  using Error::Error;
};

// The process exit codes every subcommand follows (README "Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 1,        // the command line: an unknown option, a missing required one
  kExitBadInput = 2,     // a file, value or config that cannot be used (grasp::Error)
  kExitRuntime = 3,      // grasp::RuntimeFailure and any other failure while running
  kExitInterrupted = 130,  // SIGINT/SIGTERM, the run stopped cleanly (128 + SIGINT)
};

namespace detail {
template <typename T>
void stream_one(std::ostringstream& os, const T& v) {
  if constexpr (requires { v.begin(); v.end(); } && !std::is_convertible_v<T, std::string>) {
    os << '[';
    bool first = true;
    for (const auto& e : v) {
      if (!first) os << ", ";
      os << e;
      first = false;
    }
    os << ']';
  } else {
    os << v;
  }
}
}  // namespace detail

// Concatenates values into a string; containers print as [a, b, c] (shapes).
template <typename... Args>
std::string str_cat(const Args&... args) {
  std::ostringstream os;
  (detail::stream_one(os, args), ...);
  return os.str();
}

}  // namespace grasp

// GRASP_CHECK(cond, what...): throws grasp::Error("what...") when cond is false.
#define GRASP_CHECK(cond, ...)                                \
  do {                                                        \
    if (!(cond)) throw ::grasp::Error(::grasp::str_cat(__VA_ARGS__)); \
  } while (0)

#define GRASP_FAIL(...) throw ::grasp::Error(::grasp::str_cat(__VA_ARGS__))

// GRASP_RUNTIME_CHECK(cond, what...): throws grasp::RuntimeFailure (exit code 3) when cond is false.
#define GRASP_RUNTIME_CHECK(cond, ...)                                         \
  do {                                                                         \
    if (!(cond)) throw ::grasp::RuntimeFailure(::grasp::str_cat(__VA_ARGS__)); \
  } while (0)

#define GRASP_RUNTIME_FAIL(...) throw ::grasp::RuntimeFailure(::grasp::str_cat(__VA_ARGS__))
