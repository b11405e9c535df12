// Fuzzes the `grasp plan --grasp x,y,angle,width` string (robot::parse_number_list with 4 numbers).
#include <cmath>
#include <cstdint>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "robot/text_parse.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  try {
    const auto g = robot::parse_number_list(fuzz::as_text(data, size), 4, "--grasp");
    if (g.size() != 4) fuzz::fail("--grasp: not 4 numbers");
    for (double v : g)
      if (!std::isfinite(v)) fuzz::fail("--grasp: non-finite number accepted");
  } catch (const Error&) {
  }
  return 0;
}
