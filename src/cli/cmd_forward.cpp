// `grasp forward`: runs a checkpoint in eval mode on one tensor and writes the raw output maps.
#include <cstdio>

#include "autograd/grad_mode.h"
#include "cli/command.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/serialize.h"

namespace {

struct ForwardArgs {
  std::string checkpoint, input, key = "input", out, arch;
  int channel_size = 0, input_channels = 0;
  std::string precision = "fp32";
};

int run_forward(const ForwardArgs& a) {
  using namespace grasp;
  nn::ModelOverrides o;
  if (!a.arch.empty()) o.arch = a.arch;
  if (a.channel_size > 0) o.channel_size = a.channel_size;
  if (a.input_channels > 0) o.input_channels = a.input_channels;
  auto model = nn::load_model(a.checkpoint, o);
  model->eval();
  const SafeTensorsFile in = read_safetensors(a.input);
  ag::Tensor x = nn::to_tensor(in.at(a.key));
  GRASP_CHECK(x.dim() == 3 || x.dim() == 4, a.input, ": tensor '", a.key, "' should be [C, H, W] or [N, C, H, W], got ",
              x.shape());
  const bool batched = x.dim() == 4;
  if (!batched) x = x.reshape({1, x.size(0), x.size(1), x.size(2)});
  ag::NoGradGuard no_grad;
  nn::GraspOutput y = model->forward(x);
  SafeTensorsFile out;
  auto put = [&](const char* name, const ag::Tensor& t) {
    ag::Tensor v = batched ? t.reshape({t.size(0), t.size(2), t.size(3)}) : t.reshape({t.size(2), t.size(3)});
    out.tensors[name] = nn::to_stored(v);
  };
  put("pos", y.pos);
  put("cos", y.cos);
  put("sin", y.sin);
  put("width", y.width);
  out.metadata["model"] = nn::model_config_json(model->config);
  out.metadata["checkpoint"] = a.checkpoint;
  write_safetensors(a.out, out);
  std::fprintf(stderr, "forward: %s %s -> %s (pos/cos/sin/width %s)\n", model->config.arch.c_str(),
               ag::shape_str(x.shape()).c_str(), a.out.c_str(), ag::shape_str(y.pos.shape()).c_str());
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"forward", "Run a checkpoint in eval mode on a tensor from a safetensors file; write pos/cos/sin/width",
     [](CLI::App& sub) {
       auto a = std::make_shared<ForwardArgs>();
       sub.add_option("--checkpoint", a->checkpoint, "Model weights (safetensors, or a PyTorch file: torch.save zip or legacy)")->required()->check(CLI::ExistingFile);
       sub.add_option("--input", a->input, "Input safetensors file")->required()->check(CLI::ExistingFile);
       sub.add_option("--key", a->key, "Tensor name in the input file ([C,H,W] or [N,C,H,W])");
       sub.add_option("--out", a->out, "Output safetensors file (keys pos, cos, sin, width)")->required();
       sub.add_option("--arch", a->arch, "Architecture if the file has no metadata (ginnet, grconvnet, ggcnn, rginnet)");
       sub.add_option("--channel-size", a->channel_size, "Channel size (default: from the weights)");
       sub.add_option("--input-channels", a->input_channels, "Input channels (default: from the weights)");
       grasp::cli::add_precision_option(sub, a->precision);
       return [a] {
         grasp::cli::apply_precision(a->precision);
         return run_forward(*a);
       };
     }});

}  // namespace
