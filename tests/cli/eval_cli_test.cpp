// `grasp eval` end to end: reference accuracy and per-image decisions on real Cornell images, one
// table for several checkpoints, IoU sweep, CSV, figures, Jacquard, and one-line errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "data/fixture_dataset.h"
#include "support/cli_run.h"
#include "support/shared.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::count_lines;
using grasp::testing::expect_one_line_error;
using grasp::testing::slurp;



// Table rows (lines starting with "| " that are not the header or the rule).
std::vector<std::string> table_rows(const std::string& table) {
  std::vector<std::string> rows;
  std::istringstream in(table);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("| ", 0) == 0 && line.find("checkpoint") == std::string::npos) rows.push_back(line);
  return rows;
}

// How many images get the same success decision as the reference JSON (matched by id).
int matching_decisions(const nlohmann::json& mine, const nlohmann::json& ref) {
  std::map<std::string, bool> want;
  for (const auto& r : ref["per_image"]) want[r["id"]] = r["success"];
  int same = 0;
  for (const auto& r : mine["per_image"]) {
    auto it = want.find(r["id"]);
    if (it != want.end() && it->second == r["success"].get<bool>()) ++same;
  }
  return same;
}


}  // namespace

// The acceptance run: both released checkpoints on the 75 real images, one table, one JSON array;
// the architectures come from the weights' parameter names.
TEST(EvalCli, CornellReferenceAccuracyAndPerImageDecisions) {
  GRASP_SHARED_FILE(data, "data/cornell");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(grconv, "weights/grconvnet3_ch16_epoch30.safetensors");
  GRASP_SHARED_FILE(ref_ginnet, "golden/reference_eval_ginnet_authors_epoch06.json");
  GRASP_SHARED_FILE(ref_grconv, "golden/reference_eval_grconvnet3_ch16_epoch30.json");
  Scratch s("reference");
  const fs::path json = s.dir / "eval.json";
  const CliRun r = run_grasp(s, "eval --checkpoint " + ginnet.string() + " --checkpoint " + grconv.string() +
                                    " --data " + data.string() + " --split all --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = table_rows(r.out);
  ASSERT_EQ(rows.size(), 2u) << r.out;
  EXPECT_NE(rows[0].find("| ginnet_authors_epoch06 | cornell | all | 75 | 50 | 66.67 % |"), std::string::npos) << r.out;
  EXPECT_NE(rows[1].find("| grconvnet3_ch16_epoch30 | cornell | all | 75 | 62 | 82.67 % |"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("image 75/75"), std::string::npos) << r.err;

  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 2u);
  const std::vector<fs::path> refs = {ref_ginnet, ref_grconv};
  for (size_t m = 0; m < 2; ++m) {
    const nlohmann::json ref = nlohmann::json::parse(slurp(refs[m]));
    EXPECT_EQ(j[m]["images"], 75);
    EXPECT_EQ(j[m]["correct"], ref["correct"]);
    EXPECT_NEAR(j[m]["accuracy"].get<double>(), ref["correct"].get<double>() / 75.0, 1e-12);
    EXPECT_GT(j[m]["timing"]["mean_forward_ms"].get<double>(), 0);
    EXPECT_GE(j[m]["timing"]["mean_total_ms"].get<double>(), j[m]["timing"]["mean_forward_ms"].get<double>());
    ASSERT_EQ(j[m]["per_image"].size(), 75u);
    const auto& first = j[m]["per_image"][0];
    EXPECT_EQ(first["id"], "pcd0100");
    for (const char* key : {"id", "success", "max_iou", "grasp"}) EXPECT_TRUE(first.contains(key)) << key;
    for (const char* key : {"center_rc", "angle", "length", "width"}) EXPECT_TRUE(first["grasp"].contains(key)) << key;
    EXPECT_GE(matching_decisions(j[m], ref), 74) << refs[m];
  }
}

// The GI-NNet trained here on the 75 shared images (models/, issue 6) reproduces the evaluation
// committed beside it (made by the same command): the same count within one image, the same
// per-image decisions on at least 73 of 75 (other CPUs may round a borderline IoU differently).
TEST(EvalCli, CommittedCornell75ModelReproducesItsRecordedEvaluation) {
  GRASP_SHARED_FILE(data, "data/cornell");
  const fs::path model = fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors";
  const fs::path recorded = fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75_eval_all.json";
  ASSERT_TRUE(fs::exists(model)) << model;
  ASSERT_TRUE(fs::exists(recorded)) << recorded;
  Scratch s("cornell75");
  const fs::path json = s.dir / "eval.json";
  const CliRun r = run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() +
                                    " --split all --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  // one checkpoint: the JSON is one result object
  const nlohmann::json mine = nlohmann::json::parse(slurp(json));
  const nlohmann::json ref = nlohmann::json::parse(slurp(recorded));
  ASSERT_TRUE(mine.is_object() && ref.is_object());
  EXPECT_EQ(mine["images"], 75);
  EXPECT_NEAR(mine["correct"].get<int>(), ref["correct"].get<int>(), 1);
  EXPECT_GE(matching_decisions(mine, ref), 73);
}

// A few images by ids file: IoU sweep columns, CSV rows, one PNG per image, the JSON object form.
TEST(EvalCli, IouSweepCsvJsonAndFigures) {
  GRASP_SHARED_FILE(data, "data/cornell");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("sweep");
  const fs::path ids = s.dir / "ids.txt", csv = s.dir / "eval.csv", json = s.dir / "eval.json", vis = s.dir / "vis";
  std::ofstream(ids) << "# three test images\ntest pcd0100\ntest pcd0101\ntest pcd0137\n";
  const CliRun r = run_grasp(s, "eval --checkpoint " + ginnet.string() + " --arch ginnet --data " + data.string() +
                                    " --dataset cornell --split ids:" + ids.string() + " --top-k 2 --iou-sweep --csv " +
                                    csv.string() + " --json " + json.string() + " --vis " + vis.string() +
                                    " --sheet " + (s.dir / "sheet.png").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("acc@0.25 | acc@0.30 | acc@0.35 | acc@0.40 |"), std::string::npos) << r.out;
  const auto rows = table_rows(r.out);
  ASSERT_EQ(rows.size(), 1u) << r.out;
  EXPECT_EQ(std::count(rows[0].begin(), rows[0].end(), '|'), 13) << rows[0];  // 8 columns + 4 sweep columns

  const std::string text = slurp(csv);
  EXPECT_EQ(count_lines(text), 4u) << text;
  EXPECT_EQ(text.rfind("checkpoint,id,success,max_iou,", 0), 0u) << text;
  EXPECT_NE(text.find("ginnet_authors_epoch06,pcd0137,"), std::string::npos) << text;

  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["images"], 3);
  EXPECT_EQ(j["split"], "ids:" + ids.string());
  int correct = 0;
  for (const auto& p : j["per_image"]) correct += p["success"].get<bool>();
  EXPECT_EQ(j["correct"], correct);

  for (const std::string id : {"pcd0100", "pcd0101", "pcd0137"}) {
    const cv::Mat png = cv::imread((vis / (id + ".png")).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(png.empty()) << id;
    EXPECT_GE(png.cols, 4 * 224);  // four tiles side by side
    EXPECT_GE(png.rows, 224);
  }

  // the contact sheet: 3 crops in 2 columns under a title, each framed by its JSON decision
  const cv::Mat sheet = cv::imread((s.dir / "sheet.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(sheet.empty());
  const int cell_w = 224 + 8, cell_h = 224 + 8 + 20, gap = 4, title_h = 28;
  EXPECT_EQ(sheet.cols, 2 * cell_w + gap);
  EXPECT_EQ(sheet.rows, title_h + 2 * cell_h + gap);
  for (int i = 0; i < 3; ++i) {
    const cv::Vec3b frame = sheet.at<cv::Vec3b>(title_h + (i / 2) * (cell_h + gap) + 1, (i % 2) * (cell_w + gap) + 1);
    const bool green = frame[1] > 150 && frame[2] < 60, red = frame[2] > 200 && frame[1] < 60;
    EXPECT_EQ(green, j["per_image"][i]["success"].get<bool>()) << i;
    EXPECT_NE(green, red) << i;
  }
}

TEST(EvalCli, JacquardProducesATable) {
  GRASP_SHARED_FILE(data, "data/jacquard");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  size_t views = 0;
  for (const auto& e : fs::recursive_directory_iterator(data))
    views += e.path().filename().string().find("_grasps.txt") != std::string::npos;
  ASSERT_GT(views, 0u);
  Scratch s("jacquard");
  const CliRun r = run_grasp(s, "eval --checkpoint " + ginnet.string() + " --data " + data.string() +
                                    " --dataset jacquard --split all");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = table_rows(r.out);
  ASSERT_EQ(rows.size(), 1u) << r.out;
  EXPECT_NE(rows[0].find("| jacquard | all | " + std::to_string(views) + " |"), std::string::npos) << rows[0];
}

TEST(EvalCli, BadInputsGiveOneLineAndExitTwo) {
  GRASP_SHARED_FILE(data, "data/cornell");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("bad");
  const std::string ok_ckpt = " --checkpoint " + ginnet.string();
  expect_one_line_error(run_grasp(s, "eval --checkpoint " + (s.dir / "missing.safetensors").string() + " --data " +
                                         data.string()),
                        "missing.safetensors");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --arch grconvnet --data " + data.string()),
                        "holds a 'ginnet' model (its parameter names), not a 'grconvnet' one: leave --arch out");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --arch nosuchnet --data " + data.string()), "nosuchnet");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + (s.dir / "nodata").string()), "nodata");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + s.dir.string()), "found none");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + data.string() + " --split half"), "half");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + data.string() + " --dataset coco"), "coco");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + data.string() + " --top-k 0"), "--top-k");
  expect_one_line_error(run_grasp(s, "eval" + ok_ckpt + " --data " + data.string() + " --batch-size 0"), "--batch-size");
  expect_one_line_error(
      run_grasp(s, "eval" + ok_ckpt + " --arch ginnet --arch ginnet --data " + data.string()), "--arch");
}

// A depth image without valid pixels is refused with its file and fraction (it used to count as a
// silent miss); a partly missing one is filled, and its warning reaches the JSON and one stderr line.
TEST(EvalCli, MissingDepthIsRefusedOrFilledAndReported) {
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  Scratch s("eval_missing_depth");
  const fs::path data = s.dir / "data";
  grasp::testing::write_cornell_fixture(data, 3);
  const fs::path depth = data / "01" / "pcd0100d.tiff";
  cv::Mat d = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
  const cv::Mat original = d.clone();
  ASSERT_TRUE(cv::imwrite(depth.string(), cv::Mat(d.size(), CV_32F, cv::Scalar(std::nanf("")))));
  const std::string eval = "eval --checkpoint " + ginnet.string() + " --data " + data.string();
  // The error ends the run after its start line.
  const auto expect_refused = [&](const CliRun& r, const std::string& what) {
    EXPECT_EQ(r.code, 2) << r.err;
    const size_t at = r.err.find("grasp: error: ");
    EXPECT_NE(at, std::string::npos) << r.err;
    EXPECT_EQ(r.err.find('\n', at), r.err.size() - 1) << "the error is the last line: " << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
  };
  expect_refused(run_grasp(s, eval), depth.string() + ": 0.0 % of the pixels are valid depth");

  d = original.clone();
  d(cv::Rect(0, 0, 640, 48)).setTo(std::nanf(""));  // 10 % missing
  ASSERT_TRUE(cv::imwrite(depth.string(), d));
  const fs::path json = s.dir / "e.json";
  const CliRun r = run_grasp(s, eval + " --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("eval: warning: 1 of 3 images were changed while decoding"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  int warned = 0;
  for (const auto& img : j["per_image"]) {
    if (!img.contains("warnings")) continue;
    ++warned;
    EXPECT_EQ(img["id"], "pcd0100");
    EXPECT_NE(img["warnings"][0].get<std::string>().find("10.0 % missing"), std::string::npos) << img;
  }
  EXPECT_EQ(warned, 1);
  expect_refused(run_grasp(s, eval + " --min-valid-depth 0.95"), "90.0 % of the pixels are valid depth");
}

// --frame: the images framed as predict frames them (here the image centre, at 224 px and at the
// whole 480 px square), scored on the labels in full-image pixels.
TEST(EvalCli, FrameModeScoresWholeFramesAsPredictFramesThem) {
  GRASP_SHARED_FILE(data, "data/cornell");
  const fs::path model = fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors";
  Scratch s("eval_frame");
  const fs::path json = s.dir / "f.json";
  const CliRun r = run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() +
                                    " --split ids:" + (s.dir / "ids.txt").string() + " --frame center --json " + json.string());
  // (the ids file is written below: a missing one is a one-line error first)
  EXPECT_EQ(r.code, 2) << r.err;
  std::ofstream(s.dir / "ids.txt") << "test pcd0100\ntest pcd0129\ntest pcd0131\n";
  const CliRun ok = run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() +
                                     " --split ids:" + (s.dir / "ids.txt").string() + " --frame center --json " + json.string());
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("| center, 224 px | 3 |"), std::string::npos) << ok.out;
  const auto j = nlohmann::json::parse(slurp(json));
  ASSERT_EQ(j.size(), 1u);
  ASSERT_EQ(j[0]["per_image"].size(), 3u);
  EXPECT_EQ(j[0]["per_image"][0]["crop_top_left"][0], 128);  // (480 - 224) / 2
  EXPECT_EQ(j[0]["per_image"][0]["crop_top_left"][1], 208);  // (640 - 224) / 2
  const CliRun whole = run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() + " --split ids:" +
                                        (s.dir / "ids.txt").string() + " --frame center --crop-size 0 --json " + json.string());
  ASSERT_EQ(whole.code, 0) << whole.err;
  EXPECT_NE(whole.out.find("| center, largest square | 3 |"), std::string::npos) << whole.out;
  EXPECT_EQ(nlohmann::json::parse(slurp(json))[0]["per_image"][0]["crop_top_left"][1], 80);  // (640 - 480) / 2
  expect_one_line_error(run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() + " --frame left"),
                        "--frame: expected 'tiles', 'whole', 'center' or 'x,y' (column,row), got 'left'");
  expect_one_line_error(run_grasp(s, "eval --checkpoint " + model.string() + " --data " + data.string() +
                                         " --frame center --crop-size 600"),
                        "expected a crop of 32 px up to the 640 x 480 frame, got 600");
}
