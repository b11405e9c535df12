// Seeded per-sample augmentation: which SampleTransform a sample gets, drawn reproducibly.
#pragma once
#include <cstdint>
#include <string>

#include "data/sample.h"

namespace YAML {
class Node;
}

namespace grasp::data {

// Maps 1:1 to a YAML `augment:` block (see augment_options_from_yaml). Default: no augmentation.
struct AugmentOptions {
  bool rotate90 = false;    // rotation uniform over {0, 90, 180, 270} degrees (the reference)
  double zoom_min = 1.0;    // zoom factor uniform in [zoom_min, zoom_max] (reference: 0.5, 1.0)
  double zoom_max = 1.0;
  double rotate_deg = 0;    // extra rotation uniform in [-rotate_deg, rotate_deg] degrees
  int translate_px = 0;     // crop shift uniform in [-translate_px, translate_px] per axis
  bool flip = false;        // horizontal flip with probability 1/2
  double brightness = 0;    // RGB offset uniform in [-brightness, brightness] (fraction of 255)
  double contrast = 0;      // RGB contrast factor uniform in [1 - contrast, 1 + contrast]
  double depth_ramp = 0;    // a plane added to the depth: slope uniform in [0, depth_ramp] metres per
                            // pixel in a uniform direction (camera tilt; a point cloud's offset origin)

  static AugmentOptions none() { return {}; }
  // The reference training augmentation: 90-degree rotations and zoom in [0.5, 1.0].
  static AugmentOptions reference();
  bool enabled() const;
  void validate() const;  // throws grasp::Error naming the bad field
};

// Every field of AugmentOptions under its YAML key, in file order: the one list that
// augment_options_from_yaml and the resolved config's writer share. O is AugmentOptions or
// const AugmentOptions; f(key, field) is called once per field.
template <typename O, typename F>
void for_each_augment_field(O& o, F&& f) {
  f("rotate90", o.rotate90);
  f("zoom_min", o.zoom_min);
  f("zoom_max", o.zoom_max);
  f("rotate_deg", o.rotate_deg);
  f("translate_px", o.translate_px);
  f("flip", o.flip);
  f("brightness", o.brightness);
  f("contrast", o.contrast);
  f("depth_ramp", o.depth_ramp);
}

// The transform for one draw. Every component is drawn from `seed` in a fixed order whether it is
// enabled or not, so enabling one option never changes the draws of the others.
SampleTransform draw_transform(const AugmentOptions& options, uint64_t seed);

// The seed of dataset image `index` in epoch `epoch` of a run seeded with `seed`; independent of
// batch size, order and threads.
uint64_t sample_seed(uint64_t seed, uint64_t epoch, size_t index);

// Parses an `augment:` block: either a preset name ("none" | "reference") or a map with keys
// preset, zoom ([min, max]) and those of for_each_augment_field (preset first, other keys
// override). Unknown keys throw grasp::Error.
AugmentOptions augment_options_from_yaml(const YAML::Node& node);

}  // namespace grasp::data
