// grasp suggest's parts on given inputs: the test-time views (from a training augmentation) and their way back, the disagreement of
// the best grasp across views (stable < flipping), and the greedy ranking (uncertain first, duplicates
// spread by the diversity term, deterministic for a seed).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "label/next_images.h"
#include "label/suggest_run.h"
#include "label/test_time_views.h"

#include <filesystem>
namespace fs = std::filesystem;

using namespace grasp;
using namespace grasp::label;

namespace {

GraspRect rect_at(double r, double c, double angle, double opening = 60, double jaw = 20) {
  Grasp g;
  g.center = {r, c};
  g.angle = angle;
  g.length = opening;
  g.width = jaw;
  return g.to_rect();
}

// A picture of its own: a bright disc at (r, c) of radius `radius` on a dark 640 x 480 background.
cv::Mat picture(int r, int c, int radius) {
  cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(20, 20, 20));
  cv::circle(rgb, cv::Point(c, r), radius, cv::Scalar(230, 230, 230), cv::FILLED);
  return rgb;
}

}  // namespace

TEST(TestTimeViews, APointOfEachViewMapsBackToTheOriginalPixel) {
  const cv::Size size(640, 480);
  cv::Mat image(size, CV_8UC1, cv::Scalar(0));
  const PointRC marked{101, 457};
  image.at<uchar>(101, 457) = 255;
  std::vector<View> views = views_for(data::AugmentOptions::reference());  // the quarter turns
  for (const View& v : views_for(data::AugmentOptions{false, 1, 1, 15, 0, true, 0, 0})) views.push_back(v);  // mirror, tilts
  views.push_back({true, 1, -7});  // all three at once
  ASSERT_EQ(views.size(), 4u + 4u + 1u);
  for (const View& view : views) {
    const cv::Mat seen = apply_view(image, view);
    cv::Point where;
    cv::minMaxLoc(seen, nullptr, nullptr, nullptr, &where);
    const PointRC back = to_original(PointRC{double(where.y), double(where.x)}, view, size);
    const double tol = view.tilt_deg != 0 ? 1.0 : 0.0;  // a tilt moves the marked pixel to the nearest one
    EXPECT_NEAR(back.r, marked.r, tol) << to_string(view);
    EXPECT_NEAR(back.c, marked.c, tol) << to_string(view);
    if (view.quarter_turns % 2) EXPECT_EQ(seen.size(), cv::Size(480, 640));
    else EXPECT_EQ(seen.size(), size);
  }
}

TEST(TestTimeViews, ARectangleTurnedWithTheImageComesBackWithItsAngle) {
  const cv::Size size(640, 480);
  const GraspRect r = rect_at(200, 300, 0.4);
  // The same rectangle as a view sees it: each corner moved the way the view moves pixels.
  const GraspRect in90 = [&] {
    GraspRect v;
    for (int k = 0; k < 4; ++k) v.pts[k] = {r.pts[k].c, size.height - 1 - r.pts[k].r};  // clockwise turn
    return v;
  }();
  const GraspRect back = to_original(in90, View{false, 1, 0}, size);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(back.pts[k].r, r.pts[k].r, 1e-9);
    EXPECT_NEAR(back.pts[k].c, r.pts[k].c, 1e-9);
  }
  EXPECT_NEAR(back.angle(), r.angle(), 1e-9);
}

TEST(ViewDisagreement, AStableBestGraspScoresZeroAndAFlippingOneScoresHigh) {
  const GraspRect a = rect_at(200, 300, 0.1), b = rect_at(260, 380, 1.4);
  EXPECT_NEAR(view_disagreement({a, a, a, a}), 0.0, 1e-12);
  const double flipping = view_disagreement({a, b, a, b});
  EXPECT_GT(flipping, 0.6);  // 4 of 6 view pairs disagree completely
  // Slightly moved in one view: a little uncertain, far less than flipping.
  const double jitter = view_disagreement({a, a, a, rect_at(203, 302, 0.12)});
  EXPECT_GT(jitter, 0.0);
  EXPECT_LT(jitter, 0.3);
  // A view that finds nothing agrees with no view.
  EXPECT_NEAR(view_disagreement({a, a, std::nullopt, std::nullopt}), 1.0 - 1.0 / 6, 1e-12);
  EXPECT_THROW(view_disagreement({a}), Error);
}

TEST(RankNextImages, TheImageWhoseBestGraspFlipsRanksAboveTheStableOne) {
  const GraspRect a = rect_at(200, 300, 0.1), b = rect_at(260, 380, 1.4);
  const std::vector<Candidate> candidates = {
      {"01/pcd0100", view_disagreement({a, a, a, a}), appearance(picture(100, 100, 40))},
      {"01/pcd0101", view_disagreement({a, b, a, b}), appearance(picture(300, 500, 60))},
  };
  const auto ranked = rank_next_images(candidates, {}, 2, 1.0, 1);
  ASSERT_EQ(ranked.size(), 2u);
  EXPECT_EQ(ranked[0].id, "01/pcd0101");
  EXPECT_EQ(ranked[1].id, "01/pcd0100");
  EXPECT_GT(ranked[0].uncertainty, ranked[1].uncertainty);
}

