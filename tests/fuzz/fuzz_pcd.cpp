// Fuzzes the ASCII PCD point-cloud reader (read_pcd, Cornell pcdNNNN.txt) and the point-to-depth mapping.
#include <cstdint>

#include "common/check.h"
#include "data/pcd_depth.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  static fuzz::TempFile file("pcd", ".txt");
  try {
    const auto points = data::read_pcd(file.write(data, size));
    if (!points.empty()) (void)data::pcd_to_depth(points);
  } catch (const Error&) {
  }
  return 0;
}
