// Test fixtures: temporary Cornell/Jacquard trees with synthetic images whose objects sit exactly
// under their grasp rectangles, so geometric transforms can be checked against the pixels.
#pragma once
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/grasp.h"
#include "support/scratch.h"

namespace grasp::testing {

inline void write_text(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// Cornell cpos text for rectangles (x = col, y = row per line).
inline std::string cornell_text(const std::vector<GraspRect>& rects) {
  std::string s;
  for (const auto& r : rects)
    for (const auto& p : r.pts) s += std::to_string(p.c) + " " + std::to_string(p.r) + "\n";
  return s;
}

// Paints each rectangle (enlarged by 30%) as an object: depth 0.3 m above a 0 background, white
// on black in RGB. Returns {rgb (BGR for imwrite), depth}.
inline std::pair<cv::Mat, cv::Mat> object_images(int rows, int cols, const std::vector<GraspRect>& rects) {
  cv::Mat bgr(rows, cols, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat depth(rows, cols, CV_32F, cv::Scalar(0));
  for (const auto& r : rects) {
    const PointRC c = r.center();
    std::vector<cv::Point> poly;
    for (const auto& p : r.pts) {
      const double gr = c.r + (p.r - c.r) * 1.3, gc = c.c + (p.c - c.c) * 1.3;
      poly.emplace_back(static_cast<int>(std::lround(gc)), static_cast<int>(std::lround(gr)));
    }
    cv::fillConvexPoly(bgr, poly, cv::Scalar(255, 255, 255));
    cv::fillConvexPoly(depth, poly, cv::Scalar(0.3));
  }
  return {bgr, depth};
}

// Rectangles with integer corners (Cornell stores sub-pixel values; the loader rounds them).
inline GraspRect make_rect(double cr, double cc, double angle, double length, double width) {
  Grasp g;
  g.center = {cr, cc};
  g.angle = angle;
  g.length = length;
  g.width = width;
  GraspRect r = g.to_rect();
  for (auto& p : r.pts) p = {std::nearbyint(p.r), std::nearbyint(p.c)};
  return r;
}

// A Cornell tree DIR/01/pcdNNNN{r.png, d.tiff, cpos.txt} with `n` synthetic 640 x 480 images.
inline std::vector<std::vector<GraspRect>> write_cornell_fixture(const std::filesystem::path& root, int n,
                                                                 unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::vector<GraspRect>> all;
  for (int i = 0; i < n; ++i) {
    std::vector<GraspRect> rects;
    const double cr = 180 + 120 * u(rng), cc = 200 + 240 * u(rng);
    for (int k = 0; k < 3; ++k)
      rects.push_back(make_rect(cr + 20 * (k - 1), cc + 15 * (k - 1), -1.5 + 3 * u(rng), 50 + 30 * u(rng), 20 + 10 * u(rng)));
    const auto [bgr, depth] = object_images(480, 640, rects);
    char stem[32];
    std::snprintf(stem, sizeof stem, "pcd%04d", 100 + i);
    const auto dir = root / (i % 2 ? "02" : "01");
    std::filesystem::create_directories(dir);
    cv::imwrite((dir / (std::string(stem) + "r.png")).string(), bgr);
    cv::imwrite((dir / (std::string(stem) + "d.tiff")).string(), depth);
    write_text(dir / (std::string(stem) + "cpos.txt"), cornell_text(rects));
    all.push_back(rects);
  }
  return all;
}

// A Jacquard tree DIR/<object>/<view>_<object>_{RGB.png, perfect_depth.tiff, grasps.txt}, size x size.
inline void write_jacquard_fixture(const std::filesystem::path& root, int size = 512) {
  const std::string object = "obj";
  const auto dir = root / object;
  std::filesystem::create_directories(dir);
  const double x = size * 0.55, y = size * 0.45, theta = 30, w = size * 0.2, h = size * 0.06;
  Grasp g;
  g.center = {y, x};
  g.angle = -theta * M_PI / 180;
  g.length = w;
  g.width = h;
  const auto [bgr, depth] = object_images(size, size, {g.to_rect()});
  cv::imwrite((dir / ("0_" + object + "_RGB.png")).string(), bgr);
  cv::imwrite((dir / ("0_" + object + "_perfect_depth.tiff")).string(), depth);
  write_text(dir / ("0_" + object + "_grasps.txt"), std::to_string(x) + ";" + std::to_string(y) + ";" +
                                                        std::to_string(theta) + ";" + std::to_string(w) + ";" +
                                                        std::to_string(h) + "\n");
}

}  // namespace grasp::testing
