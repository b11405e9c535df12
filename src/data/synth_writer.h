// Writing synthetic samples in the Cornell file layout (previews: eval::draw_labels).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "data/rect_io.h"  // format_cornell_rects, what the rectangle files hold
#include "data/synth_scene.h"

namespace grasp::data {

// Writes <dir>/pcd<id>r.png, pcd<id>d.tiff (float32 metres), pcd<id>cpos.txt, pcd<id>cneg.txt, where
// <id> is `id` with 4 digits. Rectangle files: one corner "x y" (column row) per line, 4 lines each.
void write_cornell_sample(const std::filesystem::path& dir, int id, const SynthSample& sample);

}  // namespace grasp::data
