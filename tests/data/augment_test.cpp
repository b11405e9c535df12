// Augmentation: seeded determinism, option mapping, and rectangles that follow every transform.
#include "data/augment.h"

#include <gtest/gtest.h>

#include <set>

#include <yaml-cpp/yaml.h>

#include "common/check.h"
#include "data/cornell.h"
#include "data/jacquard.h"
#include "fixture_dataset.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;

namespace {

constexpr size_t kPlane = 224 * 224;

// Fraction of positive target pixels that lie on the (bright, raised) synthetic object.
double pos_on_object(const Sample& s) {
  const float background = *std::min_element(s.input.begin(), s.input.begin() + kPlane);
  size_t pos = 0, on = 0;
  for (size_t i = 0; i < kPlane; ++i) {
    if (s.target[i] < 0.5f) continue;
    ++pos;
    const int r = static_cast<int>(i / 224), c = static_cast<int>(i % 224);
    on += s.rgb.at<cv::Vec3b>(r, c)[0] > 128 && s.input[i] > background + 0.15f;  // white and raised
  }
  return pos ? static_cast<double>(on) / pos : 0.0;
}

AugmentOptions everything() {
  AugmentOptions o = AugmentOptions::reference();
  o.rotate_deg = 40;
  o.translate_px = 25;
  o.flip = true;
  o.brightness = 0.1;
  o.contrast = 0.2;
  return o;
}

}  // namespace

TEST(Augment, DrawsAreDeterministicPerSeed) {
  const AugmentOptions o = everything();
  EXPECT_EQ(draw_transform(o, 42), draw_transform(o, 42));
  EXPECT_FALSE(draw_transform(o, 42) == draw_transform(o, 43));
  EXPECT_EQ(sample_seed(1, 2, 3), sample_seed(1, 2, 3));
  EXPECT_NE(sample_seed(1, 2, 3), sample_seed(1, 3, 2));
  EXPECT_EQ(draw_transform(AugmentOptions::none(), 5), SampleTransform{});
}

TEST(Augment, ReferenceDrawsQuarterTurnsAndZoomInHalfToOne) {
  std::set<double> rotations;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    const SampleTransform t = draw_transform(AugmentOptions::reference(), seed);
    rotations.insert(t.rotation);
    EXPECT_GE(t.zoom, 0.5);
    EXPECT_LE(t.zoom, 1.0);
    EXPECT_EQ(t.shift_r, 0);
    EXPECT_FALSE(t.flip);
    EXPECT_EQ(t.contrast, 1.0);
  }
  EXPECT_EQ(rotations, (std::set<double>{0, M_PI / 2, 2 * M_PI / 2, 3 * M_PI / 2}));
}

TEST(Augment, EnablingAnOptionLeavesTheOtherDrawsUnchanged) {
  AugmentOptions a = AugmentOptions::reference(), b = a;
  b.flip = true;
  b.translate_px = 10;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    EXPECT_EQ(draw_transform(a, seed).rotation, draw_transform(b, seed).rotation);
    EXPECT_EQ(draw_transform(a, seed).zoom, draw_transform(b, seed).zoom);
  }
}

TEST(Augment, YamlBlockMapsOneToOne) {
  EXPECT_TRUE(augment_options_from_yaml(YAML::Load("reference")).rotate90);
  const AugmentOptions o = augment_options_from_yaml(
      YAML::Load("{preset: reference, zoom: [0.6, 0.9], rotate_deg: 15, translate_px: 8, flip: true, brightness: 0.1, "
                 "contrast: 0.2}"));
  EXPECT_TRUE(o.rotate90);
  EXPECT_EQ(o.zoom_min, 0.6);
  EXPECT_EQ(o.zoom_max, 0.9);
  EXPECT_EQ(o.rotate_deg, 15);
  EXPECT_EQ(o.translate_px, 8);
  EXPECT_TRUE(o.flip);
  EXPECT_EQ(o.brightness, 0.1);
  EXPECT_EQ(o.contrast, 0.2);
  EXPECT_FALSE(augment_options_from_yaml(YAML::Node()).enabled());
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("{rotation: 90}")), Error);
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("{zoom: [0.2, 1.5]}")), Error);
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("{flip: maybe}")), Error);
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("heavy")), Error);
}

