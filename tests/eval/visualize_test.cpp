// Tests of the evaluation panel and contact sheet: layout, colours of GT, predicted rectangles and
// success frames, PNG output. Images go to a Scratch folder (GRASP_KEEP_TEST_DIRS=1 keeps them to look at).
#include "eval/visualize.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "common/safetensors.h"
#include "eval/evaluator.h"
#include "eval/cornell_gt.h"
#include "support/scratch.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::eval;

namespace {

int count_colour(const cv::Mat& bgr, const cv::Rect& roi, bool (*pred)(const cv::Vec3b&)) {
  int n = 0;
  for (int r = roi.y; r < roi.y + roi.height; ++r)
    for (int c = roi.x; c < roi.x + roi.width; ++c) n += pred(bgr.at<cv::Vec3b>(r, c));
  return n;
}
bool is_red(const cv::Vec3b& p) { return p[2] > 200 && p[1] < 60 && p[0] < 60; }
bool is_green(const cv::Vec3b& p) { return p[1] > 150 && p[2] < 60 && p[0] < 60; }

}  // namespace

TEST(Visualize, PanelHasFourTitledTilesWithGreenGtAndRedPrediction) {
  cv::Mat rgb(64, 64, CV_8UC3, cv::Scalar(128, 128, 128));
  GraspMaps maps{Map(64, 64, 0.2f), Map(64, 64, 0.0f), Map(64, 64, 30.0f)};
  GraspRect gt;
  gt.pts = {PointRC{20, 10}, PointRC{20, 50}, PointRC{40, 50}, PointRC{40, 10}};
  const Grasp pred{{32, 32}, 0.4, 30, 15, 0.9};
  PanelOptions opts;
  opts.title = "synthetic";
  const cv::Mat panel = render_panel(rgb, {gt}, {pred}, maps, opts);
  ASSERT_EQ(panel.type(), CV_8UC3);
  const int tile = 64 * opts.scale;
  EXPECT_EQ(panel.cols, 4 * tile + 3 * 6);
  EXPECT_GT(panel.rows, tile);
  const cv::Rect photo(0, panel.rows - tile, tile, tile);
  EXPECT_GT(count_colour(panel, photo, is_red), 50);
  EXPECT_GT(count_colour(panel, photo, is_green), 50);
  const cv::Rect q_tile(tile + 6, panel.rows - tile, tile, tile);
  EXPECT_EQ(count_colour(panel, q_tile, is_red), 0);

  const grasp::testing::Scratch scratch("visualize_panel");
  const auto path = scratch / "synthetic_panel.png";
  write_panel_png(path, rgb, {gt}, {pred}, maps, opts);
  const cv::Mat back = cv::imread(path.string());
  ASSERT_FALSE(back.empty()) << path;
  EXPECT_EQ(back.cols, panel.cols);
  EXPECT_EQ(back.rows, panel.rows);
  EXPECT_THROW(render_panel(rgb, {}, {}, GraspMaps{Map(10, 10), Map(10, 10), Map(10, 10)}), Error);
}

TEST(Visualize, SheetFramesSuccessesGreenAndMissesRedInAGrid) {
  const cv::Mat rgb(40, 50, CV_8UC3, cv::Scalar(128, 128, 128));
  const cv::Mat hit = render_thumbnail(rgb, {}, {}, true, "pcd0100  IoU 0.50");
  const cv::Mat miss = render_thumbnail(rgb, {}, {}, false, "pcd0101  IoU 0.10");
  ASSERT_EQ(hit.size(), miss.size());
  EXPECT_EQ(hit.cols, 50 + 2 * 4);
  const cv::Rect top_frame(0, 0, hit.cols, 4), photo(4, 4, 50, 40);
  EXPECT_EQ(count_colour(hit, top_frame, is_green), top_frame.area());
  EXPECT_EQ(count_colour(miss, top_frame, is_red), top_frame.area());
  EXPECT_EQ(count_colour(hit, photo, is_green) + count_colour(hit, photo, is_red), 0);

  // 5 tiles in 3 columns: two rows, the last cell of the second row left white
  const cv::Mat sheet = render_sheet({hit, miss, hit, miss, hit}, 3, "");
  EXPECT_EQ(sheet.cols, 3 * hit.cols + 2 * 4);
  EXPECT_EQ(sheet.rows, 2 * hit.rows + 4);
  const int x1 = hit.cols + 4, y1 = hit.rows + 4;
  EXPECT_EQ(count_colour(sheet, cv::Rect(x1, 0, hit.cols, 4), is_red), hit.cols * 4);     // tile 2: a miss
  EXPECT_EQ(count_colour(sheet, cv::Rect(x1, y1, hit.cols, 4), is_green), hit.cols * 4);  // tile 5: a success
  EXPECT_EQ(count_colour(sheet, cv::Rect(2 * x1, y1, hit.cols, hit.rows),
                         [](const cv::Vec3b& p) { return p == cv::Vec3b(255, 255, 255); }),
            hit.cols * hit.rows);
  EXPECT_GT(render_sheet({hit}, 5, "fold 1").rows, hit.rows);  // a title strip above
  EXPECT_EQ(render_sheet({hit}, 5, "").cols, hit.cols);        // never wider than the tiles need
  EXPECT_THROW(render_sheet({}, 3, ""), Error);

  const grasp::testing::Scratch scratch("visualize_sheet");
  const auto jpg = scratch / "sheet.jpg";
  write_image(jpg, sheet);
  EXPECT_EQ(cv::imread(jpg.string()).size(), sheet.size());
  EXPECT_THROW(write_image(scratch / "sheet.unknown_format", sheet), Error);
}

