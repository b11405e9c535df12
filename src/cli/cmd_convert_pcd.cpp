// `grasp convert-pcd DIR`: Cornell point clouds pcdNNNN.txt -> filled float32 depth pcdNNNNd.tiff.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "cli/command.h"
#include "common/check.h"
#include "common/image_header.h"
#include "data/depth_fill.h"
#include "data/pcd_depth.h"

namespace {

struct Args {
  std::string dir;
  std::string filler = "inpaint";
  bool overwrite = false;
};

int run(const Args& a) {
  namespace fs = std::filesystem;
  const grasp::data::DepthFiller filler = grasp::data::parse_depth_filler(a.filler);
  const auto files = grasp::data::find_pcd_files(a.dir);
  GRASP_CHECK(!files.empty(), "convert-pcd: no point clouds (*/pcd*[0-9].txt or pcd*[0-9].txt) in ", a.dir);
  int written = 0, skipped = 0;
  for (size_t k = 0; k < files.size(); ++k) {
    const fs::path out = grasp::data::pcd_sibling(files[k], "d.tiff");
    if (fs::exists(out) && !a.overwrite) {
      std::fprintf(stderr, "[%zu/%zu] %s exists, skipped (use --overwrite)\n", k + 1, files.size(), out.c_str());
      ++skipped;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat raw = grasp::data::pcd_to_depth(grasp::data::read_pcd(files[k]));  // [480, 640] metres
    const double missing = cv::countNonZero(grasp::data::missing_depth_mask(raw)) / double(raw.total());
    cv::Mat guide;
    if (filler == grasp::data::DepthFiller::kColorization) {
      const fs::path rgb = grasp::data::pcd_sibling(files[k], "r.png");
      grasp::check_image_size_before_decoding(rgb);
      guide = cv::imread(rgb.string(), cv::IMREAD_COLOR);
      GRASP_CHECK(!guide.empty(), "convert-pcd: the colorization filler needs the RGB image ", rgb.string(),
                  ", cannot read it");
    }
    const cv::Mat depth = grasp::data::fill_depth(raw, guide, filler);
    GRASP_RUNTIME_CHECK(cv::imwrite(out.string(), depth), "convert-pcd: cannot write ", out.string());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "[%zu/%zu] %s: %.1f %% missing, %s fill, %.2f s\n", k + 1, files.size(), out.c_str(),
                 100 * missing, a.filler.c_str(), seconds);
    ++written;
  }
  std::printf("convert-pcd: %d depth images written, %d skipped (%s filler)\n", written, skipped, a.filler.c_str());
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"convert-pcd", "Convert Cornell point clouds (pcdNNNN.txt) to filled depth images (pcdNNNNd.tiff)",
     [](CLI::App& sub) {
       auto a = std::make_shared<Args>();
       sub.add_option("DIR", a->dir, "Cornell root (DIR/*/pcd*.txt) or one folder (DIR/pcd*.txt)")->required();
       sub.add_option("--filler", a->filler, "Missing-pixel filler: inpaint (reference) | colorization (RGB-guided)");
       sub.add_flag("--overwrite", a->overwrite, "Replace existing pcdNNNNd.tiff files");
       return [a] { return run(*a); };
     }});

}  // namespace
