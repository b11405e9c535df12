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
                                const Framing& framing, const EvalOptions& options, double iou_threshold) {
  FrameEvalResult out;
  const bool reads_depth = model.config.input_channels != 3;
  for (size_t i : ids) {
    const auto images = dataset.images(i);
    const cv::Mat depth = reads_depth ? images->depth : cv::Mat();
    std::string note;
    PredictResult p;
    try {
      p = predict_framed(model, images->rgb, depth, framing, options, &note);
    } catch (const RuntimeFailure&) {
      throw;
    } catch (const Error& e) {  // name the image
      throw Error(str_cat(dataset.entry(i).rgb.string(), ": ", e.what()));
    }
    FrameImageResult ir;
    ir.id = dataset.id(i);
    ir.crop_top = p.crop.top;
    ir.crop_left = p.crop.left;
    for (const Grasp& g : p.grasps) ir.max_iou = std::max(ir.max_iou, max_iou(g.to_rect(), dataset.rects(i)));
    ir.success = ir.max_iou > iou_threshold;
    out.images.push_back(ir);
  }
  return out;
}

}  // namespace grasp::eval
