// OpenCV line plots of the training history.
#include "train/curves.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <opencv2/imgproc.hpp>

#include "eval/visualize.h"

namespace grasp::train {

namespace {
struct Series {
  std::string name;
  cv::Scalar color;
  std::vector<std::pair<double, double>> points;  // (epoch, value)
};

// A round tick spacing (1, 2 or 5 times a power of ten) giving at most about `ticks` ticks over [0, span].
double nice_step(double span, int ticks) {
  const double raw = std::max(span / ticks, 1.0);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

void text(cv::Mat& canvas, const std::string& s, cv::Point at, double scale, cv::Scalar color) {
  cv::putText(canvas, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

// One panel: `series` against the epoch in `area`, y ticks at the left, epoch ticks below, the
// legend in a white box at the top right, and a dashed line at `best_epoch` (1-based; 0 = none).
void plot(cv::Mat& canvas, cv::Rect area, const std::vector<Series>& series, const std::string& title, bool log_y,
          double y_min_fixed, double y_max_fixed, int best_epoch) {
  const cv::Scalar grid(235, 235, 235), ink(80, 80, 80);
  cv::rectangle(canvas, area, cv::Scalar(200, 200, 200), 1);
  text(canvas, title, {area.x + 5, area.y - 8}, 0.55, cv::Scalar(30, 30, 30));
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
  auto px_x = [&](double x) { return area.x + static_cast<int>(std::lround(x / x_max * (area.width - 1))); };
  auto px = [&](double x, double y) {
    const double v = log_y ? std::log10(std::max(y, 1e-12)) : y;
    return cv::Point(px_x(x), area.y + area.height - 1 -
                                  static_cast<int>(std::lround((v - y_min) / (y_max - y_min) * (area.height - 1))));
  };
  for (int i = 0; i <= 4; ++i) {
    const double v = y_min + (y_max - y_min) * i / 4.0;
    const int yy = area.y + area.height - 1 - static_cast<int>(std::lround(i / 4.0 * (area.height - 1)));
    cv::line(canvas, {area.x, yy}, {area.x + area.width, yy}, grid, 1);
    char label[32];
    std::snprintf(label, sizeof label, log_y ? "%.3g" : "%.2f", log_y ? std::pow(10.0, v) : v);
    text(canvas, label, {area.x - 58, yy + 4}, 0.4, ink);
  }
  const double step = nice_step(x_max, 6);
  const int bottom = area.y + area.height;
  for (double t = step; t <= x_max + 1e-9; t += step) {
    const int xx = px_x(t);
    cv::line(canvas, {xx, bottom}, {xx, bottom + 4}, ink, 1);
    const std::string label = std::to_string(static_cast<long>(t));
    text(canvas, label, {xx - 4 * static_cast<int>(label.size()), bottom + 17}, 0.4, ink);
  }
  if (best_epoch > 0) {
    const int xx = px_x(best_epoch);
    for (int y = area.y; y < bottom; y += 8) cv::line(canvas, {xx, y}, {xx, std::min(y + 4, bottom)}, ink, 1);
    const std::string label = "best " + std::to_string(best_epoch);
    int baseline = 0;
    const int w = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &baseline).width;
    const bool left_of_line = xx + 4 + w > area.x + area.width;  // keep the label inside the panel
    text(canvas, label, {left_of_line ? xx - 4 - w : xx + 4, bottom - 6}, 0.4, ink);
  }
  for (const auto& s : series) {
    for (size_t i = 1; i < s.points.size(); ++i)
      cv::line(canvas, px(s.points[i - 1].first, s.points[i - 1].second), px(s.points[i].first, s.points[i].second),
               s.color, 2, cv::LINE_AA);
    for (auto [x, y] : s.points) cv::circle(canvas, px(x, y), 2, s.color, cv::FILLED, cv::LINE_AA);
  }
  // Legend over the curves, on white, so that no line runs through its text: in the corner that
  // hides the fewest points (top right when that is a tie).
  int text_width = 72;  // the box fits the longest legend (108 px at least, as before)
  for (const auto& s : series) {
    int baseline = 0;
    text_width = std::max(text_width, cv::getTextSize(s.name, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width + 4);
  }
  const cv::Size size(36 + text_width, 8 + 16 * static_cast<int>(series.size()));
  const int left = area.x + 4, right = area.x + area.width - 4 - size.width;
  const int top = area.y + 4, low = area.y + area.height - 4 - size.height;
  cv::Rect box(right, top, size.width, size.height);
  int hidden_least = -1;
  for (const cv::Point corner : {cv::Point(right, top), cv::Point(right, low), cv::Point(left, top), cv::Point(left, low)}) {
    const cv::Rect candidate(corner, size);
    int hidden = 0;
    for (const auto& s : series)
      for (size_t i = 0; i < s.points.size(); ++i) {
        const cv::Point a = px(s.points[i].first, s.points[i].second);
        hidden += candidate.contains(a);
        if (i > 0) hidden += candidate.contains((a + px(s.points[i - 1].first, s.points[i - 1].second)) / 2);
      }
    if (hidden_least < 0 || hidden < hidden_least) hidden_least = hidden, box = candidate;
  }
  cv::rectangle(canvas, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(canvas, box, cv::Scalar(200, 200, 200), 1);
  for (size_t i = 0; i < series.size(); ++i) {
    const int yy = box.y + 16 + 16 * static_cast<int>(i);
    cv::line(canvas, {box.x + 6, yy - 4}, {box.x + 24, yy - 4}, series[i].color, 2, cv::LINE_AA);
    text(canvas, series[i].name, {box.x + 30, yy}, 0.45, series[i].color);
  }
  text(canvas, "epoch", {area.x + area.width / 2 - 20, bottom + 34}, 0.45, ink);
}
}  // namespace

void draw_curves(const MetricSchema& schema, const std::vector<EpochMetrics>& history, const std::filesystem::path& png,
                 int best_epoch) {
  const int panels = static_cast<int>(std::max<size_t>(schema.panels.size(), 1));
  cv::Mat canvas(375, 450 * panels, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<std::vector<Series>> series(schema.panels.size());
  for (const auto* group : {&schema.train, &schema.val, &schema.loop})
    for (const auto& spec : *group) {
      if (spec.panel < 0 || spec.panel >= static_cast<int>(series.size())) continue;
      Series s{spec.legend, cv::Scalar(spec.bgr[0], spec.bgr[1], spec.bgr[2]), {}};
      for (const auto& m : history)
        if (m.has(spec.name) && std::isfinite(m.get(spec.name))) s.points.emplace_back(m.epoch + 1, m.get(spec.name));
      series[spec.panel].push_back(std::move(s));
    }
  for (size_t p = 0; p < schema.panels.size(); ++p) {
    const CurvePanel& panel = schema.panels[p];
    plot(canvas, {70 + 450 * static_cast<int>(p), 30, 360, 290}, series[p], panel.title, panel.log_y, panel.y_min,
         panel.y_max, best_epoch + 1);
  }
  eval::write_image(png, canvas);
}

}  // namespace grasp::train
