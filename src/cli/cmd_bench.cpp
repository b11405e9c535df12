// `grasp bench`: times the GI-NNet / GR-ConvNet / VQ-VAE training steps, GI-NNet inference and an Eigen SGEMM.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/precision_option.h"
#include "common/check.h"
#include "bench/layer_bench.h"
#include "bench/onnx_bench.h"
#include "bench/speed_bench.h"

namespace {

struct Args {
  grasp::bench::SpeedBenchOptions options;
  grasp::bench::OnnxBenchOptions onnx_options;
  std::string json_path;
  bool quick = false, onnx = false, layers = false;
  std::string layers_png, layers_arch = "ginnet";
};

void write_json(const std::string& path, const std::string& json) {
  std::ofstream out(path);
  GRASP_RUNTIME_CHECK(static_cast<bool>(out), "bench: cannot write ", path);
  out << json << "\n";
  GRASP_RUNTIME_CHECK(static_cast<bool>(out), "bench: writing ", path, " failed");
  std::fprintf(stderr, "bench: wrote %s\n", path.c_str());
}

// --onnx: one model's inference in grasp, OpenCV DNN and ONNX Runtime.
int run_onnx(const Args& a) {
  grasp::bench::OnnxBenchOptions o = a.onnx_options;
  o.size = a.options.size;
  o.warmup = a.quick ? 0 : a.options.warmup;
  o.repeats = a.quick ? 1 : a.options.repeats;
  const grasp::bench::OnnxBenchResult r = grasp::bench::run_onnx_bench(o);
  std::fputs(grasp::bench::format_onnx_bench_table(r).c_str(), stdout);
  if (!a.json_path.empty()) write_json(a.json_path, grasp::bench::format_onnx_bench_json(r));
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"bench", "Time training steps, inference and a same-run SGEMM; print a table (and JSON)", [](CLI::App& sub) {
       auto a = std::make_shared<Args>();
       auto& o = a->options;
       sub.add_option("--batch", o.batch, "Training-step batch size")->capture_default_str();
       sub.add_option("--size", o.size, "Input side (multiple of 4)")->capture_default_str();
       sub.add_option("--warmup", o.warmup, "Untimed runs before each case")->capture_default_str();
       sub.add_option("--repeats", o.repeats, "Timed runs per case (median reported)")->capture_default_str();
       sub.add_option("--gemm-size", o.gemm_size, "Side n of the n x n x n reference SGEMM")->capture_default_str();
       sub.add_option("--only", o.only,
                      "Cases to run: gemm ginnet_train ginnet_infer ginnet_infer_batch grconvnet_train vqvae_train "
                      "rginnet_train ginnet_train_bf16 ginnet_infer_bf16 rginnet_train_bf16")
           ->delimiter(',');
       sub.add_option("--json", a->json_path, "Also write the results as JSON to this file");
       sub.add_flag("--quick", a->quick, "Smoke run: no warm-up, 1 repeat, 512^3 SGEMM (numbers not meaningful)");
       sub.add_flag("--onnx", a->onnx, "Instead: inference of one model in grasp, OpenCV DNN and ONNX Runtime (its ONNX export)");
       sub.add_option("--checkpoint", a->onnx_options.checkpoint, "--onnx: the model (default: a freshly initialised GI-NNet RGB-D)")
           ->check(CLI::ExistingFile);
       sub.add_option("--batches", a->onnx_options.batches, "--onnx: inference batch sizes")->delimiter(',')->capture_default_str();
       sub.add_option("--threads", a->onnx_options.threads, "--onnx: threads of each runtime")->capture_default_str();
       sub.add_flag("--layers", a->layers,
                    "Instead: a GI-NNet training step per convolution layer and pass (algorithm, executed FLOPs, time, "
                    "rate against the same-run SGEMM) and the rest by op");
       sub.add_option("--layers-png", a->layers_png, "--layers: also draw the time per layer as stacked bars (PNG)");
       sub.add_option("--precision", o.precision,
                      "--layers and --onnx: convolution arithmetic, fp32 or bf16 (the timing cases fix their own: "
                      "ginnet_train_bf16, ginnet_infer_bf16 and rginnet_train_bf16 are the bf16 ones)")
           ->check(CLI::IsMember({"fp32", "bf16"}))
           ->capture_default_str();
       sub.add_option("--arch", a->layers_arch, "--layers: the model (ginnet, rginnet, grconvnet)")->capture_default_str();
       return [a] {
         if (a->onnx) {
           grasp::cli::apply_precision(a->options.precision);
           return run_onnx(*a);
         }
         grasp::bench::SpeedBenchOptions opt = a->options;
         if (a->quick) opt.warmup = 0, opt.repeats = 1, opt.gemm_size = 512;
         if (a->layers) {
           const grasp::bench::LayerBenchResult r = grasp::bench::run_layer_bench(opt, a->layers_arch);
           std::fputs(grasp::bench::format_layer_table(r).c_str(), stdout);
           if (!a->layers_png.empty()) grasp::bench::draw_layer_chart(r, a->layers_png);
           return 0;
         }
         const grasp::bench::SpeedBenchResult r = grasp::bench::run_speed_bench(opt);
         std::fputs(grasp::bench::format_bench_table(r).c_str(), stdout);
         if (!a->json_path.empty()) write_json(a->json_path, grasp::bench::format_bench_json(r));
         return 0;
       };
     }});

}  // namespace
