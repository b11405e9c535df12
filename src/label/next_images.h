// Which unlabelled images to label next (`grasp suggest`): the model's uncertainty on each image, as
// the disagreement of its best grasp across the test-time views, and a greedy ranking that trades it
// against similarity to what is already labelled or chosen, so near-duplicates are not all picked.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"

namespace grasp::label {

// 1 - the mean, over every pair of views, of the angle-gated IoU (eval::rect_iou: 0 beyond 30 degrees)
// of the two views' best grasps (in original-image pixels): 0 when every view gives the same grasp, near
// 1 when it flips between grasps. A view with no grasp (nullopt) agrees with none. [0, 1]; needs >= 2 views.
double view_disagreement(const std::vector<std::optional<GraspRect>>& best_per_view);

// What the diversity term compares: the image as a 32 x 24 grey thumbnail, mean removed, unit length
// (CV_32FC1 [24, 32]); of an all-flat image, all zeros. `rgb`: CV_8UC3.
cv::Mat appearance(const cv::Mat& rgb);

// Cosine similarity of two appearances, clamped to [0, 1] (1: the same picture up to brightness).
double similarity(const cv::Mat& a, const cv::Mat& b);

struct Candidate {
  std::string id;
  double uncertainty = 0;  // view_disagreement
  cv::Mat appearance;      // appearance()
};

struct RankedImage {
  std::string id;
  double score = 0;        // uncertainty - diversity * similarity, when it was chosen
  double uncertainty = 0;
  double similarity = 0;   // to the most similar labelled or earlier-chosen image (0 when none)
  std::string similar_to;  // that image's id ("" when none)
};

// Picks `n` candidates greedily: each time the one with the highest uncertainty - diversity * (its
// highest similarity to a labelled image or to one chosen before). Ties go by a shuffle of the
// candidates seeded with `seed` (deterministic for a seed). Returns them in the order chosen.
std::vector<RankedImage> rank_next_images(const std::vector<Candidate>& candidates,
                                          const std::vector<Candidate>& labelled, size_t n, double diversity,
                                          unsigned seed);

}  // namespace grasp::label