TEST(Augment, RectanglesFollowEveryTransformOnSyntheticCornell) {
  grasp::testing::Scratch tmp("follow");
  grasp::testing::write_cornell_fixture(tmp.path(), 6);
  const CornellDataset ds(tmp.path());
  const AugmentOptions o = everything();
  for (size_t i = 0; i < ds.size(); ++i) {
    for (uint64_t e = 0; e < 6; ++e) {
      const SampleTransform t = draw_transform(o, sample_seed(9, e, i));
      const Sample s = make_sample(ds, i, t);
      EXPECT_GE(pos_on_object(s), 0.97) << s.id << " rotation " << t.rotation << " zoom " << t.zoom << " shift "
                                        << t.shift_r << "," << t.shift_c << " flip " << t.flip;
    }
  }
}

TEST(Augment, RectanglesFollowEveryTransformOnSyntheticJacquard) {
  grasp::testing::Scratch tmp("followj");
  grasp::testing::write_jacquard_fixture(tmp.path());
  const JacquardDataset ds(tmp.path());
  AugmentOptions o = everything();
  for (uint64_t e = 0; e < 12; ++e) {
    const SampleTransform t = draw_transform(o, sample_seed(3, e, 0));
    const Sample s = make_sample(ds, 0, t);
    EXPECT_GE(pos_on_object(s), 0.97) << "rotation " << t.rotation << " zoom " << t.zoom << " flip " << t.flip;
  }
}

TEST(Augment, QuarterTurnRotatesImageAndTargetsAboutTheGraspCentre) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  for (size_t index : {0u, 17u, 40u}) {
    const Sample plain = make_sample(ds, index);
    SampleTransform t;
    t.rotation = M_PI / 2;
    const Sample rot = make_sample(ds, index, t);
    const double cy = plain.rotation_center.r, cx = plain.rotation_center.c;
    size_t valid = 0, grasp_pixels = 0, differ = 0, differ_inside = 0;
    // True when the plain quality map is not constant in the 3 x 3 neighbourhood of (r, c).
    auto on_edge = [&](int r, int c) {
      const float v = plain.target[r * 224 + c];
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = std::clamp(r + dr, 0, 223), cc = std::clamp(c + dc, 0, 223);
          if (plain.target[rr * 224 + cc] != v) return true;
        }
      return false;
    };
    double diff_min = 1e9, diff_max = -1e9;
    for (int r = 0; r < 224; ++r)
      for (int c = 0; c < 224; ++c) {
        // Rotated pixel (y, x) samples source (cy + (x - cx), cx - (y - cy)) for +90 degrees.
        const double y = r + rot.crop_top, x = c + rot.crop_left;
        const int pr = static_cast<int>(cy + (x - cx)) - plain.crop_top;
        const int pc = static_cast<int>(cx - (y - cy)) - plain.crop_left;
        if (pr < 0 || pr >= 224 || pc < 0 || pc >= 224) continue;
        ++valid;
        const float a = rot.input[r * 224 + c], b = plain.input[pr * 224 + pc];
        if (std::abs(a) < 0.99f && std::abs(b) < 0.99f) {
          diff_min = std::min(diff_min, double(a - b));
          diff_max = std::max(diff_max, double(a - b));
        }
        // RGB is rotated exactly up to the reference's uint8 truncation of float noise (1 level).
        for (int k = 0; k < 3; ++k)
          ASSERT_LE(std::abs(rot.rgb.at<cv::Vec3b>(r, c)[k] - plain.rgb.at<cv::Vec3b>(pr, pc)[k]), 1) << r << "," << c;
        grasp_pixels += plain.target[pr * 224 + pc] > 0;
        if (rot.target[r * 224 + c] != plain.target[pr * 224 + pc]) {
          ++differ;
          differ_inside += !on_edge(pr, pc);
        }
      }
    ASSERT_GT(valid, 224u * 150);
    EXPECT_LT(diff_max - diff_min, 1e-5) << "depth differs by more than the crop-mean offset";
    // The quality map turns with the image: equal everywhere but on rectangle edges, where the
    // grasp centre's fractional part moves a pixel centre across the rasterised edge (measured:
    // 42 pixels on pcd0100, 148 on pcd0117, 37 on pcd0140, all on edges).
    std::printf("%s: quality differs on %zu pixels (%zu grasp pixels), %zu of them off an edge\n", ds.id(index).c_str(),
                differ, grasp_pixels, differ_inside);
    EXPECT_GT(grasp_pixels, 500u) << ds.id(index);
    EXPECT_EQ(differ_inside, 0u) << ds.id(index) << ": a quality pixel inside a region or the background moved";
    EXPECT_LT(differ, grasp_pixels / 10) << ds.id(index);
  }
}

