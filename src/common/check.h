// The one error idiom: GRASP_CHECK(cond, "op", "expected ..., got ", x) throws with the message.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace grasp {

// Thrown for invalid arguments: shapes, options, malformed input files.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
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