TEST(RankNextImages, TheDiversityTermSpreadsNearDuplicates) {
  // Ten copies of one uncertain picture (brightness varies: the same up to it), and five different
  // pictures a little less uncertain.
  std::vector<Candidate> candidates;
  for (int k = 0; k < 10; ++k) {
    cv::Mat rgb = picture(240, 320, 80) + cv::Scalar(k, k, k);
    candidates.push_back({"dup/pcd0" + std::to_string(100 + k), 0.9, appearance(rgb)});
  }
  const int spots[5][2] = {{60, 60}, {400, 80}, {80, 560}, {420, 600}, {240, 100}};
  for (int k = 0; k < 5; ++k)
    candidates.push_back({"other/pcd0" + std::to_string(200 + k), 0.7, appearance(picture(spots[k][0], spots[k][1], 30))});
  const auto count_dups = [](const std::vector<RankedImage>& r) {
    return std::count_if(r.begin(), r.end(), [](const RankedImage& x) { return x.id.rfind("dup/", 0) == 0; });
  };
  const auto alone = rank_next_images(candidates, {}, 5, 0.0, 1);  // uncertainty alone: all duplicates
  EXPECT_EQ(count_dups(alone), 5);
  const auto diverse = rank_next_images(candidates, {}, 5, 1.0, 1);
  EXPECT_EQ(count_dups(diverse), 1) << "one of the ten copies, then the other pictures";
  EXPECT_EQ(diverse[0].id.rfind("dup/", 0), 0u);  // the most uncertain first
  for (size_t k = 1; k < diverse.size(); ++k) EXPECT_LT(diverse[k].similarity, 0.9) << diverse[k].id;
  // A copy of a labelled picture is held back as well.
  const std::vector<Candidate> labelled = {{"lab/pcd0300", 0, appearance(picture(240, 320, 80))}};
  EXPECT_EQ(count_dups(rank_next_images(candidates, labelled, 5, 1.0, 1)), 0);
}

TEST(RankNextImages, IsDeterministicForASeedAndTiesFollowTheSeed) {
  std::vector<Candidate> candidates;
  for (int k = 0; k < 12; ++k)
    candidates.push_back({"pcd0" + std::to_string(100 + k), 0.5, appearance(picture(40 * (k % 6) + 40, 50 * k + 40, 20))});
  const auto ids = [](const std::vector<RankedImage>& r) {
    std::vector<std::string> out;
    for (const auto& x : r) out.push_back(x.id);
    return out;
  };
  EXPECT_EQ(ids(rank_next_images(candidates, {}, 12, 0.0, 7)), ids(rank_next_images(candidates, {}, 12, 0.0, 7)));
  EXPECT_NE(ids(rank_next_images(candidates, {}, 12, 0.0, 7)), ids(rank_next_images(candidates, {}, 12, 0.0, 8)))
      << "all tied: the seed's shuffle decides";
  EXPECT_EQ(rank_next_images(candidates, {}, 50, 1.0, 1).size(), 12u);
  EXPECT_THROW(rank_next_images(candidates, {}, 3, -1.0, 1), Error);
}

TEST(Appearance, IsTheSamePictureUpToBrightnessAndDiffersForAnother) {
  const cv::Mat a = appearance(picture(240, 320, 80));
  EXPECT_NEAR(similarity(a, appearance(picture(240, 320, 80) + cv::Scalar(15, 15, 15))), 1.0, 1e-3);
  EXPECT_LT(similarity(a, appearance(picture(60, 560, 30))), 0.5);
  const cv::Mat flat = appearance(cv::Mat(480, 640, CV_8UC3, cv::Scalar(9, 9, 9)));
  EXPECT_EQ(similarity(a, flat), 0.0);
}

// The views follow the model's training augmentation: a model trained without quarter turns is not
// asked to answer alike under them (it never could: every image would look maximally uncertain).
TEST(TestTimeViews, TheViewsAreTheTransformsTheModelWasTrainedWith) {
  auto names = [](const std::vector<View>& v) {
    std::string s;
    for (const View& x : v) s += (s.empty() ? "" : ", ") + to_string(x);
    return s;
  };
  EXPECT_EQ(names(views_for(data::AugmentOptions::reference())), "identity, turn90, turn180, turn270");
  EXPECT_EQ(names(views_for(data::AugmentOptions{false, 1, 1, 15, 20, true, 0.1, 0.1})), "identity, mirror, tilt+15, tilt-15");
  EXPECT_EQ(names(views_for(data::AugmentOptions::none())), "identity, tilt+5, tilt-5");
  // The committed few-label RGI-NNet was trained with the recipe (mirror, +-15 degrees).
  const fs::path few = fs::path(GRASP_SOURCE_DIR) / "models" / "rginnet_cornell75_f0.1.safetensors";
  EXPECT_EQ(names(views_of_checkpoint(few)), "identity, mirror, tilt+15, tilt-15");
}
