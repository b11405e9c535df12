// Cornell-layout files (r.png, d.tiff, cpos.txt, cneg.txt) for synthetic samples.
#include "data/synth_writer.h"

#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "common/check.h"

namespace grasp::data {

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

}  // namespace grasp::data
