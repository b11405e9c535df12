// Fuzzes the camera YAML (Camera::from_yaml_string) and one back-projection with the parsed intrinsics.
#include <cstdint>

#include "common/check.h"
#include "fuzz/fuzz_util.h"
#include "robot/camera.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  try {
    const robot::Camera camera = robot::Camera::from_yaml_string(fuzz::as_text(data, size), "fuzz_camera.yaml");
    (void)camera.back_project(camera.width / 2.0, camera.height / 2.0, 1.0);
  } catch (const Error&) {
  }
  return 0;
}