TEST(Augment, FlipMirrorsInputsAndTargets) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  SampleTransform t;
  t.flip = true;
  const Sample plain = make_sample(ds, 5), flip = make_sample(ds, 5, t);
  for (int ch = 0; ch < 4; ++ch)
    for (int r = 0; r < 224; ++r)
      for (int c = 0; c < 224; ++c) {
        const size_t a = ch * kPlane + r * 224 + c, b = ch * kPlane + r * 224 + (223 - c);
        ASSERT_EQ(flip.input[a], plain.input[b]);
        const float want = ch == 2 ? -plain.target[b] : plain.target[b];
        ASSERT_NEAR(flip.target[a], want, 1e-6) << "channel " << ch << " at " << r << "," << c;
      }
}

TEST(Augment, PhotometricJitterTouchesOnlyRgb) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  SampleTransform t;
  t.contrast = 1.3;
  t.brightness = 0.05;
  const Sample plain = make_sample(ds, 2), jit = make_sample(ds, 2, t);
  EXPECT_TRUE(std::equal(plain.input.begin(), plain.input.begin() + kPlane, jit.input.begin()));
  EXPECT_EQ(plain.target, jit.target);
  double var_plain = 0, var_jit = 0;
  for (size_t i = kPlane; i < 4 * kPlane; ++i) var_plain += plain.input[i] * plain.input[i], var_jit += jit.input[i] * jit.input[i];
  EXPECT_GT(var_jit, var_plain * 1.3);
}

// The depth ramp adds a plane to the depth only: the input's depth channel moves by the plane (its
// mean removed, as the framing's), RGB and targets stay; the drawn slopes stay within the bound in
// every direction, and the other draws are those without it.
TEST(Augment, DepthRampAddsAPlaneToTheDepthOnly) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  SampleTransform t;
  t.depth_ramp_r = 0.001;   // 1 mm a row
  t.depth_ramp_c = -0.0005;
  const Sample plain = make_sample(ds, 2), ramp = make_sample(ds, 2, t);
  EXPECT_TRUE(std::equal(plain.input.begin() + kPlane, plain.input.end(), ramp.input.begin() + kPlane));
  EXPECT_EQ(plain.target, ramp.target);
  // input difference = plane minus its mean over the crop (no clipping at these values), on pixels
  // with depth: the difference of two pixels 100 rows apart is 0.1 m, 100 columns apart -0.05 m.
  auto diff = [&](int r, int c) { return ramp.input[r * 224 + c] - plain.input[r * 224 + c]; };
  EXPECT_NEAR(diff(150, 112) - diff(50, 112), 0.1, 1e-4);
  EXPECT_NEAR(diff(112, 150) - diff(112, 50), -0.05, 1e-4);
  EXPECT_NEAR(diff(112, 112), 0.0, 2e-3);  // the plane is zero at the centre, the mean nearly so

  AugmentOptions o = everything(), off = o;
  o.depth_ramp = 0.002;
  double largest = 0;
  std::set<int> quadrants;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const SampleTransform a = draw_transform(o, seed);
    SampleTransform b = draw_transform(off, seed);
    const double slope = std::hypot(a.depth_ramp_r, a.depth_ramp_c);
    EXPECT_LE(slope, 0.002 + 1e-12);
    largest = std::max(largest, slope);
    quadrants.insert((a.depth_ramp_r > 0) * 2 + (a.depth_ramp_c > 0));
    EXPECT_EQ(b.depth_ramp_r, 0.0);
    b.depth_ramp_r = a.depth_ramp_r, b.depth_ramp_c = a.depth_ramp_c;
    EXPECT_EQ(a, b) << "seed " << seed;
  }
  EXPECT_GT(largest, 0.0019);
  EXPECT_EQ(quadrants.size(), 4u);
  EXPECT_EQ(augment_options_from_yaml(YAML::Load("{depth_ramp: 0.003}")).depth_ramp, 0.003);
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("{depth_ramp: 0.5}")), Error);
  EXPECT_THROW(augment_options_from_yaml(YAML::Load("{depth_ramp: -0.001}")), Error);
}
