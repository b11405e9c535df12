// VQ-VAE reconstruction quality on dataset crops, and its contact sheet.
#include "eval/reconstruct.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>

#include "autograd/grad_mode.h"
#include "common/check.h"
#include "data/sample.h"

namespace grasp::eval {

namespace {

// RGB uint8 [S, S, 3] from a normalised [3, S, S] plane set plus the crop's scalar mean.
cv::Mat to_rgb(const float* chw, int size, double mean) {
  cv::Mat out(size, size, CV_8UC3);
  const size_t plane = size_t(size) * size;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c)
      for (int k = 0; k < 3; ++k) {
        const double v = (chw[k * plane + size_t(r) * size + c] + mean) * 255.0;
        out.at<cv::Vec3b>(r, c)[k] = cv::saturate_cast<uint8_t>(std::lround(v));
      }
  return out;
}

double psnr_of(double mse) { return 10.0 * std::log10(1.0 / std::max(mse, 1e-12)); }

}  // namespace

ReconstructionResult evaluate_reconstruction(nn::VQVAE& vqvae, const data::Dataset& dataset,
                                             const std::vector<size_t>& indices, int output_size, int batch_size,
                                             const ReconstructionCallback& on_image) {
  GRASP_CHECK(batch_size >= 1, "evaluate_reconstruction: expected a batch size of at least 1, got ", batch_size);
  GRASP_CHECK(vqvae.config.in_channels == 3, "evaluate_reconstruction: expected an RGB VQ-VAE, got ",
              vqvae.config.in_channels, " input channels");
  const bool was_training = vqvae.is_training();
  vqvae.eval();
  struct Restore {
    nn::VQVAE& m;
    bool t;
    ~Restore() { m.train(t); }
  } restore{vqvae, was_training};
  ag::NoGradGuard no_grad;
  data::SampleOptions so;
  so.output_size = output_size;
  so.channels = data::InputChannels::kRgb;
  const int s = output_size;
  const size_t per = size_t(3) * s * s;
  ReconstructionResult res;
  std::vector<double> counts(size_t(vqvae.config.num_embeddings), 0.0);
  double codes_total = 0;
  for (size_t begin = 0; begin < indices.size(); begin += size_t(batch_size)) {
    const size_t n = std::min(indices.size() - begin, size_t(batch_size));
    std::vector<data::Sample> samples;
    std::vector<float> input;
    input.reserve(n * per);
    for (size_t k = 0; k < n; ++k) {
      samples.push_back(data::make_sample(dataset, indices[begin + k], {}, so));
      input.insert(input.end(), samples.back().input.begin(), samples.back().input.end());
    }
    const ag::Tensor x = ag::Tensor::from_vector({int64_t(n), 3, s, s}, input);  // [n, 3, S, S]
    const nn::VQVAEOutput out = vqvae.forward(x);
    const float* y = out.reconstruction.data();
    res.commitment += out.vq_loss.item() * double(n);
    for (int64_t code : out.indices) counts[size_t(code)] += 1.0;
    codes_total += double(out.indices.size());
    for (size_t k = 0; k < n; ++k) {
      double se = 0;
      for (size_t i = 0; i < per; ++i) {
        const double d = double(y[k * per + i]) - double(input[k * per + i]);
        se += d * d;
      }
      ReconstructedImage im{samples[k].id, se / double(per), 0};
      im.psnr = psnr_of(im.mse);
      res.mean_mse += im.mse;
      res.mean_psnr += im.psnr;
      res.images.push_back(im);
      if (on_image) {
        // The crop's scalar mean, recovered from the uint8 crop and its normalised input.
        double mean = 0;
        const cv::Mat& rgb = samples[k].rgb;
        for (int r = 0; r < s; ++r)
          for (int c = 0; c < s; ++c)
            for (int ch = 0; ch < 3; ++ch) mean += rgb.at<cv::Vec3b>(r, c)[ch] / 255.0;
        mean /= double(per);
        on_image(im, rgb, to_rgb(y + k * per, s, mean));
      }
    }
  }
  const double n = double(std::max<size_t>(indices.size(), 1));
  res.mean_mse /= n;
  res.mean_psnr /= n;
  res.commitment /= n;
  double entropy = 0;
  for (double c : counts) {
    if (c <= 0) continue;
    ++res.codes_in_use;
    const double p = c / codes_total;
    entropy -= p * std::log(p);
  }
  res.perplexity = std::exp(entropy);
  return res;
}

