// `grasp data-info`: a dataset's images, rectangle counts and split sizes; optional timing and label sheets.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>

#include "cli/command.h"
#include "common/check.h"
#include "data/augment.h"
#include "data/cornell.h"
#include "data/image_io.h"
#include "data/jacquard.h"
#include "data/loader.h"
#include "data/open_dataset.h"
#include "data/split.h"
#include "eval/visualize.h"

namespace {

struct DataInfoArgs {
  std::string data, dataset = "cornell", depth = "perfect", split = "all", labels, write_split, vis;
  bool list = false;
  int time_samples = 0;
  int vis_per_sheet = 64, vis_side = 256;
};

std::unique_ptr<grasp::data::Dataset> open_dataset(const DataInfoArgs& a) {
  grasp::data::DatasetSpec spec;
  spec.root = a.data;
  spec.kind = a.dataset;
  spec.jacquard_depth = a.depth;
  spec.cache_bytes = 0;
  spec.load_negatives = !a.vis.empty();
  return grasp::data::open_dataset(spec);
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Times decoding (first touch) and sample building (cached, reference augmentation).
void report_timing(const grasp::data::Dataset& ds, int n) {
  using namespace grasp::data;
  const size_t count = std::min<size_t>(n, ds.size());
  auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < count; ++i) ds.images(i);
  const double decode_ms = ms_since(t0) / count;
  const AugmentOptions aug = AugmentOptions::reference();
  t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < count; ++i) make_sample(ds, i, draw_transform(aug, sample_seed(1, 0, i)));
  const double sample_ms = ms_since(t0) / count;
  t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < count; ++i) make_sample(ds, i);
  const double plain_ms = ms_since(t0) / count;
  std::printf("timing over %zu images: decode %.2f ms/image, sample %.2f ms (reference augmentation), %.2f ms (none)\n",
              count, decode_ms, sample_ms, plain_ms);
}

// Label sheets of every image: one panel each (eval::render_label_tile), up to vis_per_sheet per sheet;
// OUT itself when one sheet holds them all, else OUT_1.EXT, OUT_2.EXT, ...
void write_label_sheets(const grasp::data::Dataset& ds, const DataInfoArgs& a) {
  namespace fs = std::filesystem;
  using grasp::eval::render_label_tile;
  const auto* cornell = dynamic_cast<const grasp::data::CornellDataset*>(&ds);
  const size_t n = ds.size(), per = static_cast<size_t>(a.vis_per_sheet);
  const size_t sheets = (n + per - 1) / per;
  const int columns = std::min(8, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(std::min(n, per))))));
  const fs::path out(a.vis);
  for (size_t k = 0; k < sheets; ++k) {
    const size_t first = k * per, last = std::min(n, first + per);  // [first, last)
    std::vector<cv::Mat> tiles;
    const std::vector<grasp::GraspRect> none;
    for (size_t i = first; i < last; ++i) {
      tiles.push_back(render_label_tile(grasp::data::read_rgb_image(ds.entry(i).rgb), ds.rects(i),
                                        cornell ? cornell->negative_rects(i) : none, ds.id(i), a.vis_side));
    }
    const std::string range = last - first == 1 ? std::to_string(last) : grasp::str_cat(first + 1, "-", last);
    const std::string title = grasp::str_cat(ds.name(), " ", range, " of ", n,
                                             cornell ? ": green positive, red negative" : ": green positive",
                                             ", thick edges = jaws");
    const fs::path file = sheets == 1 ? out
                                      : out.parent_path() / grasp::str_cat(out.stem().string(), "_", k + 1,
                                                                           out.extension().string());
    grasp::eval::write_image(file, grasp::eval::render_sheet(tiles, columns, title));
    const std::string ids = last - first == 1 ? ds.id(first) : ds.id(first) + ".." + ds.id(last - 1);
    std::printf("wrote %s: %zu panel%s (%s)\n", file.string().c_str(), last - first, last - first == 1 ? "" : "s",
                ids.c_str());
  }
  if (sheets > 1)
    std::printf("vis: %zu images on %zu sheets of up to %zu panels (--vis-per-sheet)\n", n, sheets, per);
}

