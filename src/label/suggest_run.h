// `grasp suggest` on a folder: each unlabelled image through the model in each of its test-time views, its
// uncertainty, the diverse ranking, and the JSON it writes (which `grasp label --order` reads).
#pragma once
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "app/predict_plan.h"
#include "label/image_folder.h"
#include "label/next_images.h"
#include "label/test_time_views.h"
#include "nn/models/grasp_model.h"

namespace grasp::label {

// The image's rgb (CV_8UC3 RGB) and, for a model that reads depth, its depth (CV_32FC1 metres;
// grasp::Error naming the image when it has none); empty for an RGB-only model.
struct ImagePixels {
  cv::Mat rgb, depth_m;
};
ImagePixels read_pixels(const LabelImage& image, const nn::GraspModel& model);

// The model's strongest grasp in each view, in the original image's pixels; nullopt for a view where
// no peak passes the threshold.
std::vector<std::optional<GraspRect>> best_grasp_per_view(nn::GraspModel& model, const ImagePixels& pixels,
                                                          const app::FrameOptions& frame, const std::vector<View>& views);

// The views of the model in `checkpoint`: views_for its training augmentation (the resolved config in
// the checkpoint's metadata), or the reference's (quarter turns) for a file without one (an imported
// PyTorch model).
std::vector<View> views_of_checkpoint(const std::filesystem::path& checkpoint);

struct SuggestOptions {
  app::FrameOptions frame;  // how each view is read (grasp predict's flags; top-k is 1)
  std::vector<View> views = views_for(data::AugmentOptions::reference());
  size_t n = 10;
  double diversity = 1.0;   // the weight of the similarity term
  unsigned seed = 1;
};

struct SuggestResult {
  std::vector<RankedImage> ranked;
  size_t unlabelled = 0, labelled = 0;
};

// Ranks the folder's unlabelled images; `progress(done, total)` after each one (may be null).
SuggestResult suggest_next_images(nn::GraspModel& model, const ImageFolder& folder, const SuggestOptions& options,
                                  const std::function<void(size_t, size_t)>& progress = nullptr);

// {"views": [...], "diversity", "seed", "unlabelled", "labelled", "images": [{"rank", "id", "score",
// "uncertainty", "similarity", "similar_to"}, ...]}.
nlohmann::json to_json(const SuggestResult& result, const SuggestOptions& options);

// The ranked ids of such a file (grasp::Error naming the file when it is not one).
std::vector<RankedImage> read_suggestions(const std::filesystem::path& file);

}  // namespace grasp::label