void ReconstructionSheet::add(const cv::Mat& input_rgb, const cv::Mat& reconstruction_rgb, const ReconstructedImage& im) {
  const int s = 160, caption = 22;
  cv::Mat tile(s + caption, 2 * s + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat a, b;
  cv::resize(input_rgb, a, {s, s}, 0, 0, cv::INTER_AREA);
  cv::resize(reconstruction_rgb, b, {s, s}, 0, 0, cv::INTER_AREA);
  cv::cvtColor(a, a, cv::COLOR_RGB2BGR);
  cv::cvtColor(b, b, cv::COLOR_RGB2BGR);
  a.copyTo(tile(cv::Rect(0, 0, s, s)));
  b.copyTo(tile(cv::Rect(s + 4, 0, s, s)));
  char text[96];
  std::snprintf(text, sizeof text, "%s  %.1f dB", im.id.c_str(), im.psnr);
  cv::putText(tile, text, {4, s + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  tiles_.push_back(tile);
  psnr_sum_ += im.psnr;
}

cv::Mat ReconstructionSheet::render(const std::string& title) const {
  GRASP_CHECK(!tiles_.empty(), "ReconstructionSheet: nothing to render (no image was added)");
  const int cols = static_cast<int>(std::ceil(std::sqrt(double(tiles_.size()))));
  const int rows = (static_cast<int>(tiles_.size()) + cols - 1) / cols;
  const int tw = tiles_.front().cols, th = tiles_.front().rows, gap = 8, head = 36;
  cv::Mat sheet(head + rows * (th + gap), cols * (tw + gap) + gap, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < tiles_.size(); ++i) {
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    tiles_[i].copyTo(sheet(cv::Rect(gap + c * (tw + gap), head + r * (th + gap), tw, th)));
  }
  char text[256];
  std::snprintf(text, sizeof text, "%s: input | reconstruction, mean PSNR %.2f dB over %zu images", title.c_str(),
                psnr_sum_ / double(tiles_.size()), tiles_.size());
  cv::putText(sheet, text, {gap, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  return sheet;
}

std::string reconstruction_json(const ReconstructionResult& r, const std::string& label, const std::string& split) {
  nlohmann::json j = {{"checkpoint", label},        {"split", split},           {"images", r.images.size()},
                      {"mean_mse", r.mean_mse},     {"mean_psnr", r.mean_psnr}, {"commitment", r.commitment},
                      {"perplexity", r.perplexity}, {"codes_in_use", r.codes_in_use}};
  j["per_image"] = nlohmann::json::array();
  for (const auto& im : r.images) j["per_image"].push_back({{"id", im.id}, {"mse", im.mse}, {"psnr", im.psnr}});
  return j.dump(2) + "\n";
}

std::string reconstruction_table(const ReconstructionResult& r, const std::string& label, const std::string& split) {
  char row[512];
  std::snprintf(row, sizeof row, "| %s | %s | %zu | %.5f | %.2f | %.1f | %d |\n", label.c_str(), split.c_str(),
                r.images.size(), r.mean_mse, r.mean_psnr, r.perplexity, r.codes_in_use);
  return std::string("| checkpoint | split | images | MSE | PSNR (dB) | perplexity | codes in use |\n"
                     "|---|---|---:|---:|---:|---:|---:|\n") +
         row;
}

}  // namespace grasp::eval
