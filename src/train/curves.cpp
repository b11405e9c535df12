// OpenCV line plots of the training history.
#include "train/curves.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "eval/visualize.h"

namespace grasp::train {

namespace {
struct Series {
  std::string name;
  cv::Scalar color;
  std::vector<std::pair<double, double>> points;  // (epoch, value)
};

void plot(cv::Mat& canvas, cv::Rect area, const std::vector<Series>& series, const std::string& title, bool log_y,
          double y_min_fixed, double y_max_fixed) {
  cv::rectangle(canvas, area, cv::Scalar(200, 200, 200), 1);
  cv::putText(canvas, title, {area.x + 5, area.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
  double x_max = 1, y_min = 1e300, y_max = -1e300;
  for (const auto& s : series)
    for (auto [x, y] : s.points) {
      if (log_y && y <= 0) continue;
      x_max = std::max(x_max, x);
      const double v = log_y ? std::log10(y) : y;
      y_min = std::min(y_min, v);
      y_max = std::max(y_max, v);
    }
  if (!std::isnan(y_min_fixed)) y_min = y_min_fixed;
  if (!std::isnan(y_max_fixed)) y_max = y_max_fixed;
  if (y_min > y_max) y_min = 0, y_max = 1;
  if (y_max - y_min < 1e-9) y_max = y_min + 1;
  auto px = [&](double x, double y) {
    const double v = log_y ? std::log10(std::max(y, 1e-12)) : y;
    return cv::Point(area.x + static_cast<int>((x / x_max) * (area.width - 1)),
                     area.y + area.height - 1 - static_cast<int>((v - y_min) / (y_max - y_min) * (area.height - 1)));
  };
  for (int i = 0; i <= 4; ++i) {
    const double v = y_min + (y_max - y_min) * i / 4.0;
    const int yy = area.y + area.height - 1 - static_cast<int>(i / 4.0 * (area.height - 1));
    cv::line(canvas, {area.x, yy}, {area.x + area.width, yy}, cv::Scalar(235, 235, 235), 1);
    char label[32];
    std::snprintf(label, sizeof label, log_y ? "%.3g" : "%.2f", log_y ? std::pow(10.0, v) : v);
    cv::putText(canvas, label, {area.x - 58, yy + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
  }
  int legend_y = area.y + 16;
  for (const auto& s : series) {
    for (size_t i = 1; i < s.points.size(); ++i)
      cv::line(canvas, px(s.points[i - 1].first, s.points[i - 1].second), px(s.points[i].first, s.points[i].second),
               s.color, 2, cv::LINE_AA);
    for (auto [x, y] : s.points) cv::circle(canvas, px(x, y), 2, s.color, cv::FILLED, cv::LINE_AA);
    cv::putText(canvas, s.name, {area.x + area.width - 110, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, s.color, 1, cv::LINE_AA);
    legend_y += 16;
  }
  cv::putText(canvas, "epoch", {area.x + area.width / 2 - 20, area.y + area.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
}
}  // namespace

void draw_curves(const std::vector<EpochMetrics>& history, const std::filesystem::path& png) {
  cv::Mat canvas(360, 900, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<Series> loss = {{"total", {40, 40, 40}, {}}, {"pos", {200, 80, 30}, {}}, {"cos", {40, 160, 40}, {}},
                              {"sin", {30, 30, 200}, {}}, {"width", {160, 40, 160}, {}},
                              {"val loss", {150, 150, 0}, {}}};  // BGR teal
  Series acc{"val acc", {30, 120, 220}, {}};
  for (const auto& m : history) {
    const double x = m.epoch + 1;
    loss[0].points.emplace_back(x, m.loss);
    loss[1].points.emplace_back(x, m.loss_pos);
    loss[2].points.emplace_back(x, m.loss_cos);
    loss[3].points.emplace_back(x, m.loss_sin);
    loss[4].points.emplace_back(x, m.loss_width);
    if (m.val_accuracy >= 0) acc.points.emplace_back(x, m.val_accuracy);
    if (m.val_loss > 0) loss[5].points.emplace_back(x, m.val_loss);
  }
  plot(canvas, {70, 30, 360, 290}, loss, "loss (log): training terms, validation total", true, NAN, NAN);
  plot(canvas, {520, 30, 360, 290}, {acc}, "validation accuracy", false, 0.0, 1.0);
  eval::write_image(png, canvas);
}

}  // namespace grasp::train