int run_data_info(const DataInfoArgs& a) {
  using namespace grasp::data;
  if (!a.vis.empty()) {  // checked before the images are read, not after the first sheet is drawn
    std::string ext = std::filesystem::path(a.vis).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    GRASP_CHECK(ext == ".png" || ext == ".jpg" || ext == ".jpeg", "--vis: expected a .png or .jpg file name, got '",
                a.vis, "'");
    GRASP_CHECK(a.vis_per_sheet >= 1, "--vis-per-sheet: expected at least 1, got ", a.vis_per_sheet);
    GRASP_CHECK(a.vis_side >= 16, "--vis-side: expected at least 16 (pixels), got ", a.vis_side);
  }
  std::fprintf(stderr, "data-info: opening %s dataset at %s\n", a.dataset.c_str(), a.data.c_str());
  const auto ds = open_dataset(a);
  const auto ids = ds->ids();
  const Split split = make_split(ids, a.split);
  std::vector<size_t> labelled;
  if (!a.labels.empty()) labelled = select_labelled(ids, split.train, a.labels);

  std::printf("dataset: %s\nroot: %s\nimages: %zu\n", ds->name().c_str(), ds->root().string().c_str(), ds->size());
  std::printf("positive rectangles: %zu", ds->total_rects());
  if (const auto* cornell = dynamic_cast<const CornellDataset*>(ds.get()))
    std::printf(" (%zu with NaN skipped)", cornell->skipped_rects());
  if (!ds->dropped_rects().empty())
    std::printf(" (%zu that cannot be a grasp dropped, first: %s)", ds->dropped_rects().size(),
                ds->dropped_rects().front().c_str());
  std::printf("\nsplit %s: train %zu, test %zu\n", split.spec.c_str(), split.train.size(), split.test.size());
  if (!a.labels.empty()) std::printf("labels %s: %zu labelled training images\n", a.labels.c_str(), labelled.size());
  if (a.list) {
    const std::set<size_t> train(split.train.begin(), split.train.end()), test(split.test.begin(), split.test.end());
    const std::set<size_t> lab(labelled.begin(), labelled.end());
    for (size_t i = 0; i < ds->size(); ++i) {
      std::string side = train.count(i) ? (test.count(i) ? "train+test" : "train") : (test.count(i) ? "test" : "-");
      if (lab.count(i)) side += " labelled";
      std::printf("%s %zu %s\n", ids[i].c_str(), ds->rects(i).size(), side.c_str());
    }
  }
  if (!a.write_split.empty()) {
    write_split_file(a.write_split, ids, split, a.labels.empty() ? nullptr : &labelled);
    std::fprintf(stderr, "data-info: wrote %s\n", a.write_split.c_str());
  }
  if (!a.vis.empty()) write_label_sheets(*ds, a);
  if (a.time_samples > 0) report_timing(*ds, a.time_samples);
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"data-info", "List a dataset's images, rectangle counts and split sizes; draw its labels (--vis)", [](CLI::App& sub) {
       auto a = std::make_shared<DataInfoArgs>();
       sub.add_option("--data", a->data, "Dataset root (Cornell: folders 01..10; Jacquard: object folders)")->required();
       sub.add_option("--dataset", a->dataset, "cornell | jacquard")->capture_default_str();
       sub.add_option("--depth", a->depth, "Jacquard depth: perfect | stereo")->capture_default_str();
       sub.add_option("--split", a->split, "all | seq:F | shuffle:F:SEED | fold:K/N[:SEED] | ids:FILE")
           ->capture_default_str();
       sub.add_option("--labels", a->labels, "Labelled training images: all | seq:F | shuffle:F:SEED | train:F:SEED | ids:FILE");
       sub.add_option("--write-split", a->write_split, "Write the chosen ids (train/test/labelled lines) to this file");
       sub.add_flag("--list", a->list, "One line per image: id, rectangles, split side");
       sub.add_option("--time", a->time_samples, "Time decoding and sample building over the first N images");
       sub.add_option("--vis", a->vis,
                      "Draw every image's labels into a sheet (.png/.jpg): one panel per image, its id below; more "
                      "images than --vis-per-sheet: OUT_1.png, OUT_2.png, ...");
       sub.add_option("--vis-per-sheet", a->vis_per_sheet, "Panels per --vis sheet (up to 8 columns)")->capture_default_str();
       sub.add_option("--vis-side", a->vis_side, "Longer side of a --vis panel's image, in pixels")->capture_default_str();
       return [a] { return run_data_info(*a); };
     }});

}  // namespace
