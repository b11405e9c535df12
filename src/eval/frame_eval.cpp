// Whole-frame accuracy: predict's framing, the rectangle metric on full-image labels.
#include "eval/frame_eval.h"

#include "eval/rect_metric.h"

namespace grasp::eval {

int FrameEvalResult::correct() const {
  int n = 0;
  for (const auto& r : images) n += r.success;
  return n;
}

FrameEvalResult evaluate_frames(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& ids,
                                const FrameOptions& options, double iou_threshold) {
  FrameEvalResult out;
  for (size_t i : ids) {
    const auto images = dataset.images(i);
    Frame frame;
    frame.rgb = images->rgb;
    frame.depth_m = images->depth.empty() ? cv::Mat() : images->depth.clone();
    frame.rgb_name = dataset.entry(i).rgb.string();
    frame.depth_name = dataset.entry(i).depth.string();
    const FrameResult r = predict_and_plan(model, frame, options);
    FrameImageResult ir;
    ir.id = dataset.id(i);
    ir.crop_top = r.predict.crop.top;
    ir.crop_left = r.predict.crop.left;
    for (const Grasp& g : r.predict.grasps) ir.max_iou = std::max(ir.max_iou, max_iou(g.to_rect(), dataset.rects(i)));
    ir.success = ir.max_iou > iou_threshold;
    out.images.push_back(ir);
  }
  return out;
}

}  // namespace grasp::eval
