// Fuzzes the Jacquard grasp reader (read_jacquard_rects, *_grasps.txt "x;y;theta;w;h" lines).
#include <cstdint>

#include "common/check.h"
#include "data/rect_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  static fuzz::TempFile file("jacquard", "_grasps.txt");
  try {
    const auto rects = data::read_jacquard_rects(file.write(data, size));
    for (const auto& r : rects) {
      volatile double sink = r.angle() + r.length() + r.width() + r.center().r;
      (void)sink;
    }
  } catch (const Error&) {
  }
  return 0;
}
