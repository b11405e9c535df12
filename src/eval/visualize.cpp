// OpenCV drawing of evaluation panels.
#include "eval/visualize.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "common/safetensors.h"

namespace grasp::eval {

namespace {

const cv::Scalar kPositiveColour(0, 200, 0), kNegativeColour(0, 0, 230);  // BGR

// A map [H, W] as a BGR colour-mapped tile, values clamped to [lo, hi].
cv::Mat colour_tile(const Map& m, double lo, double hi, int colormap, int scale) {
  cv::Mat f(m.rows, m.cols, CV_32F, const_cast<float*>(m.data.data()));
  cv::Mat u8;
  f.convertTo(u8, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));  // saturating
  cv::Mat bgr;
  cv::applyColorMap(u8, bgr, colormap);
  cv::resize(bgr, bgr, cv::Size(m.cols * scale, m.rows * scale), 0, 0, cv::INTER_NEAREST);
  return bgr;
}

constexpr int kShift = 4;  // sub-pixel precision for cv::polylines and cv::line

// The corners of `rect` in an image drawn at `scale` x the source pixels, in kShift fixed point: the
// source pixel centre (r, c) lies at (r + 0.5) * scale - 0.5.
std::vector<cv::Point> scaled_corners(const GraspRect& rect, double scale) {
  std::vector<cv::Point> pts;
  for (const PointRC& p : rect.pts)
    pts.emplace_back(int(std::lround(((p.c + 0.5) * scale - 0.5) * (1 << kShift))),
                     int(std::lround(((p.r + 0.5) * scale - 0.5) * (1 << kShift))));
  return pts;
}

void draw_rect(cv::Mat& img, const GraspRect& rect, const cv::Scalar& colour, double scale, int thickness) {
  cv::polylines(img, std::vector<std::vector<cv::Point>>{scaled_corners(rect, scale)}, true, colour, thickness,
                cv::LINE_AA, kShift);
}

// The opening edges (p0->p1, p2->p3) 1 px, the jaw edges (p1->p2, p3->p0) thicker: 3 px, 2 px on a
// downscaled image (where the rectangles are small).
void draw_rect_with_jaws(cv::Mat& img, const GraspRect& rect, const cv::Scalar& colour, double scale) {
  const std::vector<cv::Point> pts = scaled_corners(rect, scale);
  const int jaw = scale < 0.75 ? 2 : 3;
  for (int k = 0; k < 4; ++k)
    cv::line(img, pts[k], pts[(k + 1) % 4], colour, k % 2 == 0 ? 1 : jaw, cv::LINE_AA, kShift);
}

// Puts a title strip of height `h` above the tile.
cv::Mat with_title(const cv::Mat& tile, const std::string& title, int h) {
  cv::Mat out(tile.rows + h, tile.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  tile.copyTo(out(cv::Rect(0, h, tile.cols, tile.rows)));
  cv::putText(out, title, cv::Point(6, h - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return out;
}

}  // namespace

cv::Mat rgb_from_chw(const float* chw, int rows, int cols) {
  const size_t plane = size_t(rows) * cols;
  float lo = chw[0], hi = chw[0];
  for (size_t i = 0; i < 3 * plane; ++i) lo = std::min(lo, chw[i]), hi = std::max(hi, chw[i]);
  const float span = hi > lo ? hi - lo : 1.0f;
  cv::Mat rgb(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      for (int ch = 0; ch < 3; ++ch)
        rgb.at<cv::Vec3b>(r, c)[ch] =
            cv::saturate_cast<uint8_t>(255.0f * (chw[size_t(ch) * plane + size_t(r) * cols + c] - lo) / span);
  return rgb;
}

cv::Mat render_panel(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds,
                     const GraspMaps& maps, const PanelOptions& opts) {
  GRASP_CHECK(rgb.type() == CV_8UC3, "render_panel: expected an 8-bit 3-channel RGB image, got OpenCV type ",
              rgb.type());
  GRASP_CHECK(maps.q.same_shape(maps.angle) && maps.q.same_shape(maps.width) && maps.q.rows == rgb.rows &&
                  maps.q.cols == rgb.cols,
              "render_panel: expected RGB and maps of one shape, got RGB [", rgb.rows, ", ", rgb.cols, "], q [",
              maps.q.rows, ", ", maps.q.cols, "], angle [", maps.angle.rows, ", ", maps.angle.cols, "], width [",
              maps.width.rows, ", ", maps.width.cols, "]");
  GRASP_CHECK(opts.scale >= 1, "render_panel: expected scale >= 1, got ", opts.scale);
  const int s = opts.scale;
  cv::Mat photo;
  cv::cvtColor(rgb, photo, cv::COLOR_RGB2BGR);
  cv::resize(photo, photo, cv::Size(rgb.cols * s, rgb.rows * s), 0, 0, cv::INTER_LINEAR);
  for (const GraspRect& gt : gts) draw_rect(photo, gt, cv::Scalar(0, 200, 0), s, 1);
  for (const Grasp& g : preds) {
    draw_rect(photo, g.to_rect(), cv::Scalar(0, 0, 255), s, 2);
    cv::circle(photo, cv::Point(int(std::lround((g.center.c + 0.5) * s - 0.5)), int(std::lround((g.center.r + 0.5) * s - 0.5))), 3,
               cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA);
  }
  constexpr int title_h = 28;
  std::vector<cv::Mat> tiles = {
      with_title(photo, gts.empty() ? "RGB: predicted red" : "RGB: GT green, predicted red", title_h),
      with_title(colour_tile(maps.q, 0.0, 1.0, cv::COLORMAP_VIRIDIS, s), "quality [0, 1]", title_h),
      with_title(colour_tile(maps.angle, -M_PI / 2, M_PI / 2, cv::COLORMAP_HSV, s),
                 "angle [-pi/2, pi/2]", title_h),
      with_title(colour_tile(maps.width, 0.0, opts.width_max_px, cv::COLORMAP_VIRIDIS, s),
                 "width [0, " + std::to_string(int(opts.width_max_px)) + "] px", title_h)};
  const int gap = 6;
  cv::Mat row(tiles[0].rows, int(tiles.size()) * tiles[0].cols + int(tiles.size() - 1) * gap, CV_8UC3,
              cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < tiles.size(); ++i)
    tiles[i].copyTo(row(cv::Rect(int(i) * (tiles[0].cols + gap), 0, tiles[i].cols, tiles[i].rows)));
  if (opts.title.empty()) return row;
  return with_title(row, opts.title, title_h + 4);
}

void write_image(const std::filesystem::path& path, const cv::Mat& bgr) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  // Encoded in memory, then written atomically: a kill never leaves a half-written picture.
  std::vector<uint8_t> bytes;
  bool encoded = false;
  try {
    encoded = cv::imencode(path.extension().string(), bgr, bytes);
  } catch (const cv::Exception& e) {  // e.g. an extension no codec handles
    GRASP_FAIL("write_image: could not write ", path.string(), ": expected a .png or .jpg name (", e.err, ")");
  }
  GRASP_CHECK(encoded, "write_image: could not write ", path.string(), ": expected a .png or .jpg name");
  write_file_atomic(path, bytes.data(), bytes.size());
}

void write_panel_png(const std::filesystem::path& path, const cv::Mat& rgb, const std::vector<GraspRect>& gts,
                     const std::vector<Grasp>& preds, const GraspMaps& maps, const PanelOptions& opts) {
  write_image(path, render_panel(rgb, gts, preds, maps, opts));
}

cv::Mat render_thumbnail(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds,
                         bool success, const std::string& caption) {
  GRASP_CHECK(rgb.type() == CV_8UC3, "render_thumbnail: expected an 8-bit 3-channel RGB image, got OpenCV type ",
              rgb.type());
  cv::Mat photo;
  cv::cvtColor(rgb, photo, cv::COLOR_RGB2BGR);
  for (const GraspRect& gt : gts) draw_rect(photo, gt, cv::Scalar(0, 200, 0), 1, 1);
  for (const Grasp& g : preds) draw_rect(photo, g.to_rect(), cv::Scalar(0, 0, 255), 1, 2);
  constexpr int frame = 4, caption_h = 20;
  const cv::Scalar frame_colour = success ? cv::Scalar(0, 170, 0) : cv::Scalar(0, 0, 220);
  cv::Mat tile(photo.rows + 2 * frame + caption_h, photo.cols + 2 * frame, CV_8UC3, cv::Scalar(255, 255, 255));
  tile(cv::Rect(0, 0, tile.cols, photo.rows + 2 * frame)).setTo(frame_colour);
  photo.copyTo(tile(cv::Rect(frame, frame, photo.cols, photo.rows)));
  cv::putText(tile, caption, cv::Point(frame, tile.rows - 6), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return tile;
}

void draw_labels(cv::Mat& bgr, const std::vector<GraspRect>& positive, const std::vector<GraspRect>& negative,
                 double scale) {
  GRASP_CHECK(bgr.type() == CV_8UC3, "draw_labels: expected an 8-bit 3-channel BGR image, got OpenCV type ", bgr.type());
  GRASP_CHECK(scale > 0, "draw_labels: expected a positive scale, got ", scale);
  for (const GraspRect& r : negative) draw_rect_with_jaws(bgr, r, kNegativeColour, scale);
  for (const GraspRect& r : positive) draw_rect_with_jaws(bgr, r, kPositiveColour, scale);
}

cv::Mat render_label_tile(const cv::Mat& rgb, const std::vector<GraspRect>& positive,
                          const std::vector<GraspRect>& negative, const std::string& caption, int side) {
  GRASP_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(), "render_label_tile: expected an 8-bit 3-channel RGB image, got OpenCV type ",
              rgb.type());
  GRASP_CHECK(side >= 16, "render_label_tile: expected a side of at least 16 px, got ", side);
  const cv::Size size = label_tile_image_size(rgb.cols, rgb.rows, side);
  const double scale = double(size.width) / rgb.cols;
  cv::Mat photo;
  cv::cvtColor(rgb, photo, cv::COLOR_RGB2BGR);
  cv::resize(photo, photo, size, 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  draw_labels(photo, positive, negative, scale);
  cv::Mat tile(photo.rows + kLabelCaptionHeight, photo.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  photo.copyTo(tile(cv::Rect(0, 0, photo.cols, photo.rows)));
  double font = 0.4;  // smaller for a long id, so that it fits under the image
  int baseline = 0;
  while (font > 0.25 && cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, font, 1, &baseline).width > tile.cols - 4)
    font -= 0.05;
  cv::putText(tile, caption, cv::Point(2, tile.rows - 5), cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return tile;
}

cv::Size label_tile_image_size(int cols, int rows, int side) {
  const double scale = double(side) / std::max(cols, rows);
  return {std::max(1, int(std::lround(cols * scale))), std::max(1, int(std::lround(rows * scale)))};
}

cv::Mat render_sheet(const std::vector<cv::Mat>& tiles, int columns, const std::string& title) {
  GRASP_CHECK(!tiles.empty(), "render_sheet: expected at least one tile, got none");
  GRASP_CHECK(columns >= 1, "render_sheet: expected columns >= 1, got ", columns);
  int cell_w = 0, cell_h = 0;
  for (const cv::Mat& t : tiles) {
    GRASP_CHECK(t.type() == CV_8UC3, "render_sheet: expected 8-bit 3-channel tiles, got OpenCV type ", t.type());
    cell_w = std::max(cell_w, t.cols), cell_h = std::max(cell_h, t.rows);
  }
  const int gap = kSheetGap, cols = std::min<int>(columns, int(tiles.size()));
  const int rows = (int(tiles.size()) + cols - 1) / cols;
  cv::Mat sheet(rows * cell_h + (rows - 1) * gap, cols * cell_w + (cols - 1) * gap, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int r = int(i) / cols, c = int(i) % cols;
    tiles[i].copyTo(sheet(cv::Rect(c * (cell_w + gap), r * (cell_h + gap), tiles[i].cols, tiles[i].rows)));
  }
  return title.empty() ? sheet : with_title(sheet, title, kSheetTitleHeight);
}

void ContactSheet::add(const cv::Mat& rgb, const std::vector<GraspRect>& gts, const std::vector<Grasp>& preds,
                       bool success, const std::string& id, double max_iou) {
  char caption[96];
  std::snprintf(caption, sizeof caption, "%s  IoU %.2f", id.c_str(), max_iou);
  tiles_.push_back(render_thumbnail(rgb, gts, preds, success, caption));
  successes_ += success;
}

cv::Mat ContactSheet::render(const std::string& what) const {
  const std::string title = what + ": " + std::to_string(successes_) + "/" + std::to_string(tiles_.size()) +
                            " correct (frame green = success, red = miss)";
  return render_sheet(tiles_, int(std::ceil(std::sqrt(double(tiles_.size())))), title);
}

}  // namespace grasp::eval
