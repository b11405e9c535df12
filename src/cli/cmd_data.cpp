// `grasp data-info`: a dataset's images, rectangle counts and split sizes; optional timing.
#include <chrono>
#include <cstdio>
#include <memory>
#include <set>

#include "cli/command.h"
#include "common/check.h"
#include "data/augment.h"
#include "data/cornell.h"
#include "data/open_dataset.h"
#include "data/jacquard.h"
#include "data/loader.h"
#include "data/split.h"

namespace {

struct DataInfoArgs {
  std::string data, dataset = "cornell", depth = "perfect", split = "all", labels, write_split;
  bool list = false;
  int time_samples = 0;
};

std::unique_ptr<grasp::data::Dataset> open_dataset(const DataInfoArgs& a) {
  grasp::data::DatasetSpec spec;
  spec.root = a.data;
  spec.kind = a.dataset;
  spec.jacquard_depth = a.depth;
  spec.cache_bytes = 0;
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

int run_data_info(const DataInfoArgs& a) {
  using namespace grasp::data;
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
  if (a.time_samples > 0) report_timing(*ds, a.time_samples);
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"data-info", "List a dataset's images, rectangle counts and split sizes", [](CLI::App& sub) {
       auto a = std::make_shared<DataInfoArgs>();
       sub.add_option("--data", a->data, "Dataset root (Cornell: folders 01..10; Jacquard: object folders)")->required();
       sub.add_option("--dataset", a->dataset, "cornell | jacquard")->capture_default_str();
       sub.add_option("--depth", a->depth, "Jacquard depth: perfect | stereo")->capture_default_str();
       sub.add_option("--split", a->split, "all | seq:F | shuffle:F:SEED | fold:K/N[:SEED] | ids:FILE")
           ->capture_default_str();
       sub.add_option("--labels", a->labels, "Labelled training images: all | F | seq:F | shuffle:F:SEED | ids:FILE");
       sub.add_option("--write-split", a->write_split, "Write the chosen ids (train/test/labelled lines) to this file");
       sub.add_flag("--list", a->list, "One line per image: id, rectangles, split side");
       sub.add_option("--time", a->time_samples, "Time decoding and sample building over the first N images");
       return [a] { return run_data_info(*a); };
     }});

}  // namespace
