// Loss and accuracy curves drawn with OpenCV (curves.png in a run directory).
#pragma once
#include <filesystem>
#include <vector>

namespace grasp::train {

struct EpochMetrics {
  int epoch = 0;  // 0-based
  long step = 0;  // optimizer steps after this epoch
  double lr = 0;
  double loss = 0, loss_pos = 0, loss_cos = 0, loss_sin = 0, loss_width = 0;  // mean over the epoch
  double val_accuracy = -1;  // -1 when not validated this epoch
  double val_loss = -1;      // grasp loss on the validation images (eval mode, no augmentation)
  int val_images = 0;
  double images_per_s = 0;
  double seconds = 0;
};

// Two panels: training loss terms and the validation loss per epoch (log scale), and validation
// accuracy; epochs on the x axis, a dashed line at `best_epoch` (0-based; -1: none).
void draw_curves(const std::vector<EpochMetrics>& history, const std::filesystem::path& png, int best_epoch = -1);

}  // namespace grasp::train
