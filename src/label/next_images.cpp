// Uncertainty across views, appearance similarity and the greedy diverse ranking.
#include "label/next_images.h"

#include <algorithm>
#include <numeric>
#include <random>

#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "eval/rect_metric.h"

namespace grasp::label {

double view_disagreement(const std::vector<std::optional<GraspRect>>& best_per_view) {
  GRASP_CHECK(best_per_view.size() >= 2, "view_disagreement: expected at least 2 views, got ", best_per_view.size());
  double agreement = 0;
  int pairs = 0;
  for (size_t i = 0; i < best_per_view.size(); ++i)
    for (size_t j = i + 1; j < best_per_view.size(); ++j, ++pairs)
      if (best_per_view[i] && best_per_view[j]) agreement += eval::rect_iou(*best_per_view[i], *best_per_view[j]);
  return 1.0 - agreement / pairs;
}

cv::Mat appearance(const cv::Mat& rgb) {
  GRASP_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(), "appearance: expected an 8-bit 3-channel image");
  cv::Mat grey, small;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::resize(grey, small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  small.convertTo(small, CV_32F);
  small -= cv::mean(small)[0];
  const double norm = cv::norm(small);
  if (norm > 1e-6) small /= norm;
  else small.setTo(0);
  return small;
}

double similarity(const cv::Mat& a, const cv::Mat& b) {
  GRASP_CHECK(a.size() == b.size() && a.type() == CV_32FC1 && b.type() == CV_32FC1,
              "similarity: expected two appearances (32 x 24 float)");
  return std::clamp(a.dot(b), 0.0, 1.0);
}

std::vector<RankedImage> rank_next_images(const std::vector<Candidate>& candidates,
                                          const std::vector<Candidate>& labelled, size_t n, double diversity,
                                          unsigned seed) {
  GRASP_CHECK(diversity >= 0, "--diversity: expected a weight >= 0, got ", diversity);
  std::vector<size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);  // the tie order
  // Per candidate: its highest similarity so far, and to which image.
  std::vector<double> nearest(candidates.size(), 0.0);
  std::vector<std::string> nearest_id(candidates.size());
  const auto update = [&](const Candidate& chosen) {
    for (size_t i = 0; i < candidates.size(); ++i) {
      const double s = similarity(candidates[i].appearance, chosen.appearance);
      if (s > nearest[i]) {
        nearest[i] = s;
        nearest_id[i] = chosen.id;
      }
    }
  };
  for (const Candidate& l : labelled) update(l);
  std::vector<bool> taken(candidates.size(), false);
  std::vector<RankedImage> ranked;
  while (ranked.size() < std::min(n, candidates.size())) {
    size_t best = candidates.size();
    double best_score = 0;
    for (const size_t i : order) {
      if (taken[i]) continue;
      const double score = candidates[i].uncertainty - diversity * nearest[i];
      if (best == candidates.size() || score > best_score) {
        best = i;
        best_score = score;
      }
    }
    taken[best] = true;
    ranked.push_back({candidates[best].id, best_score, candidates[best].uncertainty, nearest[best], nearest_id[best]});
    update(candidates[best]);
  }
  return ranked;
}

}  // namespace grasp::label
