// `grasp info`: per-layer output shapes and parameter counts of an architecture or a checkpoint (one traced forward on
// zeros); for a checkpoint also its metadata: source, epoch and step, config, split, expected input.
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "eval/checkpoint_info.h"
#include "nn/info.h"

namespace {

struct Args {
  grasp::nn::InfoOptions options;
  bool json = false;
};

const bool registered = grasp::cli::register_command(
    {"info", "Print a model's layers, output shapes and trainable parameter count (a checkpoint's metadata too)",
     [](CLI::App& sub) {
       auto a = std::make_shared<Args>();
       std::string archs;
       for (const auto& n : grasp::nn::info_architectures()) archs += (archs.empty() ? "" : " | ") + n;
       sub.add_option("--arch", a->options.arch, "Architecture: " + archs + " (default: that of --checkpoint)");
       sub.add_option("--checkpoint", a->options.checkpoint,
                      "Describe this checkpoint (safetensors or a PyTorch file): its metadata (source, epoch, step, "
                      "config, split, input) and its model, frozen parts included");
       sub.add_option("--channel-size", a->options.channel_size, "Base channel count (GI-NNet, GR-ConvNet, GG-CNN, RGI-NNet's GI-NNet)")
           ->capture_default_str();
       sub.add_option("--input-channels", a->options.input_channels,
                      "Input channels (default: ggcnn 1, vqvae/rginnet 3, others 4)");
       sub.add_option("--input-size", a->options.input_size, "Side S of the zero input [1, C, S, S]")->capture_default_str();
       sub.add_option("--depth", a->options.max_depth, "Also list nested layers down to this depth")->capture_default_str();
       sub.add_flag("--json", a->json, "Print JSON instead of a table");
       return [a] {
         const std::string& what = a->options.checkpoint.empty() ? a->options.arch : a->options.checkpoint;
         std::fprintf(stderr, "info: building %s and running one forward on zeros\n", what.c_str());
         const grasp::nn::ModelInfo info = grasp::nn::model_info(a->options);
         std::string text = a->json ? grasp::nn::format_json(info) + "\n" : grasp::nn::format_table(info);
         if (!a->options.checkpoint.empty()) {  // its metadata first (nn::model_info saw its tensors only)
           const auto meta = grasp::eval::checkpoint_info(a->options.checkpoint, info.arch, int(info.input_shape[1]));
           if (a->json) {
             nlohmann::json j = nlohmann::json::parse(text);
             j["checkpoint"] = grasp::eval::checkpoint_info_json(meta);
             text = j.dump(2) + "\n";
           } else {
             text = grasp::eval::format_checkpoint_info(meta) + text;
           }
         }
         std::fputs(text.c_str(), stdout);
         return 0;
       };
     }});

}  // namespace
