// Fuzzes the Cornell rectangle reader (read_cornell_rects, pcdNNNNcpos/cneg.txt) and the rectangle geometry.
#include <cmath>
#include <cstdint>

#include "common/check.h"
#include "data/rect_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  static fuzz::TempFile file("cornell", "cpos.txt");
  try {
    size_t skipped = 0;
    const auto rects = data::read_cornell_rects(file.write(data, size), &skipped);
    for (const auto& r : rects) {
      volatile double sink = r.angle() + r.length() + r.width() + r.center().r + r.int_center().c;
      (void)sink;
    }
  } catch (const Error&) {
  }
  return 0;
}
