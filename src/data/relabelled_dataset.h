// A dataset with some images' rectangles replaced (self-training's pseudo-labels): the same images,
// files and framing, other labels for the images given.
#pragma once
#include <map>
#include <memory>
#include <vector>

#include "data/dataset.h"

namespace grasp::data {

// `base`'s entries with rects(i) = replaced[i] for every i in `replaced` (each non-empty); the other
// images keep base's labels. Throws grasp::Error for an index out of range or an empty replacement.
std::unique_ptr<Dataset> relabelled(std::unique_ptr<Dataset> base, std::map<size_t, std::vector<GraspRect>> replaced);

}  // namespace grasp::data
