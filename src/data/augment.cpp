// Augmentation draws and the YAML mapping of their options.
#include "data/augment.h"

#include <cmath>
#include <type_traits>

#include <yaml-cpp/yaml.h>

#include "common/check.h"
#include "data/rng.h"

namespace grasp::data {

AugmentOptions AugmentOptions::reference() {
  AugmentOptions o;
  o.rotate90 = true;
  o.zoom_min = 0.5;
  o.zoom_max = 1.0;
  return o;
}

bool AugmentOptions::enabled() const {
  return rotate90 || zoom_min != 1.0 || zoom_max != 1.0 || rotate_deg != 0 || translate_px != 0 || flip ||
         brightness != 0 || contrast != 0 || depth_ramp != 0;
}

void AugmentOptions::validate() const {
  GRASP_CHECK(zoom_min > 0 && zoom_min <= zoom_max && zoom_max <= 1, "augment: expected 0 < zoom_min <= zoom_max <= 1, got ",
              zoom_min, " and ", zoom_max);
  GRASP_CHECK(rotate_deg >= 0 && rotate_deg <= 180, "augment: expected rotate_deg in [0, 180], got ", rotate_deg);
  GRASP_CHECK(translate_px >= 0, "augment: expected translate_px >= 0, got ", translate_px);
  GRASP_CHECK(brightness >= 0 && brightness <= 1, "augment: expected brightness in [0, 1], got ", brightness);
  GRASP_CHECK(contrast >= 0 && contrast < 1, "augment: expected contrast in [0, 1), got ", contrast);
  GRASP_CHECK(depth_ramp >= 0 && depth_ramp <= 0.01, "augment: expected depth_ramp in [0, 0.01] metres per pixel, got ",
              depth_ramp);
}

SampleTransform draw_transform(const AugmentOptions& o, uint64_t seed) {
  o.validate();
  Rng rng(seed);
  const int64_t quarter = rng.uniform_int(0, 3);
  const double zoom = rng.uniform(o.zoom_min, o.zoom_max);
  const double extra = rng.uniform(-1, 1);
  const int64_t dr = rng.uniform_int(-o.translate_px, o.translate_px);
  const int64_t dc = rng.uniform_int(-o.translate_px, o.translate_px);
  const bool flip = rng.bernoulli(0.5);
  const double brightness = rng.uniform(-1, 1);
  const double contrast = rng.uniform(-1, 1);
  const double ramp = rng.uniform(0, 1), ramp_direction = rng.uniform(-M_PI, M_PI);

  SampleTransform t;
  // The reference's choice from [0, pi/2, 2 pi/2, 3 pi/2], computed the same way.
  if (o.rotate90) t.rotation = quarter * M_PI / 2;
  if (o.rotate_deg > 0) t.rotation += extra * o.rotate_deg * M_PI / 180.0;
  t.zoom = o.zoom_min == o.zoom_max ? o.zoom_min : zoom;
  t.shift_r = static_cast<int>(dr);
  t.shift_c = static_cast<int>(dc);
  t.flip = o.flip && flip;
  t.brightness = brightness * o.brightness;
  t.contrast = 1 + contrast * o.contrast;
  t.depth_ramp_r = ramp * o.depth_ramp * std::sin(ramp_direction);
  t.depth_ramp_c = ramp * o.depth_ramp * std::cos(ramp_direction);
  return t;
}

uint64_t sample_seed(uint64_t seed, uint64_t epoch, size_t index) { return mix_seeds(seed, epoch, index); }

AugmentOptions augment_options_from_yaml(const YAML::Node& node) {
  auto preset = [](const std::string& name) {
    if (name == "none") return AugmentOptions::none();
    if (name == "reference") return AugmentOptions::reference();
    GRASP_FAIL("augment: expected preset none or reference, got \"", name, "\"");
  };
  if (!node || node.IsNull()) return AugmentOptions::none();
  if (node.IsScalar()) return preset(node.as<std::string>());
  GRASP_CHECK(node.IsMap(), "augment: expected a preset name or a map, got a sequence");
  GRASP_CHECK(!node["preset"] || node["preset"].IsScalar(), "augment: expected preset none or reference, got a list or mapping");
  AugmentOptions o = node["preset"] ? preset(node["preset"].as<std::string>()) : AugmentOptions::none();
  std::string known = "preset, zoom";
  for_each_augment_field(o, [&](const char* name, auto&) { known += std::string(", ") + name; });
  for (const auto& kv : node) {
    GRASP_CHECK(kv.first.IsScalar(), "augment: expected option names, got a list or mapping as a key");
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    bool matched = key == "preset";
    try {
      if (key == "zoom") {
        GRASP_CHECK(v.IsSequence() && v.size() == 2, "augment: expected zoom: [min, max], got ", YAML::Dump(v));
        o.zoom_min = v[0].as<double>();
        o.zoom_max = v[1].as<double>();
        matched = true;
      }
      for_each_augment_field(o, [&](const char* name, auto& field) {
        if (key != name) return;
        field = v.as<std::decay_t<decltype(field)>>();
        matched = true;
      });
    } catch (const YAML::Exception& e) {
      GRASP_FAIL("augment: ", key, ": expected a value of the right type, got ", YAML::Dump(v), " (", e.what(), ")");
    }
    GRASP_CHECK(matched, "augment: expected one of ", known, ", got \"", key, "\"");
  }
  o.validate();
  return o;
}

}  // namespace grasp::data