TEST(Visualize, RealImagePanelFromGoldenInputsAndForwardMaps) {
  GRASP_SHARED_FILE(inputs_path, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(forward_path, "golden/ginnet_authors_forward.safetensors");
  GRASP_SHARED_FILE(cpos, "data/cornell/01/pcd0100cpos.txt");
  const std::vector<GraspRect> gts = grasp::eval::testing::cornell_gt_in_crop(cpos);
  const SafeTensorsFile inputs = read_safetensors(inputs_path);
  const SafeTensorsFile fwd = read_safetensors(forward_path);
  const std::vector<float> input = inputs.at("pcd0100.input").to_f32();  // [4, 224, 224]
  ASSERT_EQ(input.size(), 4u * 224 * 224);
  const cv::Mat rgb = rgb_from_chw(input.data() + 224 * 224, 224, 224);
  auto plane = [&](const std::string& k) { return Map::from(fwd.at(k).to_f32(), 224, 224); };
  GraspMaps maps;
  const ImageResult r = evaluate_image(
      "pcd0100", {plane("pcd0100.pos"), plane("pcd0100.cos"), plane("pcd0100.sin"), plane("pcd0100.width")}, gts, {},
      &maps);
  ASSERT_TRUE(r.grasp.has_value());
  PanelOptions opts;
  opts.title = "pcd0100 ginnet_authors: top-1 grasp, max IoU " + std::to_string(r.max_iou);
  const grasp::testing::Scratch scratch("visualize_real_panel");
  const auto path = scratch / "pcd0100_panel.png";
  write_panel_png(path, rgb, gts, r.grasps, maps, opts);
  const cv::Mat back = cv::imread(path.string());
  ASSERT_FALSE(back.empty());
  EXPECT_GT(count_colour(back, cv::Rect(0, back.rows - 448, 448, 448), is_red), 50);
  EXPECT_GT(count_colour(back, cv::Rect(0, back.rows - 448, 448, 448), is_green), 50);
}

TEST(Visualize, LabelsDrawPositivesGreenNegativesRedWithThickJaws) {
  GraspRect rect;  // opening edges p0->p1 (row 20) and p2->p3 (row 40); jaws p1->p2 (col 50) and p3->p0 (col 10)
  rect.pts = {PointRC{20, 10}, PointRC{20, 50}, PointRC{40, 50}, PointRC{40, 10}};
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(128, 128, 128));
  draw_labels(img, {rect}, {});
  const int jaw = count_colour(img, cv::Rect(44, 30, 13, 1), is_green);      // across the jaw at col 50
  const int opening = count_colour(img, cv::Rect(30, 14, 1, 13), is_green);  // across the opening edge at row 20
  EXPECT_GE(jaw, 3);
  EXPECT_GE(opening, 1);
  EXPECT_GE(jaw, opening + 2) << "the jaw edges are drawn thicker than the opening edges";
  EXPECT_GE(count_colour(img, cv::Rect(4, 30, 13, 1), is_green), 3);  // the other jaw, col 10
  EXPECT_EQ(count_colour(img, cv::Rect(0, 0, 64, 64), is_red), 0);

  cv::Mat neg(64, 64, CV_8UC3, cv::Scalar(128, 128, 128));
  draw_labels(neg, {}, {rect});
  EXPECT_GE(count_colour(neg, cv::Rect(44, 30, 13, 1), is_red), 3);
  EXPECT_EQ(count_colour(neg, cv::Rect(0, 0, 64, 64), is_green), 0);

  // A 640 x 480 image as a 256 px panel: 256 x 192 plus the caption strip, the rectangle scaled by 0.4.
  cv::Mat big(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  GraspRect far;
  far.pts = {PointRC{200, 100}, PointRC{200, 500}, PointRC{400, 500}, PointRC{400, 100}};
  const cv::Mat tile = render_label_tile(big, {far}, {}, "pcd0100", 256);
  EXPECT_EQ(tile.cols, 256);
  EXPECT_EQ(tile.rows, 192 + kLabelCaptionHeight);
  EXPECT_GE(count_colour(tile, cv::Rect(194, 120, 12, 1), is_green), 2);  // the jaw at col 500 * 0.4 = 200
  EXPECT_THROW(render_label_tile(big, {}, {}, "x", 8), Error);
}
