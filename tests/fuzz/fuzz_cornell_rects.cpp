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
    data::RectReport report;
    const ImageDims image{640, 480};
    const auto rects = data::read_cornell_rects(file.write(data, size), &report, &image);
    for (const auto& r : rects) {
      volatile double sink = r.angle() + r.length() + r.width() + r.center().r + r.int_center().c;
      (void)sink;
    }
  } catch (const Error&) {
  }
  return 0;
}
