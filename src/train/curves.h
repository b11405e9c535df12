// Training curves drawn with OpenCV (curves.png in a run directory), one panel per MetricSchema panel.
#pragma once
#include <filesystem>
#include <vector>

#include "train/metrics.h"

namespace grasp::train {

// One panel per schema.panels entry, 450 pixels apart (900 x 375 for two): every metric with that
// panel against the epoch, a dashed line at `best_epoch` (0-based; -1: none).
void draw_curves(const MetricSchema& schema, const std::vector<EpochMetrics>& history,
                 const std::filesystem::path& png, int best_epoch = -1);

}  // namespace grasp::train
