// How well a VQ-VAE reconstructs dataset crops: per-image MSE and PSNR, codebook use, and a contact sheet.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "data/dataset.h"
#include "nn/models/vqvae.h"

namespace grasp::eval {

struct ReconstructedImage {
  std::string id;
  double mse = 0;   // mean squared error on the network's RGB scale (RGB / 255 minus the crop mean)
  double psnr = 0;  // 10 log10(1 / mse): peak 1 = the 0..255 range on that scale
};

struct ReconstructionResult {
  std::vector<ReconstructedImage> images;
  double mean_mse = 0, mean_psnr = 0;  // over images
  double commitment = 0;               // mean of beta * MSE(z, sg[q]) over images
  double perplexity = 0;               // exp(entropy) of the code use over all images
  int codes_in_use = 0;                // distinct codes chosen over all images
};

// What the per-image callback sees: the input crop and its reconstruction as RGB images [S, S, 3].
using ReconstructionCallback =
    std::function<void(const ReconstructedImage&, const cv::Mat& input_rgb, const cv::Mat& reconstruction_rgb)>;

// Runs `vqvae` in eval mode without gradients (mode restored) on the un-augmented RGB crops of
// `indices` (the same crop and normalisation as the grasp models' RGB input), batch_size at a time.
ReconstructionResult evaluate_reconstruction(nn::VQVAE& vqvae, const data::Dataset& dataset,
                                             const std::vector<size_t>& indices, int output_size = 224,
                                             int batch_size = 8, const ReconstructionCallback& on_image = {});

// Input | reconstruction pairs with each PSNR, ceil(sqrt(n)) pairs a row, "<title>: mean PSNR X dB" above.
class ReconstructionSheet {
 public:
  void add(const cv::Mat& input_rgb, const cv::Mat& reconstruction_rgb, const ReconstructedImage& image);
  cv::Mat render(const std::string& title) const;  // BGR

 private:
  std::vector<cv::Mat> tiles_;
  double psnr_sum_ = 0;
};

// The result as JSON text: checkpoint, split, images, mean_mse, mean_psnr, commitment, perplexity,
// codes_in_use and per_image [{id, mse, psnr}].
std::string reconstruction_json(const ReconstructionResult& r, const std::string& label, const std::string& split);

// Markdown table of one result: images, mean MSE, mean PSNR, perplexity, codes in use.
std::string reconstruction_table(const ReconstructionResult& r, const std::string& label, const std::string& split);

}  // namespace grasp::eval
