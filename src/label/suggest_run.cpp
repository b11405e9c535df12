// Running the uncertainty of every unlabelled image and ranking them.
#include "label/suggest_run.h"

#include <fstream>

#include <yaml-cpp/yaml.h>

#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "data/image_io.h"
#include "label/test_time_views.h"

namespace grasp::label {

ImagePixels read_pixels(const LabelImage& image, const nn::GraspModel& model) {
  ImagePixels p;
  p.rgb = data::read_rgb_image(image.rgb);
  if (model.config.input_channels != 3) {
    GRASP_CHECK(!image.depth.empty(), image.id, ": model '", model.config.arch, "' reads depth, but there is no ",
                image.rgb.filename().string().substr(0, 7), "d.tiff beside ", image.rgb.string());
    p.depth_m = data::read_depth_image(image.depth);
  }
  return p;
}

std::vector<std::optional<GraspRect>> best_grasp_per_view(nn::GraspModel& model, const ImagePixels& pixels,
                                                          const app::FrameOptions& frame, const std::vector<View>& views) {
  app::FrameOptions one = frame;
  one.eval.detect.peaks.num_peaks = 1;
  std::vector<std::optional<GraspRect>> best;
  for (const View& view : views) {
    app::Frame f;
    f.rgb = apply_view(pixels.rgb, view);
    if (!pixels.depth_m.empty()) f.depth_m = apply_view(pixels.depth_m, view);
    const app::FrameResult r = app::predict_and_plan(model, f, one);
    if (r.predict.grasps.empty()) best.push_back(std::nullopt);
    else best.push_back(to_original(r.predict.grasps.front().to_rect(), view, pixels.rgb.size()));
  }
  return best;
}

std::vector<View> views_of_checkpoint(const std::filesystem::path& checkpoint) {
  const auto meta = nn::read_checkpoint_meta(read_safetensors(checkpoint));
  if (!meta || meta->config_yaml.empty()) return views_for(data::AugmentOptions::reference());
  const YAML::Node config = YAML::Load(meta->config_yaml);
  return views_for(config["augment"] ? data::augment_options_from_yaml(config["augment"]) : data::AugmentOptions::none());
}

SuggestResult suggest_next_images(nn::GraspModel& model, const ImageFolder& folder, const SuggestOptions& options,
                                  const std::function<void(size_t, size_t)>& progress) {
  std::vector<const LabelImage*> unlabelled;
  std::vector<Candidate> labelled;
  for (const LabelImage& image : folder.images()) {
    if (ImageFolder::labelled(image)) labelled.push_back({image.id, 0.0, appearance(data::read_rgb_image(image.rgb))});
    else unlabelled.push_back(&image);
  }
  GRASP_CHECK(!unlabelled.empty(), "--data: every one of the ", folder.images().size(), " images of ",
              folder.root().string(), " is labelled; there is nothing to suggest");
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < unlabelled.size(); ++i) {
    const ImagePixels pixels = read_pixels(*unlabelled[i], model);
    candidates.push_back({unlabelled[i]->id, view_disagreement(best_grasp_per_view(model, pixels, options.frame, options.views)),
                          appearance(pixels.rgb)});
    if (progress) progress(i + 1, unlabelled.size());
  }
  SuggestResult result;
  result.ranked = rank_next_images(candidates, labelled, options.n, options.diversity, options.seed);
  result.unlabelled = unlabelled.size();
  result.labelled = labelled.size();
  return result;
}

nlohmann::json to_json(const SuggestResult& result, const SuggestOptions& options) {
  nlohmann::json views = nlohmann::json::array();
  for (const View& v : options.views) views.push_back(to_string(v));
  nlohmann::json images = nlohmann::json::array();
  for (size_t k = 0; k < result.ranked.size(); ++k) {
    const RankedImage& r = result.ranked[k];
    images.push_back({{"rank", k + 1},
                      {"id", r.id},
                      {"score", r.score},
                      {"uncertainty", r.uncertainty},
                      {"similarity", r.similarity},
                      {"similar_to", r.similar_to}});
  }
  return {{"views", views},         {"diversity", options.diversity}, {"seed", options.seed},
          {"unlabelled", result.unlabelled}, {"labelled", result.labelled}, {"images", images}};
}

std::vector<RankedImage> read_suggestions(const std::filesystem::path& file) {
  std::ifstream in(file);
  GRASP_CHECK(in.good(), "--order: expected the JSON file grasp suggest --json wrote, got '", file.string(),
              "' (cannot open it)");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  GRASP_CHECK(!j.is_discarded() && j.is_object() && j.contains("images") && j["images"].is_array(), "--order: ",
              file.string(), ": expected grasp suggest's JSON {\"images\": [...]}, got something else");
  std::vector<RankedImage> ranked;
  for (const nlohmann::json& e : j["images"]) {
    GRASP_CHECK(e.is_object() && e.contains("id") && e["id"].is_string() && e.contains("score") && e["score"].is_number(),
                "--order: ", file.string(), ": expected {\"id\": \"...\", \"score\": number} entries, got ",
                e.dump().substr(0, 80));
    RankedImage r;
    r.id = e["id"].get<std::string>();
    r.score = e["score"].get<double>();
    r.uncertainty = e.value("uncertainty", 0.0);
    ranked.push_back(r);
  }
  return ranked;
}

}  // namespace grasp::label
