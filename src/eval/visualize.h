// Evaluation figures: RGB crop with GT (green) and predicted (red) rectangles beside the q/angle/width
// maps, contact sheets of a whole split, and label sheets of a dataset (positive/negative rectangles).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"
#include "eval/post_process.h"

namespace grasp::eval {

struct PanelOptions {
  int scale = 2;               // each [H, W] tile is drawn at scale x its size
  double width_max_px = 150;   // width colour map range [0, width_max_px]
  std::string title;           // a line above the panel, e.g. "pcd0100  success  IoU 0.42"
};

// An 8-bit 3-channel RGB image [H, W, 3] from a normalised CHW float input (the network's RGB
// channels, [3, H, W]), min-max stretched to 0..255.
cv::Mat rgb_from_chw(const float* chw, int rows, int cols);

// The panel as a BGR image ready for cv::imwrite: four tiles side by side with titles:
// "RGB + grasps" (the RGB crop, `rgb` being CV_8UC3 in RGB order [H, W, 3], GT rectangles green,
// predicted red with a dot at the centre), "quality" (viridis, [0, 1]), "angle" (cyclic HSV
// colour map, [-π/2, π/2]) and "width" (viridis, [0, width_max_px]). All maps must be [H, W].
cv::Mat render_panel(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds,
                     const GraspMaps& maps, const PanelOptions& opts = {});

// render_panel written as PNG; throws grasp::Error when writing fails.
void write_panel_png(const std::filesystem::path& path, const cv::Mat& rgb, const std::vector<GraspRect>& gts,
                     const std::vector<Grasp>& preds, const GraspMaps& maps, const PanelOptions& opts = {});

// One contact-sheet tile: the RGB crop (RGB order, [H, W, 3]) with GT rectangles (green) and the
// predicted grasps (red), framed green for a success and red for a miss, with `caption` below.
cv::Mat render_thumbnail(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds,
                         bool success, const std::string& caption);

// Draws label rectangles (source pixel coordinates) onto a BGR image shown at `scale` x the source
// size: positives green, negatives red (drawn first, under the positives); each rectangle's two jaw
// edges (p1->p2 and p3->p0: common/grasp.h) 3 px wide (2 px when scale < 0.75), its opening edges
// (p0->p1, p2->p3) 1 px.
void draw_labels(cv::Mat& bgr, const std::vector<GraspRect>& positive, const std::vector<GraspRect>& negative,
                 double scale = 1);

// One panel of a label sheet (`grasp data-info --vis`): the whole RGB image (RGB order, [H, W, 3])
// resized so that its longer side is `side` px, its labels drawn by draw_labels, `caption` (the id)
// in a kLabelCaptionHeight px strip below. BGR, label_tile_image_size + the strip.
constexpr int kLabelCaptionHeight = 18;
cv::Mat render_label_tile(const cv::Mat& rgb, const std::vector<GraspRect>& positive,
                          const std::vector<GraspRect>& negative, const std::string& caption, int side);
// The image part of such a panel for a cols x rows source image: longer side `side`, aspect kept.
cv::Size label_tile_image_size(int cols, int rows, int side);

// Tiles (BGR, any sizes) in a grid of `columns` columns, each cell as large as the largest tile,
// under a `title` strip (none when empty): a whole split at a glance. Cells kSheetGap px apart; the
// title strip kSheetTitleHeight px high.
constexpr int kSheetGap = 4, kSheetTitleHeight = 28;
cv::Mat render_sheet(const std::vector<cv::Mat>& tiles, int columns, const std::string& title);

// Collects one thumbnail per evaluated image and renders them as one near-square sheet titled
// with the count of successes.
class ContactSheet {
 public:
  void add(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds, bool success,
           const std::string& id, double max_iou);
  // "<what>: S/N correct (frame green = success, red = miss)" above ceil(sqrt(N)) columns.
  cv::Mat render(const std::string& what) const;

 private:
  std::vector<cv::Mat> tiles_;
  int successes_ = 0;
};

// Writes a BGR image in the format its extension names (.png, .jpg, ...), creating its folder;
// throws grasp::Error when writing fails.
void write_image(const std::filesystem::path& path, const cv::Mat& bgr);

}  // namespace grasp::eval
