// Test helper: the message of the grasp::Error a callable throws.
#pragma once
#include <string>

#include "common/check.h"

namespace grasp::testing {

// The message of the grasp::Error thrown by `f`, or "" when nothing is thrown (any other exception
// escapes and fails the test).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const grasp::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace grasp::testing
