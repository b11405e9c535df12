// Cornell-layout files (r.png, d.tiff, cpos.txt, cneg.txt) for synthetic samples, and previews.
#include "data/synth_writer.h"

#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace grasp::data {

std::string format_cornell_rects(const std::vector<GraspRect>& rects) {
  std::string text;
  char line[64];
  for (const auto& rect : rects)
    for (const auto& p : rect.pts) {
      std::snprintf(line, sizeof line, "%.2f %.2f\n", p.c, p.r);
      text += line;
    }
  return text;
}

void write_cornell_sample(const std::filesystem::path& dir, int id, const SynthSample& sample) {
  GRASP_CHECK(id >= 0 && id <= 9999, "write_cornell_sample: expected an id in [0, 9999], got ", id);
  std::filesystem::create_directories(dir);
  char stem[16];
  std::snprintf(stem, sizeof stem, "pcd%04d", id);
  const std::string base = (dir / stem).string();
  GRASP_RUNTIME_CHECK(cv::imwrite(base + "r.png", sample.render.bgr), "synth: cannot write ", base, "r.png");
  GRASP_RUNTIME_CHECK(cv::imwrite(base + "d.tiff", sample.render.depth), "synth: cannot write ", base, "d.tiff");
  for (const auto& [suffix, rects] : {std::pair{"cpos.txt", &sample.positive}, std::pair{"cneg.txt", &sample.negative}}) {
    std::ofstream out(base + suffix);
    GRASP_RUNTIME_CHECK(out, "synth: cannot write ", base, suffix);
    out << format_cornell_rects(*rects);
  }
}

cv::Mat draw_grasp_preview(const cv::Mat& bgr, const std::vector<GraspRect>& positive,
                           const std::vector<GraspRect>& negative) {
  cv::Mat out = bgr.clone();
  auto pt = [](const PointRC& p) { return cv::Point(static_cast<int>(std::lround(p.c)), static_cast<int>(std::lround(p.r))); };
  for (const auto& r : negative)
    for (int k = 0; k < 4; ++k) cv::line(out, pt(r.pts[k]), pt(r.pts[(k + 1) % 4]), {0, 0, 255}, 1, cv::LINE_AA);
  for (const auto& r : positive) {
    for (int k = 0; k < 4; ++k) {
      const cv::Scalar colour = k % 2 == 0 ? cv::Scalar(0, 200, 0) : cv::Scalar(255, 80, 0);
      cv::line(out, pt(r.pts[k]), pt(r.pts[(k + 1) % 4]), colour, 1, cv::LINE_AA);
    }
  }
  return out;
}

}  // namespace grasp::data
